//! Inversion repair of the skinned KDSM by an as-rigid-as-possible (corotated) relaxation.
//!
//! Energy Σ_t V_t ‖F_t(x) − R_t‖²_F over the non-degenerate rest tets, F_t = D_s D_m⁻¹.
//! Local step: R_t is the rotation (never a reflection) closest to F_t, by the quaternion
//! iteration of Müller, Bender, Chentanez & Macklin 2016, warm-started from the previous
//! iteration; a proper rotation cannot match an inverted F_t, which is what pulls inverted
//! tets back. Global step: the energy is quadratic in x with a Laplacian-like SPD matrix that
//! depends only on the rest mesh and the fixed set, assembled once and solved by
//! Jacobi-preconditioned CG (same matrix for x, y, z). Quasistatic: no state between frames.
use crate::mesh::quality::count_inverted;
use glam::{DMat3, DQuat, DVec3};
use rayon::prelude::*;

/// Options of the relaxation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RepairOptions {
    /// Local/global iterations (default 20); fewer are done once CG finds nothing to move.
    pub iterations: usize,
    /// CG stopping criterion, relative residual ‖b − Kx‖ / ‖b‖ per coordinate (default 1e-6).
    pub cg_tolerance: f64,
    /// Most CG iterations per global step (default 200).
    pub cg_max_iterations: usize,
}

impl Default for RepairOptions {
    fn default() -> Self {
        RepairOptions { iterations: 20, cg_tolerance: 1e-6, cg_max_iterations: 200 }
    }
}

/// What one `repair` call did.
#[derive(Clone, Debug, PartialEq)]
pub struct RepairReport {
    /// Tets with signed volume <= 0 in the skinned input (all tets, degenerate ones included).
    pub inverted_before: usize,
    /// The same count on the repaired output.
    pub inverted_after: usize,
    /// Local/global iterations performed.
    pub iterations: usize,
    /// CG iterations summed over all global steps.
    pub cg_iterations: usize,
    /// Tets the relaxation left inverted that the untangling pass turned back.
    pub untangled: usize,
    /// Every tet still inverted in the output (`inverted_after` of them), with why.
    pub left: Vec<InvertedTet>,
}

/// A tet the repair could not turn back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InvertedTet {
    /// Index into the tets.
    pub tet: u32,
    /// Its signed volume in the output, m³ (<= 0).
    pub volume: f64,
    /// Its corners held at their skinned positions (4: nothing can move it).
    pub held_corners: u8,
    /// Whether it is flat at rest (left out of the energy: no shape to go back to).
    pub flat_at_rest: bool,
}

impl InvertedTet {
    /// Why it is left, in words.
    pub fn why(&self) -> &'static str {
        match self.held_corners {
            4 => "every corner is held at its skinned position",
            _ if self.flat_at_rest => "flat at rest (no shape to go back to)",
            _ => "the untangling pass did not turn it back",
        }
    }
}

/// The volume, as a fraction of its rest volume, the untangling pass gives back to a tet the
/// relaxation left inverted: clear of flat, so that f32 rounding keeps it positive.
const UNTANGLE_VOLUME: f64 = 0.05;

/// Sweeps of the untangling pass at most (each over the tets still inverted).
const UNTANGLE_SWEEPS: usize = 200;

/// Signed volume of tet `t` at positions `x`, m³, and its gradient with respect to each
/// corner (m²).
fn volume_and_gradients(x: &[DVec3], t: &[u32; 4]) -> (f64, [DVec3; 4]) {
    let [a, b, c, d] = t.map(|i| x[i as usize]);
    let (e1, e2, e3) = (b - a, c - a, d - a);
    let g1 = e2.cross(e3) / 6.0;
    let g2 = e3.cross(e1) / 6.0;
    let g3 = e1.cross(e2) / 6.0;
    (e1.dot(g1), [-(g1 + g2 + g3), g1, g2, g3])
}

