//! The near grid: a uniform grid over the body whose every cell lists the triangles within
//! a margin of it, so that pushout answers a particle from its own cell.
//!
//! A triangle left off a cell's list is farther than the margin `m` from every point of the
//! cell. So for a point in the cell, the nearest listed triangle closer than `m` is the body's
//! closest, and when no listed triangle is that close the body is at least `m` away. A cell
//! whose list is empty has no surface within `m` anywhere in it, so its side (inside or
//! outside) is that of every cell it touches without crossing a listed cell: a flood fill
//! from the grid border marks the outside. Pushout only needs to know "at least the thickness
//! out" or the exact closest point, so with `m` at least the thickness a particle costs a cell
//! lookup and a few triangle tests, and building the grid costs no distance query at all.
//!
//! An empty outside cell also knows how far it is from every sub-cell a triangle may come
//! within `m` of: r − 1 cells for a cell with r rings of empty cells around it, and for a cell
//! next to a listed one, how many sub-cells lie between it and its neighbours' reached
//! sub-cells. A point in it is at least the margin plus that gap, plus its own depth in its
//! cell, from the body, which lets pushout skip the queries of the next particles out along a
//! strand.
//!
//! A listed cell also keeps a bit per sub-cell (4×4×4 of them) saying whether any listed
//! triangle may come within `m` of that sub-cell. Hair a few millimetres off the skin mostly
//! lands in a sub-cell whose bit is clear, and is then answered without scanning the list.
use glam::{Vec3, Vec4};
use rayon::prelude::*;

use super::{regular_distance2, slot_distance2, triangle_box, BodyDistance, ClosestPoint};

/// A cell beyond the margin of every triangle, by side. After the build an outside cell holds
/// 1 + its gap instead: the Chebyshev distance in sub-cells from the cell to the nearest
/// sub-cell a triangle may reach, 0 (`OUTSIDE`) to (`MAX_RINGS` − 1)·`SUB`.
const OUTSIDE: u8 = 1;
const INSIDE: u8 = u8::MAX;

/// Rings of empty cells counted around an outside cell, at most.
const MAX_RINGS: u8 = 8;

/// Sub-cells per cell along each axis: `SUB`³ = 64 bits per listed cell.
const SUB: usize = 4;
const _: () = assert!(SUB == 4, "reached_sub_cells tests a row of 4 sub-cells at once");

/// Chunks of z-slabs the grid is built in, about (a few per thread, for balance).
const BUILD_CHUNKS: usize = 32;

/// The near grid of one body pose (lists hold BVH leaf slots).
#[derive(Clone, Debug, PartialEq)]
pub struct NearGrid {
    origin: [f32; 3],
    cell: f32,
    dims: [usize; 3],
    /// SUB / cell (1/m), and the grid's size in sub-cells, for the lookup.
    inv_sub: f32,
    sub_dims: [f32; 3],
    /// Per slot: its triangle's box (lowest corner, highest corner) and plane (unit normal,
    /// offset; zero for a zero-area triangle), the two cheap lower bounds tried before the
    /// exact distance.
    boxes: Vec<[f32; 6]>,
    planes: Vec<[f32; 4]>,
    /// Rounding allowance of the plane bound, m.
    plane_slack: f32,
    /// Distance within which every triangle is listed, m.
    margin: f32,
    /// CSR offsets into `entries` per cell (x fastest), #cells + 1.
    offsets: Vec<u32>,
    /// Listed slots, in slot order per cell.
    entries: Vec<u32>,
    /// Per cell: 0 when listed, `INSIDE`, or for an empty outside cell 1 + its gap in sub-cells
    /// to the nearest reached sub-cell (see `OUTSIDE`).
    side: Vec<u8>,
    /// Per cell: bit `x + SUB·(y + SUB·z)` set when a listed triangle may come within the
    /// margin of that sub-cell (0 for a cell with an empty list).
    reached: Vec<u64>,
    /// Per entry: the same bits for that entry's triangle alone, so that a query skips the
    /// triangles that cannot reach its sub-cell without reading them.
    masks: Vec<u64>,
}

/// What the near grid knows at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NearAnswer {
    /// The body's closest point, which is nearer than the margin.
    Closest(ClosestPoint),
    /// No triangle is within the margin: the unsigned distance is at least the margin, side
    /// unknown.
    Clear,
    /// At least this far outside the body, m (an empty outside cell, or off the grid): the
    /// margin or more, plus the cell's gap to the nearest reached sub-cell and the point's
    /// depth in its cell.
    Outside(f32),
    /// At least the margin inside the body.
    Inside,
}

/// Whether `q` (a triangle's plane, [`triangle_plane`]) is no plane: the triangle is a sliver.
#[inline]
fn no_plane(q: &[f32; 4]) -> bool {
    q[..3] == [0.0; 3]
}

/// How far from a cell's centre (cell edge `size` m) the plane `q` may pass and a triangle on
/// it still come within the margin (grown by `grow`) of the cell: the grown margin plus the
/// cell's half extent along the plane's normal, `size/2 · (|n_x| + |n_y| + |n_z|)` (at most
/// the half diagonal, reached by a diagonal normal), a hair more against rounding.
#[inline]
fn plane_reach(q: &[f32; 4], size: f32, grow: f32) -> f32 {
    grow + 0.5 * size * (q[0].abs() + q[1].abs() + q[2].abs()) * (1.0 + 1e-5)
}

