//! The MAC grid: cell-centred scalars, face-centred velocity components, domain walls and
//! trilinear interpolation.
use rayon::prelude::*;

/// The kind of a domain side.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wall {
    /// A solid, no-through-flow wall (normal velocity 0).
    Closed,
    /// Open to the air: pressure 0 on the wall, water may leave.
    Open,
}

/// The six domain sides in the order -x, +x, -y, +y, -z, +z.
pub type Walls = [Wall; 6];

/// A uniform MAC grid of `dims` = [nx, ny, nz] cubic cells of edge `h` m whose minimum
/// corner is `origin` (m). Cell (i, j, k) has flat index i + nx (j + ny k); its centre is at
/// origin + h (i + ½, j + ½, k + ½). The face lattice of axis a has dims + 1 along a, and its
/// sample (i, j, k) sits at the cell centre shifted by -h/2 along a.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MacGrid {
    /// Cells along x, y, z.
    pub dims: [usize; 3],
    /// Cell edge, m.
    pub h: f64,
    /// Minimum corner of the domain, m.
    pub origin: [f64; 3],
}

impl MacGrid {
    /// A grid of `dims` cells of edge `h` m from `origin` (m).
    pub fn new(dims: [usize; 3], h: f64, origin: [f64; 3]) -> MacGrid {
        assert!(dims.iter().all(|&n| n >= 1) && h > 0.0, "grid needs at least one cell and h > 0");
        MacGrid { dims, h, origin }
    }
    /// Number of cells.
    pub fn cell_count(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }
    /// Flat index of cell (i, j, k).
    #[inline]
    pub fn idx(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }
    /// (i, j, k) of flat cell index `c`.
    #[inline]
    pub fn ijk(&self, c: usize) -> [usize; 3] {
        let nx = self.dims[0];
        let ny = self.dims[1];
        [c % nx, (c / nx) % ny, c / (nx * ny)]
    }
    /// Centre of cell (i, j, k), m.
    #[inline]
    pub fn center(&self, [i, j, k]: [usize; 3]) -> [f64; 3] {
        let h = self.h;
        [self.origin[0] + h * (i as f64 + 0.5), self.origin[1] + h * (j as f64 + 0.5), self.origin[2] + h * (k as f64 + 0.5)]
    }
    /// Centres of all cells, #cells by 3, in flat index order (m).
    pub fn centers(&self) -> Vec<[f64; 3]> {
        (0..self.cell_count()).into_par_iter().map(|c| self.center(self.ijk(c))).collect()
    }
    /// Dims of the face lattice of `axis`.
    #[inline]
    pub fn face_dims(&self, axis: usize) -> [usize; 3] {
        let mut d = self.dims;
        d[axis] += 1;
        d
    }
    /// Position of sample (0, 0, 0) of the cell-centred lattice (`axis` None) or of the face
    /// lattice of `axis`, m.
    pub fn lattice_origin(&self, axis: Option<usize>) -> [f64; 3] {
        let mut o = [self.origin[0] + 0.5 * self.h, self.origin[1] + 0.5 * self.h, self.origin[2] + 0.5 * self.h];
        if let Some(a) = axis {
            o[a] = self.origin[a];
        }
        o
    }
    /// Position of sample `ijk` of the face lattice of `axis`, m.
    #[inline]
    pub fn face_pos(&self, axis: usize, ijk: [usize; 3]) -> [f64; 3] {
        let mut p = self.center(ijk);
        p[axis] -= 0.5 * self.h;
        p
    }
    /// Domain maximum corner, m.
    pub fn max_corner(&self) -> [f64; 3] {
        std::array::from_fn(|a| self.origin[a] + self.h * self.dims[a] as f64)
    }
    /// Clamps `p` into the domain box.
    #[inline]
    pub fn clamp(&self, p: [f64; 3]) -> [f64; 3] {
        let hi = self.max_corner();
        std::array::from_fn(|a| p[a].clamp(self.origin[a], hi[a]))
    }
}

/// Flat index of (i, j, k) in a lattice of `dims`.
#[inline]
pub fn lidx(dims: [usize; 3], i: usize, j: usize, k: usize) -> usize {
    i + dims[0] * (j + dims[1] * k)
}

/// (i, j, k) of flat index `c` in a lattice of `dims`.
#[inline]
pub fn lijk(dims: [usize; 3], c: usize) -> [usize; 3] {
    [c % dims[0], (c / dims[0]) % dims[1], c / (dims[0] * dims[1])]
}