/// A rest tet that takes part in the energy.
#[derive(Clone, Copy, Debug)]
struct Element {
    vertices: [u32; 4],
    /// Rest volume, m³ (absolute value).
    volume: f64,
    /// Shape-function gradients (1/m): F = Σ_i x_i g_iᵀ.
    gradients: [DVec3; 4],
}

const NOT_FREE: u32 = u32::MAX;

/// Sparse rows in CSR form.
#[derive(Clone, Debug, Default)]
struct Csr {
    start: Vec<u32>,
    column: Vec<u32>,
    value: Vec<f64>,
}

impl Csr {
    fn row(&self, r: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (a, b) = (self.start[r] as usize, self.start[r + 1] as usize);
        self.column[a..b].iter().zip(&self.value[a..b]).map(|(&c, &v)| (c as usize, v))
    }

    /// out = self · x, rows in parallel, each row summed in stored order.
    fn multiply(&self, x: &[DVec3], out: &mut [DVec3]) {
        out.par_iter_mut().enumerate().with_min_len(256).for_each(|(r, o)| {
            *o = self.row(r).fold(DVec3::ZERO, |acc, (c, v)| acc + x[c] * v);
        });
    }
}

/// Inversion repair precomputed from the rest mesh and the fixed mask.
#[derive(Clone, Debug)]
pub struct InversionRepair {
    tets: Vec<[u32; 4]>,
    elements: Vec<Element>,
    vertex_count: usize,
    /// Vertex of each slot.
    free: Vec<u32>,
    /// K restricted to free rows and free columns (columns are slots).
    k_free: Csr,
    /// K restricted to free rows and constrained columns (columns are vertex ids).
    k_constrained: Csr,
    inverse_diagonal: Vec<f64>,
    /// For each slot, the (element, corner) pairs that touch it, in element order.
    incidence: Csr,
    /// Whether each vertex (#V) may move: free and in an element.
    movable: Vec<bool>,
    /// Rest volume of each tet (#T), m³; 0 for one left out of the energy (flat at rest).
    rest_volumes: Vec<f64>,
    options: RepairOptions,
}

fn dv(v: [f32; 3]) -> DVec3 {
    DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)
}

/// Deterministic per-coordinate dot products: fixed chunks, partial sums combined in order.
fn dot3(a: &[DVec3], b: &[DVec3]) -> DVec3 {
    const CHUNK: usize = 1024;
    let partial: Vec<DVec3> = a
        .par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(x, y)| x.iter().zip(y).fold(DVec3::ZERO, |s, (p, q)| s + *p * *q))
        .collect();
    partial.iter().fold(DVec3::ZERO, |s, p| s + *p)
}

/// Rotation closest to `a`, refining the unit quaternion `q` (Müller et al. 2016):
/// each step rotates q about the axis of Σ r_i × a_i, the torque that aligns R's columns with A's.
/// The step is the Cayley rotation `(1, ω/2)` normalized, by 2·atan(|ω|/2) rather than |ω|:
/// the same direction with no sine or cosine, and the same fixed point (zero torque).
fn extract_rotation(a: &DMat3, mut q: DQuat, max_iterations: usize) -> DQuat {
    for _ in 0..max_iterations {
        let r = DMat3::from_quat(q);
        let torque = r.x_axis.cross(a.x_axis) + r.y_axis.cross(a.y_axis) + r.z_axis.cross(a.z_axis);
        let alignment = r.x_axis.dot(a.x_axis) + r.y_axis.dot(a.y_axis) + r.z_axis.dot(a.z_axis);
        let omega = torque * (1.0 / (alignment.abs() + 1e-9));
        let w = omega.length();
        // A step under a microradian moves a centimetre tet's targets by less than the f32
        // rounding of its positions; q is refined again at the next iteration anyway.
        if !(w >= 1e-6) {
            break;
        }
        q = (DQuat::from_xyzw(0.5 * omega.x, 0.5 * omega.y, 0.5 * omega.z, 1.0) * q).normalize();
    }
    q
}

