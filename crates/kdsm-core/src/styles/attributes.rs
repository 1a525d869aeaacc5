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
}
