//! Reinitialization of φ to a signed distance by the fast sweeping method (Zhao 2005),
//! swept along hyperplanes i ± j ± k = const so that the cells of one plane, which never
//! neighbour each other, are updated in parallel (Detrixhe, Gibou, Min 2013). The result
//! does not depend on the number of threads.
use rayon::prelude::*;

use super::grid::MacGrid;
use super::SharedMut;

/// Distances to the interface at the cells next to a sign change (the cells keep their
/// sign and their position of the zero crossing): per axis the nearest crossing
/// h φ_i / (φ_i - φ_j) over neighbours j of the other sign, combined as
/// 1/d² = Σ_axes 1/d_a². Returns #cells, +∞ away from the interface.
fn interface_distances(grid: &MacGrid, phi: &[f64]) -> Vec<f64> {
    let [nx, ny, nz] = grid.dims;
    let h = grid.h;
    let strides = [1, nx, nx * ny];
    (0..phi.len())
        .into_par_iter()
        .with_min_len(1024)
        .map(|c| {
            let q = grid.ijk(c);
            let p = phi[c];
            let inside = p < 0.0;
            let mut inv2 = 0.0;
            for a in 0..3 {
                let n = [nx, ny, nz][a];
                let mut d = f64::INFINITY;
                for (ok, nb) in [(q[a] > 0, c.wrapping_sub(strides[a])), (q[a] + 1 < n, c + strides[a])] {
                    if ok && (phi[nb] < 0.0) != inside {
                        let t = p / (p - phi[nb]);
                        d = d.min(h * t.clamp(0.0, 1.0));
                    }
                }
                if d.is_finite() {
                    inv2 += 1.0 / (d * d).max(1e-30);
                }
            }
            if inv2 > 0.0 { 1.0 / inv2.sqrt() } else { f64::INFINITY }
        })
        .collect()
}

/// Solution of the discrete eikonal |∇d| = 1 at a cell whose smallest neighbour distances
/// per axis are `a` (any order), cell edge `h`.
#[inline]
fn eikonal(mut a: [f64; 3], h: f64) -> f64 {
    a.sort_by(|x, y| x.partial_cmp(y).unwrap());
    let mut x = a[0] + h;
    if x > a[1] {
        let (s, d) = (a[0] + a[1], a[0] - a[1]);
        x = 0.5 * (s + (2.0 * h * h - d * d).max(0.0).sqrt());
        if x > a[2] {
            let s = a[0] + a[1] + a[2];
            let q = a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
            x = (s + (s * s - 3.0 * (q - h * h)).max(0.0).sqrt()) / 3.0;
        }
    }
    x
}

/// Reinitializes `phi` (#cells, m) to the signed distance of its zero set: cells next to the
/// interface get their crossing distance, the rest `rounds` rounds of 8 parallel
/// hyperplane sweeps. Distances are capped at `max_distance` m (a narrow band; ∞ for none).
pub fn reinitialize(grid: &MacGrid, phi: &mut [f64], rounds: usize, max_distance: f64) {
    let [nx, ny, nz] = grid.dims;
    let h = grid.h;
    let mut d = interface_distances(grid, phi);
    if d.iter().all(|x| x.is_infinite()) {
        // No interface: a single phase, kept as it is apart from the cap.
        phi.par_iter_mut().for_each(|p| *p = p.clamp(-max_distance, max_distance));
        return;
    }
    let fixed: Vec<bool> = d.par_iter().map(|x| x.is_finite()).collect();
    let ptr = SharedMut(d.as_mut_ptr());
    let levels = nx + ny + nz - 2;
    for _ in 0..rounds {
        for dir in 0..8 {
            let flip = [dir & 1 == 1, dir & 2 == 2, dir & 4 == 4];
            for level in 0..levels {
                let i_lo = level.saturating_sub((ny - 1) + (nz - 1));
                let i_hi = level.min(nx - 1);
                (i_lo..=i_hi).into_par_iter().for_each(|ii| {
                    let rest = level - ii;
                    let j_lo = rest.saturating_sub(nz - 1);
                    let j_hi = rest.min(ny - 1);
                    for jj in j_lo..=j_hi {
                        let kk = rest - jj;
                        let i = if flip[0] { nx - 1 - ii } else { ii };
                        let j = if flip[1] { ny - 1 - jj } else { jj };
                        let k = if flip[2] { nz - 1 - kk } else { kk };
                        let c = grid.idx(i, j, k);
                        if fixed[c] {
                            continue;
                        }
                        // Safety: neighbours of c lie on planes level ± 1, which no worker
                        // writes during this plane; c itself is written only here.
                        unsafe {
                            let m = |ok: bool, nb: usize| if ok { ptr.read(nb) } else { f64::INFINITY };
                            let ax = m(i > 0, c.wrapping_sub(1)).min(m(i + 1 < nx, c + 1));
                            let ay = m(j > 0, c.wrapping_sub(nx)).min(m(j + 1 < ny, c + nx));
                            let az = m(k > 0, c.wrapping_sub(nx * ny)).min(m(k + 1 < nz, c + nx * ny));
                            if ax.is_finite() || ay.is_finite() || az.is_finite() {
                                let v = eikonal([ax, ay, az], h);
                                if v < ptr.read(c) {
                                    ptr.write(c, v);
                                }
                            }
                        }
                    }
                });
            }
        }
    }
    phi.par_iter_mut().zip(d.par_iter()).for_each(|(p, &dist)| {
        let s = if *p < 0.0 { -1.0 } else { 1.0 };
        *p = s * dist.min(max_distance);
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_distorted_sphere_becomes_its_distance_field() {
        let g = MacGrid::new([24, 24, 24], 1.0 / 24.0, [0.0; 3]);
        let c = g.centers();
        let r = 0.3;
        let exact: Vec<f64> = c.iter().map(|p| ((p[0] - 0.5).powi(2) + (p[1] - 0.5).powi(2) + (p[2] - 0.5).powi(2)).sqrt() - r).collect();
        // Same zero set, gradient far from 1: cube of the distance times 7.
        let mut phi: Vec<f64> = exact.iter().map(|d| 7.0 * d * (1.0 + d * d * 40.0)).collect();
        reinitialize(&g, &mut phi, 1, f64::INFINITY);
        let err = phi.iter().zip(&exact).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(err < 0.8 * g.h, "max error {err} vs h {}", g.h);
        assert!(phi.iter().zip(&exact).all(|(a, b)| (*a < 0.0) == (*b < 0.0)));
    }
}
