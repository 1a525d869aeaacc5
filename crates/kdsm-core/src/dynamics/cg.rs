//! Block-sparse symmetric matrices (3×3 blocks) and Jacobi-preconditioned conjugate
//! gradients: the implicit solve of the dynamic mesh. Rows are processed in parallel, each
//! row's sum in a fixed order, and dot products are summed over fixed chunks combined in
//! order, so results do not depend on thread scheduling.
use rayon::prelude::*;

use super::vec3::*;

/// Rows per fixed chunk of a deterministic reduction.
const CHUNK: usize = 512;

/// A symmetric block matrix in CSR form: row i's blocks are `cols[ptr[i]..ptr[i+1]]`.
#[derive(Clone, Debug, Default)]
pub struct BlockMatrix {
    /// Row pointers, #N + 1.
    pub ptr: Vec<usize>,
    /// Column of each block.
    pub cols: Vec<u32>,
    /// 3×3 blocks.
    pub blocks: Vec<M3>,
}

impl BlockMatrix {
    /// The matrix with the sparsity of `pairs` (every (i, j) that may be nonzero, both
    /// orders, diagonal included) over `n` block rows, all blocks zero.
    pub fn with_pattern(n: usize, pairs: &[(u32, u32)]) -> BlockMatrix {
        let mut rows: Vec<Vec<u32>> = vec![Vec::new(); n];
        for i in 0..n {
            rows[i].push(i as u32);
        }
        for &(i, j) in pairs {
            rows[i as usize].push(j);
            rows[j as usize].push(i);
        }
        let mut ptr = vec![0usize];
        let mut cols = Vec::new();
        for r in rows.iter_mut() {
            r.sort_unstable();
            r.dedup();
            cols.extend_from_slice(r);
            ptr.push(cols.len());
        }
        let blocks = vec![[[0.0; 3]; 3]; cols.len()];
        BlockMatrix { ptr, cols, blocks }
    }

    /// Zeroes every block.
    pub fn clear(&mut self) {
        self.blocks.iter_mut().for_each(|b| *b = [[0.0; 3]; 3]);
    }

    /// Index of block (i, j); panics when it is not in the pattern.
    pub fn find(&self, i: usize, j: u32) -> usize {
        let r = &self.cols[self.ptr[i]..self.ptr[i + 1]];
        self.ptr[i] + r.binary_search(&j).expect("block in pattern")
    }

    /// y = A x (x, y #N by 3).
    pub fn mul(&self, x: &[V3], y: &mut [V3]) {
        y.par_iter_mut().with_min_len(256).enumerate().for_each(|(i, yi)| {
            let mut s = [0.0; 3];
            for k in self.ptr[i]..self.ptr[i + 1] {
                s = add(s, mat_vec(&self.blocks[k], x[self.cols[k] as usize]));
            }
            *yi = s;
        });
    }
}

/// Σ a·b over all rows, summed in fixed chunks combined in order.
pub fn dot_all(a: &[V3], b: &[V3]) -> f64 {
    let parts: Vec<f64> = a.par_chunks(CHUNK).zip(b.par_chunks(CHUNK)).map(|(x, y)| x.iter().zip(y).map(|(p, q)| dot(*p, *q)).sum()).collect();
    parts.iter().sum()
}

/// Outcome of a CG solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CgReport {
    /// Iterations run.
    pub iterations: usize,
    /// Final relative residual |r|/|b|.
    pub relative_residual: f64,
}

