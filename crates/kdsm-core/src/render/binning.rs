//! Screen tiles and binning: which primitives may touch which tile.
//!
//! Binning runs in fixed-size chunks of primitives; each chunk counting-sorts its own
//! (tile, primitive) pairs. A tile then walks the chunks in order, so it sees its
//! primitives in input order whatever the thread count, with no locks and no global sort.
use rayon::prelude::*;

/// Tile side, output pixels. 32 keeps a supersampled tile's depth and colour buffers
/// (64x64 samples at 2x) in L2 cache while leaving ~900 tiles at 720p to balance.
pub(crate) const TILE_PX: u32 = 32;

/// Primitives per binning chunk; fixed so the result does not depend on the machine.
pub(crate) const BIN_CHUNK: usize = 1 << 16;

/// The tiling of a supersampled image.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TileGrid {
    /// Tile side, samples.
    pub size: u32,
    pub tiles_x: u32,
    pub tiles_y: u32,
    /// Image size, samples.
    pub width: u32,
    pub height: u32,
}

impl TileGrid {
    /// Grid for a `width` x `height` pixel image at `ss` samples per pixel axis.
    pub fn new(width: u32, height: u32, ss: u32) -> Self {
        let size = TILE_PX * ss;
        Self {
            size,
            tiles_x: width.div_ceil(TILE_PX),
            tiles_y: height.div_ceil(TILE_PX),
            width: width * ss,
            height: height * ss,
        }
    }

    /// Number of tiles.
    pub fn count(&self) -> usize {
        self.tiles_x as usize * self.tiles_y as usize
    }

    /// Sample rectangle `[x0, x1) x [y0, y1)` of tile `t` (row-major tile index); edge
    /// tiles are cut to the image.
    pub fn rect(&self, t: usize) -> [u32; 4] {
        let (tx, ty) = (t as u32 % self.tiles_x, t as u32 / self.tiles_x);
        let (x0, y0) = (tx * self.size, ty * self.size);
        [
            x0,
            y0,
            (x0 + self.size).min(self.width),
            (y0 + self.size).min(self.height),
        ]
    }

    /// Inclusive tile index range covering sample coordinates `[lo, hi]` along an axis
    /// with `n` tiles, or `None` if the interval misses the image (or is NaN).
    #[inline]
    fn tile_range(&self, lo: f32, hi: f32, n: u32, extent: u32) -> Option<(u32, u32)> {
        if !(hi >= 0.0 && lo < extent as f32) {
            return None;
        }
        let s = self.size as f32;
        // Float-to-int casts saturate, so far off-screen coordinates are safe.
        Some(((lo / s).max(0.0) as u32, ((hi / s) as u32).min(n - 1)))
    }

    /// Calls `emit` with every tile a capsule may touch: the segment `a`-`b` (samples)
    /// swept by a disc of radius `r` (samples). Walks tile rows and only visits the tiles
    /// the segment crosses there, so long diagonal segments stay cheap.
    #[inline]
    pub fn cover_capsule(&self, a: [f32; 2], b: [f32; 2], r: f32, mut emit: impl FnMut(u32)) {
        let Some((ty0, ty1)) = self.tile_range(
            a[1].min(b[1]) - r,
            a[1].max(b[1]) + r,
            self.tiles_y,
            self.height,
        ) else {
            return;
        };
        let s = self.size as f32;
        for ty in ty0..=ty1 {
            let Some((xlo, xhi)) = capsule_x_span(a, b, r, ty as f32 * s, (ty + 1) as f32 * s)
            else {
                continue;
            };
            if let Some((tx0, tx1)) = self.tile_range(xlo, xhi, self.tiles_x, self.width) {
                for tx in tx0..=tx1 {
                    emit(ty * self.tiles_x + tx);
                }
            }
        }
    }

    /// Calls `emit` with every tile overlapping the sample-space box `[lo, hi]`.
    #[inline]
    pub fn cover_box(&self, lo: [f32; 2], hi: [f32; 2], mut emit: impl FnMut(u32)) {
        let (Some((tx0, tx1)), Some((ty0, ty1))) = (
            self.tile_range(lo[0], hi[0], self.tiles_x, self.width),
            self.tile_range(lo[1], hi[1], self.tiles_y, self.height),
        ) else {
            return;
        };
        for ty in ty0..=ty1 {
            for tx in tx0..=tx1 {
                emit(ty * self.tiles_x + tx);
            }
        }
    }
}

/// Horizontal extent `[x_lo, x_hi]` of the part of the capsule (segment `a`-`b`, radius
/// `r`) that lies in the horizontal band `y_lo <= y <= y_hi`, conservatively: the span of
/// centre-line points within `r` of the band, widened by `r`. `None` if it misses the band.
#[inline]
#[allow(clippy::neg_cmp_op_on_partial_ord)] // `!(a <= b)` also rejects NaN
pub(crate) fn capsule_x_span(
    a: [f32; 2],
    b: [f32; 2],
    r: f32,
    y_lo: f32,
    y_hi: f32,
) -> Option<(f32, f32)> {
    let dy = b[1] - a[1];
    let (t0, t1) = if dy.abs() < 1e-12 {
        if a[1] < y_lo - r || a[1] > y_hi + r {
            return None;
        }
        (0.0, 1.0)
    } else {
        let u = (y_lo - r - a[1]) / dy;
        let v = (y_hi + r - a[1]) / dy;
        (u.min(v).max(0.0), u.max(v).min(1.0))
    };
    if !(t0 <= t1) {
        return None;
    }
    let dx = b[0] - a[0];
    let (x0, x1) = (a[0] + t0 * dx, a[0] + t1 * dx);
    Some((x0.min(x1) - r, x0.max(x1) + r))
}

