//! Linear RGB <-> sRGB8 conversion through lookup tables.
//!
//! Shading and the box filter work in linear light (averaging sRGB values would darken
//! anti-aliased edges); only storage of per-vertex hair colours and the final image use sRGB.
//! Tables are built once from the exact transfer function, so results are bit-identical
//! across runs and thread counts.
use std::sync::OnceLock;

/// Entries of the encoding table; 14 bits keep the error below one output level near black,
/// where the sRGB curve is steepest.
const ENCODE_BITS: u32 = 14;
const ENCODE_SIZE: usize = 1 << ENCODE_BITS;

struct Tables {
    decode: [f32; 256],
    encode: Box<[u8]>,
}

fn tables() -> &'static Tables {
    static TABLES: OnceLock<Tables> = OnceLock::new();
    TABLES.get_or_init(|| {
        let mut decode = [0.0f32; 256];
        for (i, d) in decode.iter_mut().enumerate() {
            *d = srgb_to_linear_exact(i as f32 / 255.0);
        }
        let encode = (0..ENCODE_SIZE)
            .map(|i| {
                let x = i as f32 / (ENCODE_SIZE - 1) as f32;
                (linear_to_srgb_exact(x) * 255.0 + 0.5) as u8
            })
            .collect();
        Tables { decode, encode }
    })
}

/// Exact sRGB transfer function: linear value in [0, 1] to encoded value in [0, 1].
pub fn linear_to_srgb_exact(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// Exact inverse sRGB transfer function: encoded value in [0, 1] to linear value in [0, 1].
pub fn srgb_to_linear_exact(x: f32) -> f32 {
    if x <= 0.040_45 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear value (clamped to [0, 1]; NaN maps to 0) to an sRGB8 level.
#[inline]
pub fn encode(x: f32) -> u8 {
    // `as usize` maps NaN to 0 and saturates, so no input can index out of range.
    let i = (x.clamp(0.0, 1.0) * (ENCODE_SIZE - 1) as f32 + 0.5) as usize;
    tables().encode[i.min(ENCODE_SIZE - 1)]
}

/// sRGB8 level to linear value in [0, 1].
#[inline]
pub fn decode(level: u8) -> f32 {
    tables().decode[level as usize]
}

/// Linear RGB to sRGB8 packed as `r | g << 8 | b << 16` (top byte zero).
#[inline]
pub fn pack(rgb: [f32; 3]) -> u32 {
    encode(rgb[0]) as u32 | (encode(rgb[1]) as u32) << 8 | (encode(rgb[2]) as u32) << 16
}

/// Inverse of [`pack`] (ignores the top byte), to linear RGB.
#[inline]
pub fn unpack(packed: u32) -> [f32; 3] {
    [
        decode(packed as u8),
        decode((packed >> 8) as u8),
        decode((packed >> 16) as u8),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_every_level() {
        for level in 0..=255u8 {
            assert_eq!(encode(decode(level)), level);
        }
    }

    #[test]
    fn table_encoding_matches_exact_curve() {
        for i in 0..=1000 {
            let x = i as f32 / 1000.0;
            let exact = linear_to_srgb_exact(x) * 255.0;
            assert!((encode(x) as f32 - exact).abs() <= 0.75, "x={x}");
        }
        assert_eq!(encode(f32::NAN), 0);
        assert_eq!(encode(-3.0), 0);
        assert_eq!(encode(7.0), 255);
    }

    #[test]
    fn pack_unpack() {
        let c = unpack(pack([0.2, 0.5, 1.0]));
        assert!((c[0] - 0.2).abs() < 0.01 && (c[1] - 0.5).abs() < 0.01 && c[2] == 1.0);
    }
}