/// Whether a triangle with plane `q` may come within the margin (grown by `grow`) of that
/// cell: a cell farther than the margin from the plane is farther from the triangle. A
/// zero-area triangle (no plane) always may.
#[inline]
fn plane_reaches(q: &[f32; 4], lo: [f32; 3], size: f32, grow: f32) -> bool {
    if no_plane(q) {
        return true;
    }
    let centre = Vec3::from_array(lo) + Vec3::splat(0.5 * size);
    (Vec3::new(q[0], q[1], q[2]).dot(centre) - q[3]).abs() <= plane_reach(q, size, grow)
}

/// The sub-cells (of edge `sub` m, `SUB`³ of them from the corner `base`) that each triangle
/// of `list` may come within the margin (grown by `grow`) of, as bits `x + SUB·(y + SUB·z)`:
/// those its grown box touches whose centre is within reach of its plane. Writes each
/// triangle's bits to `masks` (as long as `list`) and returns their union.
fn reached_sub_cells(list: &[u32], boxes: &[[f32; 6]], planes: &[[f32; 4]], base: [f32; 3], sub: f32, grow: f32, masks: &mut [u64]) -> u64 {
    let inv_sub = 1.0 / sub;
    // `as` truncates towards zero and saturates negatives to 0: the floor, clamped below.
    let to_sub = |x: f32| ((x * inv_sub) as usize).min(SUB - 1);
    let mut all = 0u64;
    for (&slot, mask) in list.iter().zip(masks.iter_mut()) {
        let (b, q) = (&boxes[slot as usize], &planes[slot as usize]);
        let reach = plane_reach(q, sub, grow);
        let mut bits = 0u64;
        let s0: [usize; 3] = std::array::from_fn(|k| to_sub(b[k] - grow - base[k]));
        let s1: [usize; 3] = std::array::from_fn(|k| to_sub(b[k + 3] + grow - base[k]));
        // The plane's height at the centre of sub-cell s0, and its step per sub-cell.
        let h0 = (0..3).map(|k| q[k] * (base[k] + (s0[k] as f32 + 0.5) * sub)).sum::<f32>() - q[3];
        let step = [q[0] * sub, q[1] * sub, q[2] * sub];
        // Per row along x, the sub-cells the box touches whose centre is within reach of the
        // plane (all of them for a zero-area triangle, which has no plane). The heights of a
        // row's SUB = 4 centres at once, stepped from row to row (the few ulps that adds are
        // far inside the reach's allowance for rounding).
        let reach = Vec4::splat(if no_plane(q) { f32::INFINITY } else { reach });
        let in_box = ((1u64 << (s1[0] + 1)) - 1) & !((1u64 << s0[0]) - 1);
        let (dy, dz) = (Vec4::splat(step[1]), Vec4::splat(step[2]));
        let mut plane_z = Vec4::splat(h0) + (Vec4::new(0.0, 1.0, 2.0, 3.0) - Vec4::splat(s0[0] as f32)) * step[0];
        for z in s0[2]..=s1[2] {
            let mut h = plane_z;
            for y in s0[1]..=s1[1] {
                let row = h.abs().cmple(reach).bitmask() as u64;
                bits |= (row & in_box) << (SUB * (y + SUB * z));
                h += dy;
            }
            plane_z += dz;
        }
        *mask = bits;
        all |= bits;
    }
    all
}

/// The plane of triangle `t`: unit normal and offset, or zeros for a sliver (its normal is
/// noise, so it gets no plane bound).
fn triangle_plane(t: &[[f32; 3]; 3]) -> [f32; 4] {
    let (p0, p1, p2) = (Vec3::from_array(t[0]), Vec3::from_array(t[1]), Vec3::from_array(t[2]));
    let n = (p1 - p0).cross(p2 - p0);
    let len = n.length();
    let scale2 = (p1 - p0).length_squared().max((p2 - p0).length_squared()).max((p2 - p1).length_squared());
    if !(len * len > 1e-8 * scale2 * scale2) {
        return [0.0; 4];
    }
    let n = n / len;
    [n.x, n.y, n.z, n.dot((p0 + p1 + p2) / 3.0)]
}

/// Marks `OUTSIDE` every `INSIDE` cell of `side` (#cells, x fastest, `dims`) that empty cells
/// connect to the grid's border, and the empty border cells themselves.
fn flood_outside(side: &mut [u8], dims: [usize; 3]) {
    let strides = [1usize, dims[0], dims[0] * dims[1]];
    let at = |x: usize, y: usize, z: usize| x + dims[0] * (y + dims[1] * z);
    let border = |c: [usize; 3]| (0..3).any(|k| c[k] == 0 || c[k] + 1 == dims[k]);
    let mut stack: Vec<usize> = Vec::new();
    // The border cells are marked without being expanded: they seed their empty interior
    // neighbours instead, so every cell on the stack is interior and has all six neighbours.
    let mut seeds = Vec::new();
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                if border([x, y, z]) && side[at(x, y, z)] == INSIDE {
                    side[at(x, y, z)] = OUTSIDE;
                    seeds.push([x, y, z]);
                }
            }
        }
    }
    for c in seeds {
        for k in 0..3 {
            for n in [c[k].wrapping_sub(1), c[k] + 1] {
                let mut m = c;
                m[k] = n;
                if n < dims[k] && !border(m) && side[at(m[0], m[1], m[2])] == INSIDE {
                    side[at(m[0], m[1], m[2])] = OUTSIDE;
                    stack.push(at(m[0], m[1], m[2]));
                }
            }
        }
    }
    while let Some(idx) = stack.pop() {
        for s in strides {
            for n in [idx - s, idx + s] {
                if side[n] == INSIDE {
                    side[n] = OUTSIDE;
                    stack.push(n);
                }
            }
        }
    }
}