/// One chunk's bins: CSR over tiles of primitive records.
#[derive(Debug)]
struct ChunkBins<T> {
    /// `tile count + 1` offsets into `items`; empty when the chunk binned nothing.
    starts: Vec<u32>,
    items: Vec<T>,
}

/// Primitive records binned to tiles, in input order within each tile.
#[derive(Debug)]
pub(crate) struct Bins<T> {
    chunks: Vec<ChunkBins<T>>,
}

impl<T: Copy + Send + Sync> Bins<T> {
    /// Bins primitives `0..n` in chunks of [`BIN_CHUNK`]. `cover(range, out)` pushes
    /// `(tile, record)` for every tile that each primitive of `range` may touch, primitives
    /// in order (tiles in any order; one push per tile and primitive).
    pub fn build<F>(grid: &TileGrid, n: usize, cover: F) -> Self
    where
        F: Fn(std::ops::Range<usize>, &mut Vec<(u32, T)>) + Sync,
    {
        let tiles = grid.count();
        let chunks = (0..n.div_ceil(BIN_CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut pairs = Vec::new();
                cover(c * BIN_CHUNK..((c + 1) * BIN_CHUNK).min(n), &mut pairs);
                if pairs.is_empty() {
                    return ChunkBins {
                        starts: Vec::new(),
                        items: Vec::new(),
                    };
                }
                // Counting sort by tile keeps primitive order inside each tile.
                let mut starts = vec![0u32; tiles + 1];
                for &(t, _) in &pairs {
                    starts[t as usize + 1] += 1;
                }
                for k in 0..tiles {
                    starts[k + 1] += starts[k];
                }
                let mut fill = starts.clone();
                // Placeholder fill; every slot is overwritten since `fill` walks each
                // tile's range from its start to the next tile's start.
                let mut items = vec![pairs[0].1; pairs.len()];
                for (t, item) in pairs {
                    items[fill[t as usize] as usize] = item;
                    fill[t as usize] += 1;
                }
                ChunkBins { starts, items }
            })
            .collect();
        Self { chunks }
    }

    /// Records binned to tile `t`, in input order.
    pub fn tile(&self, t: usize) -> impl Iterator<Item = &T> + '_ {
        self.chunks
            .iter()
            .filter(|c| !c.items.is_empty())
            .flat_map(move |c| c.items[c.starts[t] as usize..c.starts[t + 1] as usize].iter())
    }

    /// Total number of (tile, record) entries.
    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.chunks.iter().map(|c| c.items.len()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_covers_image() {
        let g = TileGrid::new(100, 50, 2);
        assert_eq!((g.tiles_x, g.tiles_y, g.size), (4, 2, 64));
        assert_eq!(g.rect(3), [192, 0, 200, 64]);
        assert_eq!(g.rect(7), [192, 64, 200, 100]);
    }

    #[test]
    fn capsule_visits_only_crossed_tiles() {
        let g = TileGrid::new(320, 320, 1); // 10 x 10 tiles of 32 samples
        let mut hit = Vec::new();
        // Main diagonal: each tile row touches its own diagonal tile and, through the
        // radius, at most its neighbours.
        g.cover_capsule([1.0, 1.0], [319.0, 319.0], 0.5, |t| hit.push(t));
        assert!(hit.len() <= 30, "{} tiles", hit.len());
        for d in 0..10 {
            assert!(hit.contains(&(d * 10 + d)));
        }
        hit.clear();
        g.cover_capsule([-1e30, 5.0], [1e30, 5.0], 1.0, |t| hit.push(t));
        assert_eq!(hit, (0..10).collect::<Vec<_>>());
        hit.clear();
        g.cover_capsule([f32::NAN, 5.0], [3.0, 5.0], 1.0, |t| hit.push(t));
        g.cover_capsule([-50.0, -50.0], [-10.0, -10.0], 1.0, |t| hit.push(t));
        assert!(hit.is_empty());
    }

    #[test]
    fn span_is_conservative() {
        // Horizontal segment in the band, and a steep one.
        assert_eq!(
            capsule_x_span([0.0, 5.0], [10.0, 5.0], 1.0, 0.0, 10.0),
            Some((-1.0, 11.0))
        );
        assert_eq!(
            capsule_x_span([0.0, 5.0], [10.0, 5.0], 1.0, 7.0, 10.0),
            None
        );
        let (lo, hi) = capsule_x_span([0.0, 0.0], [10.0, 100.0], 1.0, 50.0, 50.0).unwrap();
        assert!(lo <= 5.0 - 1.0 && hi >= 5.0 + 1.0 && hi - lo < 3.0);
    }

    #[test]
    fn bins_keep_input_order_per_tile() {
        let g = TileGrid::new(64, 32, 1); // 2 x 1 tiles
        let n = BIN_CHUNK * 2 + 5;
        // Even primitives in tile 0, odd ones in both tiles.
        let bins = Bins::build(&g, n, |range, out| {
            for i in range {
                out.push((0, i as u32));
                if i % 2 == 1 {
                    out.push((1, i as u32));
                }
            }
        });
        let t0: Vec<u32> = bins.tile(0).copied().collect();
        let t1: Vec<u32> = bins.tile(1).copied().collect();
        assert_eq!(t0, (0..n as u32).collect::<Vec<_>>());
        assert_eq!(t1, (0..n as u32).filter(|i| i % 2 == 1).collect::<Vec<_>>());
        assert_eq!(bins.len(), n + n / 2);
    }
}
