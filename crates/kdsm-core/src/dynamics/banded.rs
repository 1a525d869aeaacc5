//! Symmetric positive definite banded matrices and their O(n·b²) Cholesky solve: the
//! per-strand implicit system. A strand's springs couple particles up to three apart (edge,
//! bending, torsion, altitude over i..i+3), so with 3 unknowns per particle the scalar
//! half-bandwidth is 3·3 + 2 = 11.

/// A symmetric n×n matrix storing its lower band: `a[i][k]` is entry (i, i − k), k ≤ bw.
#[derive(Clone, Debug)]
pub struct BandedMatrix {
    /// Size.
    pub n: usize,
    /// Half-bandwidth.
    pub bw: usize,
    data: Vec<f64>,
}

impl BandedMatrix {
    /// The zero n×n matrix of half-bandwidth `bw`.
    pub fn zeros(n: usize, bw: usize) -> BandedMatrix {
        BandedMatrix { n, bw, data: vec![0.0; n * (bw + 1)] }
    }

    /// Resets to zero with size `n` (keeps the allocation).
    pub fn reset(&mut self, n: usize) {
        self.n = n;
        self.data.clear();
        self.data.resize(n * (self.bw + 1), 0.0);
    }

    /// Adds `v` to entry (i, j) (and so to (j, i)); |i − j| must be within the band.
    #[inline]
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let (r, c) = if i >= j { (i, j) } else { (j, i) };
        debug_assert!(r - c <= self.bw);
        self.data[r * (self.bw + 1) + (r - c)] += v;
    }

    /// Adds `v` to the symmetric pair (i, j), (j, i) once for i ≠ j: use when visiting every
    /// ordered pair of a symmetric contribution, to add the lower entry only.
    #[inline]
    pub fn add_lower(&mut self, i: usize, j: usize, v: f64) {
        if i >= j {
            self.add(i, j, v);
        }
    }

    /// Entry (i, j).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (r, c) = if i >= j { (i, j) } else { (j, i) };
        if r - c > self.bw {
            0.0
        } else {
            self.data[r * (self.bw + 1) + (r - c)]
        }
    }

    /// In-place Cholesky factorization `A = L Lᵀ`; Err(row) when a pivot is not positive.
    pub fn factor(&mut self) -> Result<(), usize> {
        let (n, bw, w) = (self.n, self.bw, self.bw + 1);
        for i in 0..n {
            let j0 = i.saturating_sub(bw);
            for j in j0..=i {
                // s = A(i,j) − Σ_{k<j} L(i,k) L(j,k)
                let mut s = self.data[i * w + (i - j)];
                let k0 = j0.max(j.saturating_sub(bw));
                for k in k0..j {
                    s -= self.data[i * w + (i - k)] * self.data[j * w + (j - k)];
                }
                if i == j {
                    if !(s > 0.0) {
                        return Err(i);
                    }
                    self.data[i * w] = s.sqrt();
                } else {
                    self.data[i * w + (i - j)] = s / self.data[j * w];
                }
            }
        }
        Ok(())
    }

    /// Solves `L Lᵀ x = b` in place after [`factor`](Self::factor).
    pub fn solve(&self, b: &mut [f64]) {
        let (n, bw, w) = (self.n, self.bw, self.bw + 1);
        for i in 0..n {
            let mut s = b[i];
            for k in i.saturating_sub(bw)..i {
                s -= self.data[i * w + (i - k)] * b[k];
            }
            b[i] = s / self.data[i * w];
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for k in i + 1..(i + bw + 1).min(n) {
                s -= self.data[k * w + (k - i)] * b[k];
            }
            b[i] = s / self.data[i * w];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn banded_cholesky_solves_a_random_spd_system() {
        let (n, bw) = (40, 11);
        let mut a = BandedMatrix::zeros(n, bw);
        let mut dense = vec![vec![0.0; n]; n];
        let mut seed = 1u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        for i in 0..n {
            for j in i.saturating_sub(bw)..i {
                let v = rnd();
                a.add(i, j, v);
                dense[i][j] += v;
                dense[j][i] += v;
            }
            a.add(i, i, 12.0);
            dense[i][i] += 12.0;
        }
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b: Vec<f64> = (0..n).map(|i| (0..n).map(|j| dense[i][j] * x[j]).sum()).collect();
        a.factor().unwrap();
        a.solve(&mut b);
        for i in 0..n {
            assert!((b[i] - x[i]).abs() < 1e-10);
        }
    }

    #[test]
    fn indefinite_matrix_is_reported() {
        let mut a = BandedMatrix::zeros(3, 1);
        a.add(0, 0, 1.0);
        a.add(1, 0, 2.0);
        a.add(1, 1, 1.0);
        a.add(2, 2, 1.0);
        assert_eq!(a.factor(), Err(1));
    }
}