/// Per cell of a grid (`dims`, x fastest) whose cells are `listed` or not: the Chebyshev
/// distance in cells to the nearest listed cell, at most `cap` (cells off the grid count as
/// not listed). Separable: the distance along x first, then per axis the least over the line
/// of max(|offset|, the distance so far).
fn rings_to_listed(listed: &[bool], dims: [usize; 3], cap: u8) -> Vec<u8> {
    let row = dims[0];
    let mut d: Vec<u8> = vec![cap; listed.len()];
    d.par_chunks_mut(row).zip(listed.par_chunks(row)).for_each(|(d, listed)| {
        // Along x the input is 0 or `cap`, so two sweeps give the distance exactly.
        let mut run = cap;
        for (d, &l) in d.iter_mut().zip(listed) {
            run = if l { 0 } else { run.saturating_add(1).min(cap) };
            *d = run;
        }
        run = cap;
        for (d, &l) in d.iter_mut().zip(listed).rev() {
            run = if l { 0 } else { run.saturating_add(1).min(cap) };
            *d = (*d).min(run);
        }
    });
    // Along y, then z: whole rows at once, so the loops over x vectorize.
    for k in 1..3 {
        let (lines, stride) = (dims[k], if k == 1 { row } else { row * dims[1] });
        let src = d.clone();
        d.par_chunks_mut(lines * stride).zip(src.par_chunks(lines * stride)).for_each(|(out, src)| {
            for i in 0..lines {
                for off in 1..=cap as usize {
                    for j in [i.wrapping_sub(off), i + off] {
                        if j < lines {
                            let (o, s) = (&mut out[i * stride..(i + 1) * stride], &src[j * stride..(j + 1) * stride]);
                            for (o, &s) in o.iter_mut().zip(s) {
                                *o = (*o).min(s.max(off as u8));
                            }
                        }
                    }
                }
            }
        });
    }
    d
}

/// Per neighbour offset (dx, dy, dz) ∈ {−1, 0, 1}³ (index (dx+1) + 3(dy+1) + 9(dz+1)) and
/// gap k < SUB: the sub-cells of that neighbour within a Chebyshev distance of k sub-cells of
/// the centre cell (along an axis the neighbour is offset on, its sub-cells 0..SUB are 0..SUB
/// sub-cells away on the near side; along the others, none).
fn gap_masks() -> [[u64; SUB]; 27] {
    let mut masks = [[0u64; SUB]; 27];
    for (d, m) in masks.iter_mut().enumerate() {
        let off = [d % 3, (d / 3) % 3, d / 9].map(|o| o as i32 - 1);
        for bit in 0..SUB * SUB * SUB {
            let at = [bit % SUB, (bit / SUB) % SUB, bit / (SUB * SUB)];
            let gap = (0..3)
                .map(|k| match off[k] {
                    1 => at[k],
                    -1 => SUB - 1 - at[k],
                    _ => 0,
                })
                .max()
                .unwrap();
            for (k, mk) in m.iter_mut().enumerate() {
                if gap <= k {
                    *mk |= 1 << bit;
                }
            }
        }
    }
    masks
}

/// For every outside cell of `side` next to a listed cell (`OUTSIDE`: a gap of 0), its gap in
/// sub-cells to the nearest sub-cell `reached` (#cells) by its neighbours' triangles, at most
/// `SUB` (the cells beyond the neighbours are that far).
fn next_to_listed_gaps(side: &mut [u8], reached: &[u64], dims: [usize; 3]) {
    let masks = gap_masks();
    let slab = dims[0] * dims[1];
    side.par_chunks_mut(slab).enumerate().for_each(|(z, plane)| {
        let span = |c: usize, k: usize| c.saturating_sub(1)..(c + 2).min(dims[k]);
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                if plane[x + dims[0] * y] != OUTSIDE {
                    continue;
                }
                let mut gap = SUB;
                for nz in span(z, 2) {
                    for ny in span(y, 1) {
                        let row = dims[0] * (ny + dims[1] * nz);
                        for nx in span(x, 0) {
                            let m = reached[row + nx];
                            if m != 0 {
                                let d = (nx + 1 - x) + 3 * (ny + 1 - y) + 9 * (nz + 1 - z);
                                gap = gap.min(masks[d].iter().position(|&mk| m & mk != 0).unwrap_or(SUB));
                            }
                        }
                    }
                }
                plane[x + dims[0] * y] = 1 + gap as u8;
            }
        }
    });
}