impl InversionRepair {
    /// Precomputes the elements and the system matrix. `rest` #V by 3 (metres), `tets` #T by 4
    /// (indices into `rest`; panics when out of range), `fixed` #V (true: the vertex stays at
    /// its skinned position). Tets whose rest volume is below 1e-10 × (longest edge)³ are
    /// skipped. A group of free vertices connected to no fixed vertex keeps its skinned
    /// translation (CG starts from it and the matrix's null space is the translation).
    pub fn new(rest: &[[f32; 3]], tets: &[[u32; 4]], fixed: &[bool], options: RepairOptions) -> InversionRepair {
        let nv = rest.len();
        assert_eq!(fixed.len(), nv, "fixed: expected one flag per rest vertex");
        assert!(tets.iter().flatten().all(|&i| (i as usize) < nv), "tet vertex index out of range");
        let elements: Vec<Element> = tets
            .par_iter()
            .filter_map(|t| {
                let p = t.map(|i| dv(rest[i as usize]));
                let dm = DMat3::from_cols(p[1] - p[0], p[2] - p[0], p[3] - p[0]);
                let volume = dm.determinant() / 6.0;
                let longest = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
                    .iter()
                    .map(|&(i, j)| (p[i] - p[j]).length())
                    .fold(0.0, f64::max);
                if !(volume.abs() > 1e-10 * longest * longest * longest) {
                    return None;
                }
                let b = dm.inverse();
                let (g1, g2, g3) = (b.row(0), b.row(1), b.row(2));
                Some(Element { vertices: *t, volume: volume.abs(), gradients: [-(g1 + g2 + g3), g1, g2, g3] })
            })
            .collect();

        let mut used = vec![false; nv];
        for e in &elements {
            for &v in &e.vertices {
                used[v as usize] = true;
            }
        }
        let mut slot_of = vec![NOT_FREE; nv];
        let mut free = Vec::new();
        for v in 0..nv {
            if used[v] && !fixed[v] {
                slot_of[v] = free.len() as u32;
                free.push(v as u32);
            }
        }

        // Incidence lists (element, corner) per slot, filled in element order.
        let mut incidence = Csr { start: vec![0; free.len() + 1], ..Default::default() };
        for e in &elements {
            for &v in &e.vertices {
                if slot_of[v as usize] != NOT_FREE {
                    incidence.start[slot_of[v as usize] as usize + 1] += 1;
                }
            }
        }
        for s in 0..free.len() {
            incidence.start[s + 1] += incidence.start[s];
        }
        let total = incidence.start[free.len()] as usize;
        incidence.column = vec![0; total];
        incidence.value = vec![0.0; total];
        let mut fill = incidence.start.clone();
        for (ei, e) in elements.iter().enumerate() {
            for (corner, &v) in e.vertices.iter().enumerate() {
                let s = slot_of[v as usize];
                if s != NOT_FREE {
                    let at = fill[s as usize] as usize;
                    incidence.column[at] = ei as u32;
                    incidence.value[at] = corner as f64;
                    fill[s as usize] += 1;
                }
            }
        }

        // Rows of K: K_ij = Σ_t V_t g_i·g_j, merged per column in a fixed order.
        let rows: Vec<Vec<(u32, f64)>> = (0..free.len())
            .into_par_iter()
            .map(|s| {
                let mut entries: Vec<(u32, f64)> = Vec::new();
                for (ei, corner) in incidence.row(s) {
                    let e = &elements[ei];
                    let gi = e.gradients[corner as usize];
                    for j in 0..4 {
                        entries.push((e.vertices[j], e.volume * gi.dot(e.gradients[j])));
                    }
                }
                entries.sort_by_key(|&(c, _)| c);
                let mut merged: Vec<(u32, f64)> = Vec::with_capacity(entries.len());
                for (c, v) in entries {
                    match merged.last_mut() {
                        Some(last) if last.0 == c => last.1 += v,
                        _ => merged.push((c, v)),
                    }
                }
                merged
            })
            .collect();
        let mut k_free = Csr { start: vec![0], ..Default::default() };
        let mut k_constrained = Csr { start: vec![0], ..Default::default() };
        let mut inverse_diagonal = vec![0.0; free.len()];
        for (s, row) in rows.iter().enumerate() {
            for &(v, value) in row {
                let slot = slot_of[v as usize];
                if slot == NOT_FREE {
                    k_constrained.column.push(v);
                    k_constrained.value.push(value);
                } else {
                    if slot as usize == s {
                        inverse_diagonal[s] = 1.0 / value;
                    }
                    k_free.column.push(slot);
                    k_free.value.push(value);
                }
            }
            k_free.start.push(k_free.column.len() as u32);
            k_constrained.start.push(k_constrained.column.len() as u32);
        }

        let mut movable = vec![false; nv];
        for &v in &free {
            movable[v as usize] = true;
        }
        let rest64: Vec<DVec3> = rest.iter().map(|&p| dv(p)).collect();
        let mut rest_volumes: Vec<f64> = tets.par_iter().map(|t| volume_and_gradients(&rest64, t).0).collect();
        // Only the energy's tets have a rest shape to go back to.
        let mut in_energy = vec![false; tets.len()];
        let mut e = 0;
        for (t, tet) in tets.iter().enumerate() {
            if e < elements.len() && elements[e].vertices == *tet {
                in_energy[t] = true;
                e += 1;
            }
        }
        for (v, &k) in rest_volumes.iter_mut().zip(&in_energy) {
            if !k || *v < 0.0 {
                *v = if k { -*v } else { 0.0 };
            }
        }
        InversionRepair {
            movable,
            rest_volumes,
            tets: tets.to_vec(),
            elements,
            vertex_count: nv,
            free,
            k_free,
            k_constrained,
            inverse_diagonal,
            incidence,
            options,
        }
    }

