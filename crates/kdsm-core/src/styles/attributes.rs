//! Render parameters blended by the style ramp (colour, specular, roughness, width scale…).
use rayon::prelude::*;

use super::ramp::ramp;

/// Per-particle attributes: `values` is #S by C (style s's C parameters, row-major),
/// `wetness` #P; writes `out` #P by C (row-major), each row the ramp blend of the rows of
/// `values` at that particle's wetness (so each stays within the styles' range).
pub fn blend_attributes(knots: &[f32], values: &[f32], channels: usize, wetness: &[f32], out: &mut [f32]) {
    assert_eq!(values.len(), knots.len() * channels, "one row of values per style");
    assert_eq!(out.len(), wetness.len() * channels, "one output row per particle");
    if channels == 0 {
        return;
    }
    out.par_chunks_mut(channels).with_min_len(4096).zip(wetness.par_iter()).for_each(|(o, &w)| {
        let (s, t) = ramp(knots, w);
        let a = &values[s * channels..(s + 1) * channels];
        if t == 0.0 {
            o.copy_from_slice(a);
        } else {
            let b = &values[(s + 1) * channels..(s + 2) * channels];
            for c in 0..channels {
                o[c] = a[c] + t * (b[c] - a[c]);
            }
        }
    });
}

/// The render primvars of the styles' `Render` rows (colour r, g, b, specular, roughness,
/// width scale) in one fused parallel pass, no temporaries: for each particle the ramp blend
/// of `values` (#S rows) at its wetness, written as `colour` #P by 3, `specular` #P,
/// `roughness` #P and `widths` #P (`base_widths` × the blended width scale, m). The same
/// numbers as [`blend_attributes`] with 6 channels followed by the split and the multiply.
#[allow(clippy::too_many_arguments)]
pub fn blend_primvars(
    knots: &[f32],
    values: &[[f32; 6]],
    wetness: &[f32],
    base_widths: &[f32],
    colour: &mut [[f32; 3]],
    specular: &mut [f32],
    roughness: &mut [f32],
    widths: &mut [f32],
) {
    let p = wetness.len();
    assert_eq!(values.len(), knots.len(), "one row of values per style");
    assert!(base_widths.len() == p && colour.len() == p && specular.len() == p && roughness.len() == p && widths.len() == p,
        "one output per particle");
    const CHUNK: usize = 8192;
    colour
        .par_chunks_mut(CHUNK)
        .zip(specular.par_chunks_mut(CHUNK))
        .zip(roughness.par_chunks_mut(CHUNK))
        .zip(widths.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(c, (((col, spec), rough), wid))| {
            let base = c * CHUNK;
            for j in 0..col.len() {
                let i = base + j;
                let (s, t) = ramp(knots, wetness[i]);
                let a = &values[s];
                let row = if t == 0.0 {
                    *a
                } else {
                    let b = &values[s + 1];
                    std::array::from_fn(|k| a[k] + t * (b[k] - a[k]))
                };
                col[j] = [row[0], row[1], row[2]];
                spec[j] = row[3];
                rough[j] = row[4];
                wid[j] = base_widths[i] * row[5];
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_the_styles_at_the_knots_and_in_range_between() {
        let knots = [0.0, 0.5, 1.0];
        let values = [1.0, 10.0, 0.0, 20.0, 0.5, 40.0];
        let w = [0.0, 0.5, 1.0, 0.25, 0.75];
        let mut out = vec![0.0; 10];
        blend_attributes(&knots, &values, 2, &w, &mut out);
        assert_eq!(&out[0..6], &values[..]);
        assert_eq!(&out[6..8], &[0.5, 15.0]);
        assert_eq!(&out[8..10], &[0.25, 30.0]);
    }

    #[test]
    fn fused_primvars_match_the_channel_blend() {
        let knots = [0.0, 0.5, 1.0];
        let rows = [[0.3, 0.2, 0.1, 0.3, 0.6, 1.0], [0.2, 0.1, 0.05, 0.5, 0.4, 0.85], [0.1, 0.05, 0.0, 0.8, 0.2, 0.7]];
        let w: Vec<f32> = (0..20000).map(|i| (i as f32 * 0.37).sin() * 0.7 + 0.5).collect();
        let base: Vec<f32> = (0..w.len()).map(|i| 1e-3 * (1.0 + (i % 7) as f32)).collect();
        let mut all = vec![0.0; w.len() * 6];
        blend_attributes(&knots, rows.as_flattened(), 6, &w, &mut all);
        let n = w.len();
        let (mut col, mut spec, mut rough, mut wid) = (vec![[0.0; 3]; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        blend_primvars(&knots, &rows, &w, &base, &mut col, &mut spec, &mut rough, &mut wid);
        for i in 0..n {
            let a = &all[6 * i..6 * i + 6];
            assert_eq!(col[i], [a[0], a[1], a[2]]);
            assert_eq!((spec[i], rough[i], wid[i]), (a[3], a[4], base[i] * a[5]));
        }
    }
}