impl NearGrid {
    /// The grid of `body`'s current pose: cells of about `cell` m (at most 256 along the
    /// longest axis), triangles listed within `margin` m.
    pub(super) fn new(body: &BodyDistance, margin: f32, cell: f32) -> NearGrid {
        NearGrid::build(body, margin, cell, BUILD_CHUNKS)
    }

    /// [`NearGrid::new`] built in about `chunks` chunks of z-slabs (the same grid for any count).
    fn build(body: &BodyDistance, margin: f32, cell: f32, chunks: usize) -> NearGrid {
        let margin = margin.max(0.0);
        // Per slot: the box and plane of its triangle, for the cells it goes into and for the
        // queries' cheap rejects.
        let boxes: Vec<[f32; 6]> = body
            .slot_positions
            .par_iter()
            .map(|t| {
                let (a, b) = triangle_box(t);
                [a[0], a[1], a[2], b[0], b[1], b[2]]
            })
            .collect();
        let planes: Vec<[f32; 4]> = body.slot_positions.par_iter().map(triangle_plane).collect();
        // The whole body's box is the BVH root's.
        let (lo, hi) = body.nodes.first().map_or(([0.0; 3], [0.0; 3]), |n| (n.min, n.max));
        // One cell beyond the margin all round: every point off the grid is more than the
        // margin outside, and the border cells are empty and outside (the fill's seeds).
        let extent = (0..3).map(|k| hi[k] - lo[k] + 2.0 * margin).fold(0f32, f32::max);
        let cell = cell.max(extent / 254.0).max(1e-6);
        let pad = margin + cell;
        let origin: [f32; 3] = std::array::from_fn(|k| lo[k] - pad);
        let dims: [usize; 3] = std::array::from_fn(|k| ((hi[k] - lo[k] + 2.0 * pad) / cell).ceil().max(1.0) as usize + 1);
        let n = dims[0] * dims[1] * dims[2];
        // `as` truncates towards zero and saturates negatives to 0: the floor, clamped below.
        let to_cell = |x: f32, k: usize| (((x - origin[k]) / cell) as usize).min(dims[k] - 1);
        let corner = |c: [usize; 3]| -> [f32; 3] { std::array::from_fn(|k| origin[k] + c[k] as f32 * cell) };
        // f32 rounding: list a triangle a hair beyond the margin rather than miss one inside it.
        let grow = margin * (1.0 + 1e-5) + 1e-6 * extent;
        // Built in chunks of whole z-slabs of cells, in parallel: a chunk goes through the slots
        // in slot order and keeps the (cell, slot) pairs in its cells, so every cell's list
        // comes out in slot order however the slabs are chunked.
        let slab = dims[0] * dims[1];
        let chunk_slabs = dims[2].div_ceil(chunks.max(1)).max(1);
        let chunk_z: Vec<std::ops::Range<usize>> =
            (0..dims[2]).step_by(chunk_slabs).map(|z| z..(z + chunk_slabs).min(dims[2])).collect();
        // Per slot, the cells its margin box touches (lowest and highest along each axis).
        let slot_cells: Vec<[[usize; 3]; 2]> = boxes
            .par_iter()
            .map(|b| [std::array::from_fn(|k| to_cell(b[k] - grow, k)), std::array::from_fn(|k| to_cell(b[k + 3] + grow, k))])
            .collect();
        let mut offsets = vec![0u32; n + 1];
        // Per chunk, the pairs of cells (from the chunk's first) and slots, in slot order, of
        // the cells within a slot's margin box whose centre is within reach of its plane; each
        // cell's count into `offsets`.
        let pairs: Vec<Vec<(u32, u32)>> = offsets[..n]
            .par_chunks_mut(chunk_slabs * slab)
            .zip(chunk_z.par_iter())
            .map(|(counts, zs)| {
                let mut pairs = Vec::new();
                for (slot, ([c0, c1], q)) in slot_cells.iter().zip(&planes).enumerate() {
                    for z in c0[2].max(zs.start)..=c1[2].min(zs.end - 1) {
                        for y in c0[1]..=c1[1] {
                            for x in c0[0]..=c1[0] {
                                if plane_reaches(q, corner([x, y, z]), cell, grow) {
                                    let c = x + dims[0] * (y + dims[1] * (z - zs.start));
                                    counts[c] += 1;
                                    pairs.push((c as u32, slot as u32));
                                }
                            }
                        }
                    }
                }
                pairs
            })
            .collect();
        let mut bases = Vec::with_capacity(pairs.len() + 1);
        bases.push(0usize);
        for p in &pairs {
            bases.push(bases.last().unwrap() + p.len());
        }
        let total = *bases.last().unwrap();
        offsets[n] = total as u32;
        // Empty cells reached from the border without crossing a listed cell are outside, and
        // know their rings of empty cells (their gaps once the sub-cell bits are known):
        // beside the lists and their sub-cell bits (the fill is sequential).
        let listed: Vec<bool> = offsets[..n].par_iter().map(|&count| count > 0).collect();
        let sides = || {
            let mut side: Vec<u8> = listed.par_iter().map(|&l| if l { 0 } else { INSIDE }).collect();
            let (_, rings) = rayon::join(|| flood_outside(&mut side, dims), || rings_to_listed(&listed, dims, MAX_RINGS));
            // r rings: the listed cells, and so the reached sub-cells, are (r − 1)·SUB sub-cells
            // away or more (cells next to a listed one are refined below).
            side.par_iter_mut().zip(rings.par_iter()).for_each(|(s, &r)| {
                if *s == OUTSIDE {
                    *s = 1 + (r - 1) * SUB as u8;
                }
            });
            side
        };
        // Per chunk: its cells' offsets from their counts, its lists, and per listed cell and
        // entry the sub-cells its triangles may reach.
        let sub = cell / SUB as f32;
        let mut entries = vec![0u32; total];
        let mut reached = vec![0u64; n];
        let mut masks = vec![0u64; total];
        let lists = || {
            let (mut entry_chunks, mut mask_chunks) = (Vec::with_capacity(pairs.len()), Vec::with_capacity(pairs.len()));
            let (mut e_rest, mut m_rest) = (entries.as_mut_slice(), masks.as_mut_slice());
            for p in &pairs {
                let (e, et) = e_rest.split_at_mut(p.len());
                let (m, mt) = m_rest.split_at_mut(p.len());
                entry_chunks.push(e);
                mask_chunks.push(m);
                (e_rest, m_rest) = (et, mt);
            }
            offsets[..n]
                .par_chunks_mut(chunk_slabs * slab)
                .zip(reached.par_chunks_mut(chunk_slabs * slab))
                .zip(entry_chunks.into_par_iter().zip(mask_chunks.into_par_iter()))
                .zip(pairs.par_iter().zip(chunk_z.par_iter()).zip(bases.par_iter()))
                .for_each(|(((offsets, reached), (entries, masks)), ((pairs, zs), &base))| {
                    // Counts to offsets within the chunk's entries.
                    let mut at = 0u32;
                    for o in offsets.iter_mut() {
                        let count = *o;
                        *o = at;
                        at += count;
                    }
                    let mut fill = offsets.to_vec();
                    for &(c, slot) in pairs {
                        entries[fill[c as usize] as usize] = slot;
                        fill[c as usize] += 1;
                    }
                    for (c, (r, (&a, &b))) in reached.iter_mut().zip(offsets.iter().zip(&fill)).enumerate() {
                        let (a, b) = (a as usize, b as usize);
                        if a < b {
                            let g = c + zs.start * slab;
                            let at = [g % dims[0], (g / dims[0]) % dims[1], g / slab];
                            *r = reached_sub_cells(&entries[a..b], &boxes, &planes, corner(at), sub, grow, &mut masks[a..b]);
                        }
                    }
                    for o in offsets.iter_mut() {
                        *o += base as u32;
                    }
                })
        };
        let ((), mut side) = rayon::join(lists, sides);
        next_to_listed_gaps(&mut side, &reached, dims);
        let reach = (0..3).map(|k| lo[k].abs().max(hi[k].abs())).fold(0f32, f32::max) + pad;
        let plane_slack = 8.0 * f32::EPSILON * reach;
        let sub_dims = dims.map(|d| (d * SUB) as f32);
        NearGrid { origin, cell, dims, inv_sub: SUB as f32 / cell, sub_dims, boxes, planes, plane_slack, margin, offsets, entries, side, reached, masks }
    }