    /// Relaxes the free vertices from the skinned guess to a minimum of the elastic energy
    /// of the rest mesh; fixed vertices and vertices in no element keep their skinned
    /// positions bit for bit. `skinned` #V by 3 (metres); returns the repaired #V by 3
    /// positions and a report. Deterministic: bit-identical for any thread count.
    pub fn repair(&self, skinned: &[[f32; 3]]) -> (Vec<[f32; 3]>, RepairReport) {
        assert_eq!(skinned.len(), self.vertex_count, "skinned: expected {} vertices", self.vertex_count);
        // On a pool thread, each of the hundreds of small parallel passes is a cheap fork on
        // its deque; called from outside the pool, each would be a hand-off to it and back.
        rayon::scope(|_| self.relax(skinned))
    }

    fn relax(&self, skinned: &[[f32; 3]]) -> (Vec<[f32; 3]>, RepairReport) {
        let inverted_before = count_inverted(skinned, &self.tets);
        let mut x: Vec<DVec3> = skinned.par_iter().map(|&p| dv(p)).collect();
        let mut xf: Vec<DVec3> = self.free.iter().map(|&v| x[v as usize]).collect();
        let n = self.free.len();
        // The fixed vertices do not move during the call: their K term is constant.
        let mut fixed_term = vec![DVec3::ZERO; n];
        self.k_constrained.multiply(&x, &mut fixed_term);

        let mut rotations = vec![DQuat::IDENTITY; self.elements.len()];
        let mut targets = vec![[DVec3::ZERO; 4]; self.elements.len()];
        let mut b = vec![DVec3::ZERO; n];
        let (mut iterations, mut cg_iterations) = (0, 0);
        for _ in 0..self.options.iterations {
            if n == 0 {
                break;
            }
            iterations += 1;
            // Local step, and each element's pull V R g_i on its corners.
            rotations.par_iter_mut().zip(targets.par_iter_mut()).zip(self.elements.par_iter()).for_each(
                |((q, target), e)| {
                    let mut f = DMat3::ZERO;
                    for i in 0..4 {
                        let xi = x[e.vertices[i] as usize];
                        let g = e.gradients[i];
                        f += DMat3::from_cols(xi * g.x, xi * g.y, xi * g.z);
                    }
                    *q = extract_rotation(&f, *q, 12);
                    let r = DMat3::from_quat(*q) * e.volume;
                    *target = e.gradients.map(|g| r * g);
                },
            );
            b.par_iter_mut().enumerate().with_min_len(256).for_each(|(s, bs)| {
                let pull = self
                    .incidence
                    .row(s)
                    .fold(DVec3::ZERO, |acc, (ei, corner)| acc + targets[ei][corner as usize]);
                *bs = pull - fixed_term[s];
            });
            let used = self.conjugate_gradient(&b, &mut xf);
            cg_iterations += used;
            for (s, &v) in self.free.iter().enumerate() {
                x[v as usize] = xf[s];
            }
            if used == 0 {
                break;
            }
        }

        let mut out = skinned.to_vec();
        for (s, &v) in self.free.iter().enumerate() {
            out[v as usize] = [xf[s].x as f32, xf[s].y as f32, xf[s].z as f32];
        }
        let mut untangled = 0;
        if count_inverted(&out, &self.tets) > 0 {
            // A minimum of the energy may keep a few tets inverted where the held skin folds
            // (a rotation cannot match them, but turning them back costs their neighbours more).
            let relaxed = count_inverted(&out, &self.tets);
            let mut x: Vec<DVec3> = out.iter().map(|&p| dv(p)).collect();
            self.untangle(&mut x);
            for (v, &m) in self.movable.iter().enumerate() {
                if m {
                    out[v] = [x[v].x as f32, x[v].y as f32, x[v].z as f32];
                }
            }
            untangled = relaxed.saturating_sub(count_inverted(&out, &self.tets));
        }
        let inverted_after = count_inverted(&out, &self.tets);
        let left = if inverted_after == 0 { Vec::new() } else { self.inverted_tets(&out) };
        (out, RepairReport { inverted_before, inverted_after, iterations, cg_iterations, untangled, left })
    }