/// The 8 trilinear stencil indices and weights of point `p` (m) in a lattice of `dims`
/// samples spaced `h` m from `origin` (m); points outside are clamped to the lattice.
#[inline]
pub fn stencil(dims: [usize; 3], origin: [f64; 3], h: f64, p: [f64; 3]) -> ([usize; 8], [f64; 8]) {
    let mut base = [0usize; 3];
    let mut f = [0.0f64; 3];
    for a in 0..3 {
        let x = (p[a] - origin[a]) / h;
        if dims[a] == 1 {
            base[a] = 0;
            f[a] = 0.0;
            continue;
        }
        let x = x.clamp(0.0, (dims[a] - 1) as f64);
        let b = (x.floor() as usize).min(dims[a] - 2);
        base[a] = b;
        f[a] = x - b as f64;
    }
    let mut idx = [0usize; 8];
    let mut w = [0.0f64; 8];
    for c in 0..8 {
        let (dx, dy, dz) = (c & 1, (c >> 1) & 1, (c >> 2) & 1);
        let i = (base[0] + dx).min(dims[0] - 1);
        let j = (base[1] + dy).min(dims[1] - 1);
        let k = (base[2] + dz).min(dims[2] - 1);
        idx[c] = lidx(dims, i, j, k);
        let wx = if dx == 1 { f[0] } else { 1.0 - f[0] };
        let wy = if dy == 1 { f[1] } else { 1.0 - f[1] };
        let wz = if dz == 1 { f[2] } else { 1.0 - f[2] };
        w[c] = wx * wy * wz;
    }
    (idx, w)
}

/// Trilinear interpolation of `values` (a lattice of `dims`, spacing `h`, sample 0 at
/// `origin`) at `p`, clamped to the lattice.
#[inline]
pub fn sample(values: &[f64], dims: [usize; 3], origin: [f64; 3], h: f64, p: [f64; 3]) -> f64 {
    let (idx, w) = stencil(dims, origin, h, p);
    (0..8).map(|c| w[c] * values[idx[c]]).sum()
}

/// `sample`, with the minimum and maximum of the stencil values (for limiters).
#[inline]
pub fn sample_bounds(values: &[f64], dims: [usize; 3], origin: [f64; 3], h: f64, p: [f64; 3]) -> (f64, f64, f64) {
    let (idx, w) = stencil(dims, origin, h, p);
    let mut s = 0.0;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for c in 0..8 {
        let v = values[idx[c]];
        s += w[c] * v;
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (s, lo, hi)
}

/// Face velocities of a MAC grid: `u[a]` is the a-component on the face lattice of axis a
/// (`MacGrid::face_dims(a)` samples), m/s.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceField {
    /// Components x, y, z, each on its own face lattice, m/s.
    pub u: [Vec<f64>; 3],
}

impl FaceField {
    /// All-zero face velocities on `grid`.
    pub fn zeros(grid: &MacGrid) -> FaceField {
        FaceField { u: std::array::from_fn(|a| { let d = grid.face_dims(a); vec![0.0; d[0] * d[1] * d[2]] }) }
    }
    /// Velocity at `p` (m), interpolating each component on its lattice, m/s.
    #[inline]
    pub fn at(&self, grid: &MacGrid, p: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|a| sample(&self.u[a], grid.face_dims(a), grid.lattice_origin(Some(a)), grid.h, p))
    }
    /// Largest |component| over all faces, m/s.
    pub fn max_abs(&self) -> f64 {
        self.u.iter().map(|c| c.par_iter().fold(|| 0.0f64, |m, &x| m.max(x.abs())).reduce(|| 0.0, f64::max)).fold(0.0, f64::max)
    }
    /// Cell-centred velocity (average of the two faces per axis), #cells by 3, m/s.
    pub fn cell_centered(&self, grid: &MacGrid) -> Vec<[f64; 3]> {
        (0..grid.cell_count())
            .into_par_iter()
            .map(|c| {
                let [i, j, k] = grid.ijk(c);
                std::array::from_fn(|a| {
                    let d = grid.face_dims(a);
                    let mut q = [i, j, k];
                    let lo = self.u[a][lidx(d, q[0], q[1], q[2])];
                    q[a] += 1;
                    0.5 * (lo + self.u[a][lidx(d, q[0], q[1], q[2])])
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trilinear_reproduces_linear_fields_on_every_lattice() {
        let g = MacGrid::new([5, 4, 3], 0.1, [-0.2, 0.0, 0.3]);
        for axis in [None, Some(0), Some(1), Some(2)] {
            let d = axis.map_or(g.dims, |a| g.face_dims(a));
            let o = g.lattice_origin(axis);
            let f = |p: [f64; 3]| 1.0 + 2.0 * p[0] - 3.0 * p[1] + 0.5 * p[2];
            let vals: Vec<f64> = (0..d[0] * d[1] * d[2])
                .map(|c| { let q = lijk(d, c); f(std::array::from_fn(|a| o[a] + g.h * q[a] as f64)) })
                .collect();
            let p = [0.01, 0.17, 0.41];
            assert!((sample(&vals, d, o, g.h, p) - f(p)).abs() < 1e-12);
        }
        assert_eq!(g.ijk(g.idx(3, 2, 1)), [3, 2, 1]);
    }
}