    /// Distance within which every triangle is listed, m.
    pub fn margin(&self) -> f32 {
        self.margin
    }

    /// Cell edge length, m.
    pub fn cell_size(&self) -> f32 {
        self.cell
    }

    /// The squared distance (m²) from `p` to the triangle in `slot` of `body` when it is below
    /// `bound2`, else None; the triangle's box and plane are tried first, and reject most.
    #[inline]
    fn distance2_below(&self, body: &BodyDistance, p: [f32; 3], slot: u32, bound2: f32) -> Option<f32> {
        let b = &self.boxes[slot as usize];
        let mut box_d2 = 0f32;
        for k in 0..3 {
            let d = (b[k] - p[k]).max(p[k] - b[k + 3]).max(0.0);
            box_d2 += d * d;
        }
        // The distance to the plane bounds the distance to the triangle, less the f32
        // rounding of the dot product and the offset (a few ulps of the coordinates). Both
        // bounds at once, one test: their loads overlap and a single branch mispredicts less.
        let q = &self.planes[slot as usize];
        let h = ((q[0] * p[0] + q[1] * p[1] + q[2] * p[2] - q[3]).abs() - self.plane_slack).max(0.0);
        if box_d2.max(h * h) >= bound2 {
            return None;
        }
        // A triangle with a plane passed the zero-area test that `slot_distance2` makes.
        let t = &body.slot_positions[slot as usize];
        let pv = Vec3::from_array(p);
        let d2 = if no_plane(q) {
            slot_distance2(pv, t)
        } else {
            regular_distance2(pv, Vec3::from_array(t[0]), Vec3::from_array(t[1]), Vec3::from_array(t[2]))
        };
        (d2 < bound2).then_some(d2)
    }