    /// The untangling pass: sweeps over the inverted tets that have a rest shape, in tet order,
    /// each setting its volume, linearized, to [`UNTANGLE_VOLUME`] of its rest volume by moving
    /// its movable corners along the volume's gradient (the least such move); a tet turned
    /// back may invert a neighbour, which the next sweep sees. `x` #V by 3, m.
    fn untangle(&self, x: &mut [DVec3]) {
        for _ in 0..UNTANGLE_SWEEPS {
            let low: Vec<usize> = (0..self.tets.len())
                .into_par_iter()
                .with_min_len(1024)
                .filter(|&t| self.rest_volumes[t] > 0.0 && volume_and_gradients(x, &self.tets[t]).0 <= 0.0)
                .collect();
            if low.is_empty() {
                return;
            }
            for t in low {
                let tet = self.tets[t];
                let (v, g) = volume_and_gradients(x, &tet);
                let target = UNTANGLE_VOLUME * self.rest_volumes[t];
                if v >= target {
                    continue;
                }
                let norm2: f64 = (0..4).filter(|&i| self.movable[tet[i] as usize]).map(|i| g[i].length_squared()).sum();
                if !(norm2 > 0.0) {
                    continue;
                }
                let lambda = (target - v) / norm2;
                for i in 0..4 {
                    if self.movable[tet[i] as usize] {
                        x[tet[i] as usize] += lambda * g[i];
                    }
                }
            }
        }
    }

    /// Every tet inverted at `out` (#V by 3, m), with its volume and held corners.
    fn inverted_tets(&self, out: &[[f32; 3]]) -> Vec<InvertedTet> {
        let x: Vec<DVec3> = out.iter().map(|&p| dv(p)).collect();
        self.tets
            .iter()
            .enumerate()
            .filter_map(|(t, tet)| {
                let v = volume_and_gradients(&x, tet).0;
                (v <= 0.0).then(|| InvertedTet {
                    tet: t as u32,
                    volume: v,
                    held_corners: tet.iter().filter(|&&i| !self.movable[i as usize]).count() as u8,
                    flat_at_rest: self.rest_volumes[t] == 0.0,
                })
            })
            .collect()
    }

