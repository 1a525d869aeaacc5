//! Extension of values from known samples into unknown ones, one layer of neighbours at a
//! time (the velocity beyond the water surface, φ into solids).
use rayon::prelude::*;

use super::grid::lijk;

/// Extends `values` (a lattice of `dims`) from the samples where `known` is true into the
/// unknown ones, `layers` times: an unknown sample with known face neighbours (±x, ±y, ±z)
/// takes their mean and becomes known. Each layer is a parallel Jacobi pass, so the result
/// is deterministic. Returns the number of samples filled. `values`, `known` are #samples.
pub fn extrapolate(values: &mut [f64], known: &mut [bool], dims: [usize; 3], layers: usize) -> usize {
    let mut filled = 0;
    for _ in 0..layers {
        let updates: Vec<(usize, f64)> = (0..values.len())
            .into_par_iter()
            .with_min_len(1024)
            .filter_map(|c| {
                if known[c] {
                    return None;
                }
                let q = lijk(dims, c);
                let mut s = 0.0;
                let mut n = 0;
                for a in 0..3 {
                    let stride = if a == 0 { 1 } else if a == 1 { dims[0] } else { dims[0] * dims[1] };
                    if q[a] > 0 && known[c - stride] {
                        s += values[c - stride];
                        n += 1;
                    }
                    if q[a] + 1 < dims[a] && known[c + stride] {
                        s += values[c + stride];
                        n += 1;
                    }
                }
                (n > 0).then(|| (c, s / n as f64))
            })
            .collect();
        if updates.is_empty() {
            break;
        }
        filled += updates.len();
        for (c, v) in updates {
            values[c] = v;
            known[c] = true;
        }
    }
    filled
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_constant_spreads_exactly_one_layer_per_pass() {
        let dims = [6, 1, 1];
        let mut v = vec![7.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let mut k = vec![true, false, false, false, false, false];
        let n = extrapolate(&mut v, &mut k, dims, 2);
        assert_eq!(n, 2);
        assert_eq!(v, vec![7.0, 7.0, 7.0, 0.0, 0.0, 0.0]);
        assert_eq!(k, vec![true, true, true, false, false, false]);
    }
}