    /// The cell holding `p`, the sub-cell within it, and how deep `p` lies in its cell (the
    /// distance to the cell's nearest face, in sub-cells); None off the grid.
    #[inline]
    fn cell_of(&self, p: [f32; 3]) -> Option<(usize, usize, f32)> {
        let mut idx = [0usize; 3];
        let mut sub = [0usize; 3];
        let mut depth = f32::INFINITY;
        for k in 0..3 {
            // In sub-cell units: the integer part is the sub-cell along k, a SUB-th of it the cell.
            let u = (p[k] - self.origin[k]) * self.inv_sub;
            if !(u >= 0.0 && u < self.sub_dims[k]) {
                return None;
            }
            let s = u as u32 as usize;
            idx[k] = s / SUB;
            sub[k] = s % SUB;
            let x = u - (idx[k] * SUB) as f32;
            depth = depth.min(x.min(SUB as f32 - x));
        }
        Some((idx[0] + self.dims[0] * (idx[1] + self.dims[1] * idx[2]), sub[0] + SUB * (sub[1] + SUB * sub[2]), depth))
    }
}

impl BodyDistance {
    /// Builds (or rebuilds) the near grid of the current pose: cells of about `cell` m,
    /// triangles listed within `margin` m. `update_vertices` rebuilds it with the same sizes.
    pub fn build_near_grid(&mut self, margin: f32, cell: f32) {
        self.near = None;
        self.near = Some(NearGrid::new(self, margin, cell));
    }

    /// The near grid, if built.
    pub fn near_grid(&self) -> Option<&NearGrid> {
        self.near.as_ref()
    }