    /// Jacobi-preconditioned CG on K x = b for the three coordinates at once (each with its
    /// own step sizes), warm-started from `x`. Returns the iterations used. Vector updates
    /// are fused into few passes over fixed-size chunks (rayon overhead dominates at a few
    /// thousand unknowns); every reduction sums chunk partials in chunk order.
    fn conjugate_gradient(&self, b: &[DVec3], x: &mut [DVec3]) -> usize {
        const C: usize = 512;
        let n = x.len();
        let sum = |parts: Vec<DVec3>| parts.iter().fold(DVec3::ZERO, |s, p| s + *p);
        let mut r = vec![DVec3::ZERO; n];
        self.k_free.multiply(x, &mut r);
        let mut z = vec![DVec3::ZERO; n];
        let (rz_parts, rr_parts): (Vec<DVec3>, Vec<DVec3>) = r
            .par_chunks_mut(C)
            .zip(z.par_chunks_mut(C))
            .enumerate()
            .map(|(ci, (rc, zc))| {
                let (mut rz, mut rr) = (DVec3::ZERO, DVec3::ZERO);
                for (k, (r, z)) in rc.iter_mut().zip(zc.iter_mut()).enumerate() {
                    let i = ci * C + k;
                    *r = b[i] - *r;
                    *z = *r * self.inverse_diagonal[i];
                    rz += *r * *z;
                    rr += *r * *r;
                }
                (rz, rr)
            })
            .unzip();
        let (mut rz, mut rr) = (sum(rz_parts), sum(rr_parts));
        let mut p = z.clone();
        let limit = dot3(b, b) * (self.options.cg_tolerance * self.options.cg_tolerance);
        let mut q = vec![DVec3::ZERO; n];
        for it in 0..self.options.cg_max_iterations {
            let active = rr.cmpgt(limit);
            if !active.any() {
                return it;
            }
            let pq = sum(
                q.par_chunks_mut(C)
                    .enumerate()
                    .map(|(ci, qc)| {
                        let mut pq = DVec3::ZERO;
                        for (k, q) in qc.iter_mut().enumerate() {
                            let i = ci * C + k;
                            *q = self.k_free.row(i).fold(DVec3::ZERO, |acc, (c, v)| acc + p[c] * v);
                            pq += p[i] * *q;
                        }
                        pq
                    })
                    .collect(),
            );
            let alpha = DVec3::select(active & pq.cmpgt(DVec3::ZERO), rz / pq, DVec3::ZERO);
            let (rz_parts, rr_parts): (Vec<DVec3>, Vec<DVec3>) = x
                .par_chunks_mut(C)
                .zip(r.par_chunks_mut(C))
                .zip(z.par_chunks_mut(C))
                .enumerate()
                .map(|(ci, ((xc, rc), zc))| {
                    let (mut rz, mut rr) = (DVec3::ZERO, DVec3::ZERO);
                    for k in 0..xc.len() {
                        let i = ci * C + k;
                        xc[k] += alpha * p[i];
                        rc[k] -= alpha * q[i];
                        zc[k] = rc[k] * self.inverse_diagonal[i];
                        rz += rc[k] * zc[k];
                        rr += rc[k] * rc[k];
                    }
                    (rz, rr)
                })
                .unzip();
            let rz_new = sum(rz_parts);
            rr = sum(rr_parts);
            let beta = DVec3::select(rz.cmpgt(DVec3::ZERO), rz_new / rz, DVec3::ZERO);
            rz = rz_new;
            p.par_chunks_mut(C).zip(z.par_chunks(C)).for_each(|(pc, zc)| {
                for (p, z) in pc.iter_mut().zip(zc) {
                    *p = *z + beta * *p;
                }
            });
        }
        self.options.cg_max_iterations
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::quality::signed_volume;

    /// Structured bar of nx·ny·nz vertices with spacing h, each hex split into 6 positive
    /// tets around its main diagonal.
    fn bar(nx: usize, ny: usize, nz: usize, h: f32) -> (Vec<[f32; 3]>, Vec<[u32; 4]>) {
        let id = |i: usize, j: usize, k: usize| (i + nx * (j + ny * k)) as u32;
        let mut v = Vec::new();
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    v.push([i as f32 * h, j as f32 * h, k as f32 * h]);
                }
            }
        }
        let mut t = Vec::new();
        const PERMS: [[usize; 3]; 6] = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
        for k in 0..nz - 1 {
            for j in 0..ny - 1 {
                for i in 0..nx - 1 {
                    for perm in PERMS {
                        let mut c = [0usize; 3];
                        let mut tet = [id(i, j, k); 4];
                        for (n, &axis) in perm.iter().enumerate() {
                            c[axis] = 1;
                            tet[n + 1] = id(i + c[0], j + c[1], k + c[2]);
                        }
                        let p = tet.map(|q| v[q as usize]);
                        if signed_volume(p[0], p[1], p[2], p[3]) < 0.0 {
                            tet.swap(2, 3);
                        }
                        t.push(tet);
                    }
                }
            }
        }
        (v, t)
    }

    /// Linear blend of the identity and a rotation by `angle` about z through (pivot, 0.5·width),
    /// weight ramping over |x − pivot| < half_width: inner-side tets collapse and invert.
    fn bend(v: &[[f32; 3]], pivot: f32, half_width: f32, angle: f64) -> Vec<[f32; 3]> {
        let rot = DMat3::from_rotation_z(angle);
        v.iter()
            .map(|p| {
                let w = (((p[0] - pivot) / half_width + 1.0) * 0.5).clamp(0.0, 1.0) as f64;
                let c = DVec3::new(pivot as f64, 0.0, 0.0);
                let rigid = rot * (dv(*p) - c) + c;
                let q = dv(*p) * (1.0 - w) + rigid * w;
                [q.x as f32, q.y as f32, q.z as f32]
            })
            .collect()
    }

    #[test]
    fn rigid_motion_passes_through() {
        let (rest, tets) = bar(8, 4, 4, 0.1);
        let fixed: Vec<bool> = rest.iter().map(|p| p[0] < 0.05).collect();
        let repair = InversionRepair::new(&rest, &tets, &fixed, RepairOptions::default());
        let rot = DMat3::from_quat(DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 1.1));
        let shift = DVec3::new(0.4, -2.0, 1.5);
        let moved: Vec<[f32; 3]> = rest.iter().map(|p| (rot * dv(*p) + shift).as_vec3().to_array()).collect();
        let (out, report) = repair.repair(&moved);
        let err = crate::test_util::worst(out.iter().zip(&moved).map(|(a, b)| (dv(*a) - dv(*b)).length()));
        assert!(err <= 1e-5 * 0.7, "max deviation {err}, {report:?}");
        assert_eq!((report.inverted_before, report.inverted_after), (0, 0));
        for (i, f) in fixed.iter().enumerate() {
            if *f {
                assert_eq!(out[i].map(f32::to_bits), moved[i].map(f32::to_bits));
            }
        }
    }

    #[test]
    fn pushed_through_vertex_comes_back() {
        // Cube corners (fixed) and a free centre; each face's two triangles make tets with it.
        let mut v: Vec<[f32; 3]> =
            (0..8).map(|i: u32| [0, 1, 2].map(|k| if (i >> k) & 1 == 1 { 1.0 } else { -1.0 })).collect();
        v.push([0.0; 3]);
        let faces = [[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                     [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]];
        // Outward faces seen from the centre: (a, b, c, centre) is then positive... check below.
        let mut tets: Vec<[u32; 4]> = faces.iter().map(|f| [f[0], f[1], f[2], 8]).collect();
        for t in &mut tets {
            let p = t.map(|i| v[i as usize]);
            if signed_volume(p[0], p[1], p[2], p[3]) < 0.0 {
                t.swap(0, 1);
            }
        }
        let fixed: Vec<bool> = (0..9).map(|i| i < 8).collect();
        let repair = InversionRepair::new(&v, &tets, &fixed, RepairOptions::default());
        let mut skinned = v.clone();
        skinned[8] = [0.2, -0.1, 1.6]; // through the top face z = 1
        let (out, report) = repair.repair(&skinned);
        assert!(report.inverted_before >= 2, "{report:?}");
        assert_eq!(report.inverted_after, 0, "{report:?} {:?}", out[8]);
        assert!(dv(out[8]).length() < 1e-3, "{:?}", out[8]);
        assert_eq!(&out[..8], &skinned[..8]);
    }

    #[test]
    fn bent_bar_loses_inversions() {
        let (rest, tets) = bar(24, 4, 4, 0.05);
        let length = 23.0 * 0.05;
        let skinned = bend(&rest, 0.5 * length, 0.06, 150f64.to_radians());
        let fixed: Vec<bool> = rest.iter().map(|p| p[0] < 0.2 || p[0] > length - 0.2).collect();
        let repair = InversionRepair::new(&rest, &tets, &fixed, RepairOptions::default());
        let (out, report) = repair.repair(&skinned);
        assert!(report.inverted_before > 0, "{report:?}");
        assert!(report.inverted_after < report.inverted_before, "{report:?}");
        assert!(out.iter().flatten().all(|c| c.is_finite()));
        eprintln!("bent bar: {report:?}");
    }

    #[test]
    fn degenerate_rest_tet_and_isolated_vertex() {
        let (mut rest, mut tets) = bar(3, 3, 3, 0.1);
        let n = rest.len() as u32;
        rest.push([0.05, 0.05, 0.0]); // in no tet
        rest.push([0.3, 0.3, 0.3]);
        tets.push([0, 1, 2, n + 1]); // flat: 0, 1, 2 are collinear
        let fixed: Vec<bool> = rest.iter().map(|p| p[2] == 0.0).collect();
        let repair = InversionRepair::new(&rest, &tets, &fixed, RepairOptions::default());
        assert_eq!(repair.elements.len(), tets.len() - 1);
        let mut skinned = rest.clone();
        skinned[n as usize] = [7.0, 7.0, 7.0];
        let (out, report) = repair.repair(&skinned);
        assert_eq!(out[n as usize], [7.0, 7.0, 7.0]);
        assert!(out.iter().flatten().all(|c| c.is_finite()));
        assert_eq!(report.inverted_after, count_inverted(&out, &tets));
    }

    #[test]
    fn deterministic_and_fast_on_4k_vertices() {
        let (rest, tets) = bar(40, 10, 10, 0.02);
        let length = 39.0 * 0.02;
        let skinned = bend(&rest, 0.5 * length, 0.1, 150f64.to_radians());
        let fixed: Vec<bool> = rest.iter().map(|p| p[0] < 0.1 || p[0] > length - 0.1).collect();
        let t0 = std::time::Instant::now();
        let repair = InversionRepair::new(&rest, &tets, &fixed, RepairOptions::default());
        let setup = t0.elapsed();
        let run = |threads| {
            rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| {
                let t = std::time::Instant::now();
                let r = repair.repair(&skinned);
                (r, t.elapsed())
            })
        };
        let ((a, ra), t1) = run(1);
        let ((b, rb), t2) = run(2);
        assert_eq!(ra, rb);
        assert!(a.iter().flatten().zip(b.iter().flatten()).all(|(x, y)| x.to_bits() == y.to_bits()));
        assert!(ra.inverted_after < ra.inverted_before, "{ra:?}");
        eprintln!(
            "repair {} vertices / {} tets: setup {setup:?}, 1 thread {t1:?}, 2 threads {t2:?}, {ra:?}",
            rest.len(), tets.len()
        );
    }
}