/// Solves `A x = b` (A symmetric positive definite, x and b #N by 3) by conjugate gradients
/// with the block-diagonal (3×3 inverse) preconditioner, from the initial guess in `x`,
/// until |r| ≤ `tol`·|b| or `max_iterations`.
pub fn conjugate_gradient(a: &BlockMatrix, b: &[V3], x: &mut [V3], tol: f64, max_iterations: usize) -> CgReport {
    let n = b.len();
    let precond: Vec<M3> = (0..n).into_par_iter().map(|i| inverse(&a.blocks[a.find(i, i as u32)])).collect();
    let apply_m = |r: &[V3], z: &mut [V3]| z.par_iter_mut().with_min_len(256).enumerate().for_each(|(i, zi)| *zi = mat_vec(&precond[i], r[i]));
    let mut r = vec![[0.0; 3]; n];
    a.mul(x, &mut r);
    r.par_iter_mut().zip(b.par_iter()).for_each(|(ri, bi)| *ri = sub(*bi, *ri));
    let bnorm = dot_all(b, b).sqrt().max(f64::MIN_POSITIVE);
    let mut z = vec![[0.0; 3]; n];
    apply_m(&r, &mut z);
    let mut p = z.clone();
    let mut rz = dot_all(&r, &z);
    let mut q = vec![[0.0; 3]; n];
    let mut it = 0;
    let mut res = dot_all(&r, &r).sqrt() / bnorm;
    while it < max_iterations && res > tol {
        a.mul(&p, &mut q);
        let pq = dot_all(&p, &q);
        if !(pq > 0.0) {
            break;
        }
        let alpha = rz / pq;
        x.par_iter_mut().zip(p.par_iter()).for_each(|(xi, pi)| *xi = axpy(*xi, alpha, *pi));
        r.par_iter_mut().zip(q.par_iter()).for_each(|(ri, qi)| *ri = axpy(*ri, -alpha, *qi));
        apply_m(&r, &mut z);
        let rz_new = dot_all(&r, &z);
        let beta = rz_new / rz;
        rz = rz_new;
        p.par_iter_mut().zip(z.par_iter()).for_each(|(pi, zi)| *pi = axpy(*zi, beta, *pi));
        it += 1;
        res = dot_all(&r, &r).sqrt() / bnorm;
    }
    CgReport { iterations: it, relative_residual: res }
}

/// Inverse of a 3×3 matrix (identity when singular).
pub fn inverse(m: &M3) -> M3 {
    let c = [cross(m[1], m[2]), cross(m[2], m[0]), cross(m[0], m[1])];
    let det = dot(m[0], c[0]);
    if det.abs() < f64::MIN_POSITIVE * 1e10 {
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    }
    let mut inv = [[0.0; 3]; 3];
    for r in 0..3 {
        for k in 0..3 {
            inv[r][k] = c[k][r] / det;
        }
    }
    inv
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cg_solves_a_chain_laplacian_plus_mass() {
        let n = 50;
        let pairs: Vec<(u32, u32)> = (0..n as u32 - 1).map(|i| (i, i + 1)).collect();
        let mut a = BlockMatrix::with_pattern(n, &pairs);
        for i in 0..n {
            let k = a.find(i, i as u32);
            for c in 0..3 {
                a.blocks[k][c][c] += 1.0 + 2.0 * (c as f64 + 1.0);
            }
            if i + 1 < n {
                let k = a.find(i, i as u32 + 1);
                let k2 = a.find(i + 1, i as u32);
                for c in 0..3 {
                    a.blocks[k][c][c] -= c as f64 + 1.0;
                    a.blocks[k2][c][c] -= c as f64 + 1.0;
                }
            }
        }
        let truth: Vec<V3> = (0..n).map(|i| [(i as f64).sin(), 1.0, i as f64 * 0.1]).collect();
        let mut b = vec![[0.0; 3]; n];
        a.mul(&truth, &mut b);
        let mut x = vec![[0.0; 3]; n];
        let rep = conjugate_gradient(&a, &b, &mut x, 1e-12, 500);
        assert!(rep.relative_residual <= 1e-12, "{rep:?}");
        for i in 0..n {
            assert!(norm(sub(x[i], truth[i])) < 1e-9);
        }
        let m = [[2.0, 1.0, 0.0], [0.0, 3.0, 1.0], [1.0, 0.0, 4.0]];
        let mi = inverse(&m);
        for r in 0..3 {
            let col = mat_vec(&m, [mi[0][r], mi[1][r], mi[2][r]]);
            for c in 0..3 {
                assert!((col[c] - if c == r { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
    }
}