    /// What the near grid tells of `p`; None when no grid is built. `hint`: a triangle likely
    /// to be the closest (e.g. a nearby point's), tried first so that the list is mostly
    /// rejected by box.
    pub fn closest_in_grid(&self, p: [f32; 3], hint: Option<u32>) -> Option<NearAnswer> {
        let grid = self.near.as_ref()?;
        // Off the grid: more than the margin plus a cell beyond the body's box.
        let Some((c, f, depth)) = grid.cell_of(p) else { return Some(NearAnswer::Outside(grid.margin + grid.cell)) };
        match grid.side[c] {
            0 => {}
            INSIDE => return Some(NearAnswer::Inside),
            // The cell grown by its gap holds no reached sub-cell: every triangle is more than
            // the margin from it, so at least the margin plus p's depth in it from p. The
            // depth gives up a thousandth of a sub-cell to rounding (the margin's own
            // allowance covers the lookup's).
            gap => {
                let depth = (gap - 1) as f32 + (depth - 1e-3).max(0.0);
                return Some(NearAnswer::Outside(grid.margin + depth * grid.cell / SUB as f32));
            }
        }
        // No triangle reaches the sub-cell: none is within the margin of `p` (so neither is
        // the hint).
        let bit = 1u64 << f;
        if grid.reached[c] & bit == 0 {
            return Some(NearAnswer::Clear);
        }
        let (a, b) = (grid.offsets[c] as usize, grid.offsets[c + 1] as usize);
        let (list, masks) = (&grid.entries[a..b], &grid.masks[a..b]);
        // Only triangles nearer than the margin matter: anything unlisted is farther. A hint
        // nearer than that bounds the closest from the start (and is then exact itself when
        // nothing listed beats it: the closest is within the margin, so it is listed or the hint).
        let mut best_d2 = grid.margin * grid.margin;
        let mut best: Option<u32> = None;
        if let Some(&slot) = hint.and_then(|t| self.triangle_slot.get(t as usize)) {
            if let Some(d2) = grid.distance2_below(self, p, slot, best_d2) {
                best_d2 = d2;
                best = Some(slot);
            }
        }
        for (&slot, &mask) in list.iter().zip(masks) {
            // A triangle that cannot reach the sub-cell is farther than the margin.
            if mask & bit == 0 || Some(slot) == best {
                continue;
            }
            if let Some(d2) = grid.distance2_below(self, p, slot, best_d2) {
                best_d2 = d2;
                best = Some(slot);
            }
        }
        Some(match best {
            Some(slot) => NearAnswer::Closest(self.finish_slot(p, slot)),
            None => NearAnswer::Clear,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{icosphere, Rng};
    use super::*;

    /// Two spheres almost touching: the lists must reach across the gap to stay exact there.
    fn two_spheres() -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        let (mut v, mut t) = icosphere(0.3, 3);
        let (v2, t2) = icosphere(0.3, 3);
        let n = v.len() as u32;
        v.extend(v2.iter().map(|p| [p[0] + 0.605, p[1], p[2]]));
        t.extend(t2.iter().map(|tri| tri.map(|i| i + n)));
        (v, t)
    }

    /// Counts of Closest, Clear, Outside, Inside answers, of Outside answers whose bound is at
    /// least a cell beyond the margin, and of those between (from the point's depth in its
    /// cell of one ring).
    fn check_against_the_bvh(d: &BodyDistance, margin: f32, seed: u64, count: usize) -> [usize; 6] {
        let mut rng = Rng(seed);
        let mut seen = [0usize; 6];
        let cell = d.near_grid().unwrap().cell_size();
        for i in 0..count {
            let p = [
                (rng.uniform() * 1.5 - 0.45) as f32,
                (rng.uniform() * 0.9 - 0.45) as f32,
                (rng.uniform() * 0.9 - 0.45) as f32,
            ];
            let truth = d.closest(p, f32::INFINITY).unwrap();
            // No hint, the right one, or any triangle at all: the answer must not change.
            let hint = match i % 3 {
                0 => None,
                1 => Some(truth.triangle),
                _ => Some((i * 31 % d.triangles.len()) as u32),
            };
            match d.closest_in_grid(p, hint).unwrap() {
                NearAnswer::Closest(c) => {
                    seen[0] += 1;
                    assert!(truth.signed_distance.abs() < margin * 1.0001, "{truth:?}");
                    assert!((c.signed_distance - truth.signed_distance).abs() <= 1e-6, "{c:?} vs {truth:?}");
                    for k in 0..3 {
                        assert!((c.normal[k] - truth.normal[k]).abs() <= 1e-4, "{c:?} vs {truth:?}");
                    }
                }
                NearAnswer::Clear => {
                    seen[1] += 1;
                    assert!(truth.signed_distance.abs() >= margin * 0.9999, "clear but {truth:?}");
                }
                NearAnswer::Outside(at_least) => {
                    seen[2] += 1;
                    seen[4] += (at_least >= margin + cell) as usize;
                    seen[5] += (at_least > margin * 1.001 && at_least < margin + cell) as usize;
                    assert!(at_least >= margin, "outside by {at_least} < the margin");
                    assert!(truth.signed_distance >= at_least * 0.9999, "outside by {at_least} but {truth:?}");
                }
                NearAnswer::Inside => {
                    seen[3] += 1;
                    assert!(truth.signed_distance <= -margin * 0.9999, "inside but {truth:?}");
                }
            }
        }
        seen
    }

    #[test]
    fn grid_answers_are_the_bvh_answers_or_true_bounds() {
        let (v, t) = two_spheres();
        let mut d = BodyDistance::new(&v, &t);
        for (margin, cell) in [(0.01f32, 0.02f32), (0.004, 0.01), (0.03, 0.01)] {
            d.build_near_grid(margin, cell);
            let seen = check_against_the_bvh(&d, margin, 11, 20000);
            assert!(seen.iter().all(|&s| s > 100), "margin {margin} cell {cell}: {seen:?}");
            // Cells next to a listed one whose neighbours' reached sub-cells keep a gap: the
            // bounds checked above include theirs.
            let side = &d.near_grid().unwrap().side;
            let gapped = side.iter().filter(|&&s| (2..=1 + SUB as u8).contains(&s)).count();
            assert!(gapped > 50, "margin {margin} cell {cell}: {gapped} cells next to a listed one with a gap");
        }
        // Points right at the surface, where the closest answer is the one that matters.
        d.build_near_grid(0.005, 0.01);
        let mut rng = Rng(5);
        for _ in 0..5000 {
            let i = (rng.uniform() * v.len() as f64) as usize % v.len();
            let p = v[i].map(|x| x + (rng.uniform() as f32 - 0.5) * 0.006);
            let truth = d.closest(p, f32::INFINITY).unwrap();
            if let Some(NearAnswer::Closest(c)) = d.closest_in_grid(p, Some(i as u32 % t.len() as u32)) {
                assert!((c.signed_distance - truth.signed_distance).abs() <= 1e-6);
            } else {
                assert!(truth.signed_distance.abs() >= 0.005 * 0.9999);
            }
        }
    }

    #[test]
    fn the_grid_is_the_same_however_it_is_chunked() {
        let (v, t) = two_spheres();
        let d = BodyDistance::new(&v, &t);
        for (margin, cell) in [(0.01f32, 0.02f32), (0.004, 0.01), (0.03, 0.007)] {
            let one = NearGrid::build(&d, margin, cell, 1);
            assert!(one.dims[2] > 20 && one.entries.len() > 1000, "{:?} {}", one.dims, one.entries.len());
            for chunks in [2, 7, BUILD_CHUNKS, 10_000] {
                assert!(NearGrid::build(&d, margin, cell, chunks) == one, "margin {margin} cell {cell}: {chunks} chunks");
            }
        }
    }

    #[test]
    fn the_grid_follows_the_pose_and_flat_triangles_are_listed() {
        let (v, mut t) = icosphere(0.5, 3);
        // A zero-area sliver (a repeated vertex): it has no plane, so it goes by its box.
        t.push([t[0][0], t[0][0], t[0][1]]);
        let mut d = BodyDistance::new(&v, &t);
        d.build_near_grid(0.02, 0.03);
        let moved: Vec<[f32; 3]> = v.iter().map(|p| [p[0] * 1.3 + 0.1, p[1], p[2]]).collect();
        d.update_vertices(&moved);
        assert_eq!(d.near_grid().unwrap().margin(), 0.02);
        let seen = check_against_the_bvh(&d, 0.02, 3, 20000);
        assert!(seen[0] > 100 && seen[2] > 100 && seen[3] > 100, "{seen:?}");
    }

    #[test]
    fn sub_cell_bits_cover_every_point_within_the_margin() {
        // Triangles of all sizes and tilts around a cell, a sliver and a zero-area one among
        // them: every sampled point of the cell within the margin of a triangle must be in a
        // sub-cell whose bit that triangle sets, and far triangles must leave bits clear.
        let (cell, margin) = (0.01f32, 0.003f32);
        let base = [0.2f32, -0.1, 0.05];
        let grow = margin * (1.0 + 1e-5) + 1e-6;
        let mut rng = Rng(21);
        let mut clear = 0;
        let (mut all_boxes, mut all_planes, mut each) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..300 {
            let mut corner = || std::array::from_fn::<f32, 3, _>(|k| base[k] + (rng.uniform() as f32 * 1.6 - 0.3) * cell);
            let mut t = [corner(), corner(), corner()];
            match i % 10 {
                0 => t[2] = t[1],
                1 => t[2] = std::array::from_fn(|k| 0.5 * (t[0][k] + t[1][k]) + 1e-7),
                _ => {}
            }
            let (lo, hi) = triangle_box(&t);
            let boxes = [[lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]]];
            let planes = [triangle_plane(&t)];
            let mut mask = [0u64];
            let bits = reached_sub_cells(&[0], &boxes, &planes, base, cell / SUB as f32, grow, &mut mask);
            assert_eq!(mask[0], bits);
            (all_boxes.push(boxes[0]), all_planes.push(planes[0]), each.push(bits));
            clear += bits.count_zeros();
            for _ in 0..400 {
                let u: [f32; 3] = std::array::from_fn(|_| rng.uniform() as f32 * 0.99999);
                let p = Vec3::new(base[0] + u[0] * cell, base[1] + u[1] * cell, base[2] + u[2] * cell);
                if slot_distance2(p, &t) < margin * margin {
                    let s: [usize; 3] = std::array::from_fn(|k| (u[k] * SUB as f32) as usize);
                    assert!(bits >> (s[0] + SUB * (s[1] + SUB * s[2])) & 1 == 1, "triangle {t:?}: point {p} within the margin, sub-cell {s:?} not set");
                }
            }
        }
        assert!(clear > 300 * 64 / 4, "only {clear} bits clear");
        // A list of all of them at once: each entry's own bits, and their union.
        let list: Vec<u32> = (0..300).rev().collect();
        let mut masks = vec![0u64; 300];
        let union = reached_sub_cells(&list, &all_boxes, &all_planes, base, cell / SUB as f32, grow, &mut masks);
        for (m, &slot) in masks.iter().zip(&list) {
            assert_eq!(*m, each[slot as usize], "entry of slot {slot}");
        }
        assert_eq!(union, each.iter().fold(0, |u, b| u | b));
    }

    #[test]
    fn rings_are_the_chebyshev_distance_to_the_nearest_listed_cell() {
        let dims = [9usize, 6, 7];
        let n = dims[0] * dims[1] * dims[2];
        let at = |c: usize| [c % dims[0], (c / dims[0]) % dims[1], c / (dims[0] * dims[1])];
        let mut rng = Rng(4);
        for round in 0..60 {
            // From a single listed cell to nearly all listed, and none at all.
            let density = [0.0, 0.004, 0.02, 0.1, 0.5, 0.95][round % 6];
            let listed: Vec<bool> = (0..n).map(|_| rng.uniform() < density).collect();
            let cap = [1u8, 3, 8][round % 3];
            let got = rings_to_listed(&listed, dims, cap);
            for c in 0..n {
                let p = at(c);
                let want = (0..n)
                    .filter(|&m| listed[m])
                    .map(|m| (0..3).map(|k| at(m)[k].abs_diff(p[k])).max().unwrap())
                    .min()
                    .map_or(cap, |d| d.min(cap as usize) as u8);
                assert_eq!(got[c], want, "cell {p:?}, density {density}, cap {cap}");
            }
        }
    }

    #[test]
    fn the_outside_is_what_empty_cells_connect_to_the_border() {
        // Random walls (listed cells) in small grids, against a plain breadth-first fill.
        let mut rng = Rng(9);
        for round in 0..300 {
            let dims = [[7usize, 5, 6], [1, 4, 3], [13, 9, 8]][round % 3];
            let n = dims[0] * dims[1] * dims[2];
            let side: Vec<u8> = (0..n).map(|_| if rng.uniform() < 0.45 { 0 } else { INSIDE }).collect();
            let mut got = side.clone();
            flood_outside(&mut got, dims);
            let mut want = side.clone();
            let mut queue = std::collections::VecDeque::new();
            for c in 0..n {
                let p = [c % dims[0], (c / dims[0]) % dims[1], c / (dims[0] * dims[1])];
                if (0..3).any(|k| p[k] == 0 || p[k] + 1 == dims[k]) && want[c] == INSIDE {
                    want[c] = OUTSIDE;
                    queue.push_back(p);
                }
            }
            while let Some(p) = queue.pop_front() {
                for k in 0..3 {
                    for d in [-1i64, 1] {
                        let mut q = p;
                        let v = p[k] as i64 + d;
                        if v < 0 || v >= dims[k] as i64 {
                            continue;
                        }
                        q[k] = v as usize;
                        let c = q[0] + dims[0] * (q[1] + dims[1] * q[2]);
                        if want[c] == INSIDE {
                            want[c] = OUTSIDE;
                            queue.push_back(q);
                        }
                    }
                }
            }
            assert_eq!(got, want);
        }
    }
}

