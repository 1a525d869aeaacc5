//! Hair strands to screen space: per-particle projection and shading, near-plane clipping.
//!
//! Shading is evaluated once per particle (not per pixel): a hair segment covers a few
//! pixels at most, and millions of them must fit in seconds.
use glam::Vec3;
use rayon::prelude::*;

use super::camera::View;
use super::color;
use super::shading::Shading;

/// Particles per parallel work unit. Fixed, not derived from the thread count, so the
/// order of everything downstream (and hence the image) is the same on any machine.
pub(crate) const CHUNK: usize = 1 << 15;

/// Bit of [`HairVertex::rgb_flags`]: the segment from this particle to the next particle
/// of its strand is drawable from the two projected vertices.
pub(crate) const SEGMENT_FLAG: u32 = 1 << 24;

/// One hair particle in (supersampled) screen space.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct HairVertex {
    /// Pixel coordinates (supersampled pixels, origin top-left, y down).
    pub x: f32,
    pub y: f32,
    /// Inverse view depth (1/m); larger is closer.
    pub inv_z: f32,
    /// Shaded colour as packed sRGB8 in the low 24 bits ([`color::pack`]), flags above.
    pub rgb_flags: u32,
}

/// Screen-space hair of one frame.
#[derive(Debug, Default)]
pub(crate) struct PreparedHair {
    /// One entry per input particle (index-aligned with the input points).
    pub vertices: Vec<HairVertex>,
    /// Segments that crossed the near plane, cut there; both ends in front of the camera.
    pub clipped: Vec<[HairVertex; 2]>,
}

/// Makes CSR strand offsets safe to index `n_points` particles with: non-decreasing and
/// at most `n_points`. A malformed strand becomes shorter or empty instead of panicking.
pub(crate) fn sanitize_offsets(offsets: &[u32], n_points: usize) -> Vec<u32> {
    let cap = n_points.min(u32::MAX as usize) as u32;
    let mut prev = 0u32;
    offsets
        .iter()
        .enumerate()
        .map(|(k, &o)| {
            let o = if k == 0 { o.min(cap) } else { o.clamp(prev, cap) };
            prev = o;
            o
        })
        .collect()
}

/// Projects and shades every particle of the strands described by `points` (world, m) and
/// the CSR `offsets` (`S + 1` entries; strand `s` is particles `offsets[s]..offsets[s+1]`).
///
/// A segment is flagged drawable when both ends are finite, distinct and in front of the
/// near plane; a segment with exactly one end behind it is cut at the plane and stored in
/// [`PreparedHair::clipped`]. Particles outside every strand are never drawn.
pub(crate) fn prepare(
    view: &View,
    shading: &Shading,
    points: &[[f32; 3]],
    offsets: &[u32],
) -> PreparedHair {
    let points = &points[..points.len().min(u32::MAX as usize)];
    let offs = sanitize_offsets(offsets, points.len());
    let mut vertices = vec![HairVertex::default(); points.len()];
    let clipped: Vec<Vec<[HairVertex; 2]>> = vertices
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(ci, out)| prepare_chunk(view, shading, points, &offs, ci * CHUNK, out))
        .collect();
    PreparedHair { vertices, clipped: clipped.concat() }
}

/// Fills `out` (the vertices of particles `start..start + out.len()`) and returns the
/// near-clipped segments starting in that range, in particle order.
fn prepare_chunk(
    view: &View,
    shading: &Shading,
    points: &[[f32; 3]],
    offs: &[u32],
    start: usize,
    out: &mut [HairVertex],
) -> Vec<[HairVertex; 2]> {
    let mut clipped = Vec::new();
    // Index of the strand whose range contains the current particle, -1 before the first.
    let mut strand = offs.partition_point(|&o| o as usize <= start) as isize - 1;
    for (k, vout) in out.iter_mut().enumerate() {
        let i = start + k;
        while ((strand + 1) as usize) < offs.len() && offs[(strand + 1) as usize] as usize <= i {
            strand += 1;
        }
        if strand < 0 || strand as usize + 1 >= offs.len() {
            continue;
        }
        let (a, b) = (offs[strand as usize] as usize, offs[strand as usize + 1] as usize);

        let p = Vec3::from(points[i]);
        let vp = view.to_view(p);
        if !vp.is_finite() {
            continue;
        }
        let finite_at = |j: usize| Some(Vec3::from(points[j])).filter(|q| q.is_finite());
        let next = if i + 1 < b { finite_at(i + 1) } else { None };
        let prev = if i > a { finite_at(i - 1) } else { None };
        // Zero-length segments have no direction; borrow the neighbour's.
        let tangent = next
            .and_then(|q| (q - p).try_normalize())
            .or_else(|| prev.and_then(|q| (p - q).try_normalize()))
            .unwrap_or(view.up);
        let s = if b - a > 1 { (i - a) as f32 / (b - a - 1) as f32 } else { 0.0 };
        let to_eye = (view.eye - p).try_normalize().unwrap_or(-view.fwd);
        let rgb = color::pack(shading.hair(s, tangent, to_eye).into());

        let here = project(view, vp, rgb);
        *vout = here.unwrap_or(HairVertex { rgb_flags: rgb, ..HairVertex::default() });

        let Some(q) = next.filter(|&q| q != p) else { continue };
        let vq = view.to_view(q);
        if !vq.is_finite() {
            continue;
        }
        match (here, project(view, vq, rgb)) {
            (Some(_), Some(_)) => vout.rgb_flags |= SEGMENT_FLAG,
            (Some(h), None) if vq.z < view.near => {
                if let Some(cut) = project(view, cut_at_near(view, vp, vq), rgb) {
                    clipped.push([h, cut]);
                }
            }
            (None, Some(t)) if vp.z < view.near => {
                if let Some(cut) = project(view, cut_at_near(view, vq, vp), rgb) {
                    clipped.push([cut, t]);
                }
            }
            _ => {}
        }
    }
    clipped
}

/// Screen vertex of camera-frame point `v` (m) with colour `rgb`, if in front of the near
/// plane and representable.
#[inline]
fn project(view: &View, v: Vec3, rgb: u32) -> Option<HairVertex> {
    if !(v.z >= view.near) {
        return None;
    }
    let (x, y, inv_z) = view.project(v);
    (x.is_finite() && y.is_finite()).then_some(HairVertex { x, y, inv_z, rgb_flags: rgb })
}

/// Point where the camera-frame segment from `front` (z >= near) to `behind` (z < near)
/// crosses the near plane.
fn cut_at_near(view: &View, front: Vec3, behind: Vec3) -> Vec3 {
    let t = (front.z - view.near) / (front.z - behind.z);
    let mut c = front.lerp(behind, t);
    c.z = view.near; // exact, whatever the rounding in the lerp
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::camera::Camera;
    use crate::render::options::RenderOptions;

    fn setup() -> (View, Shading) {
        let cam = Camera::new([0.0, 0.0, 5.0], [0.0; 3], [0.0, 1.0, 0.0], 60.0, 100, 100);
        (View::new(&cam, 1), Shading::new(&RenderOptions::default()))
    }

    #[test]
    fn offsets_are_sanitized() {
        assert_eq!(sanitize_offsets(&[0, 3, 2, 9, 4], 5), vec![0, 3, 3, 5, 5]);
        assert_eq!(sanitize_offsets(&[7], 5), vec![5]);
        assert!(sanitize_offsets(&[], 5).is_empty());
    }

    #[test]
    fn flags_only_segments_inside_strands() {
        let (view, shading) = setup();
        let pts: Vec<[f32; 3]> = (0..7).map(|i| [i as f32 * 0.1, 0.0, 0.0]).collect();
        // Particle 0 is outside every strand; strands [1,4) and [4,7).
        let h = prepare(&view, &shading, &pts, &[1, 4, 7]);
        let flags: Vec<bool> =
            h.vertices.iter().map(|v| v.rgb_flags & SEGMENT_FLAG != 0).collect();
        assert_eq!(flags, [false, true, true, false, true, true, false]);
        assert!(h.clipped.is_empty());
        // Root is darker than tip.
        let lum = |v: &HairVertex| (v.rgb_flags & 0xff) + (v.rgb_flags >> 8 & 0xff);
        assert!(lum(&h.vertices[1]) < lum(&h.vertices[3]));
    }

    #[test]
    fn skips_nan_zero_length_and_clips_near_plane() {
        let (view, shading) = setup();
        let pts = [
            [0.0, 0.0, 0.0],
            [f32::NAN, 0.0, 0.0], // both segments touching it are dropped
            [0.0, 1.0, 0.0],
            [0.0, 1.0, 0.0], // zero-length segment 2 -> 3
            [0.0, 0.0, 4.0],
            [0.0, 0.5, 9.0], // behind the camera: segment 4 -> 5 is cut
            [0.0, 0.5, 10.0], // both behind: dropped
        ];
        let h = prepare(&view, &shading, &pts, &[0, 7]);
        let flags: Vec<bool> =
            h.vertices.iter().map(|v| v.rgb_flags & SEGMENT_FLAG != 0).collect();
        assert_eq!(flags, [false, false, false, true, false, false, false]);
        assert_eq!(h.clipped.len(), 1);
        let [a, b] = h.clipped[0];
        assert_eq!(a, h.vertices[4]);
        assert!((1.0 / b.inv_z - view.near).abs() < 1e-6);
        assert!(a.x.is_finite() && b.y.is_finite() && b.y < a.y);
    }

    #[test]
    fn chunk_boundaries_do_not_matter() {
        let (view, shading) = setup();
        let n = CHUNK * 2 + 17;
        let pts: Vec<[f32; 3]> = (0..n).map(|i| [(i % 13) as f32 * 0.01, (i % 7) as f32 * 0.02, 0.0]).collect();
        // Strands of 5 particles, straddling chunk boundaries.
        let offs: Vec<u32> = (0..=n as u32 / 5).map(|s| s * 5).collect();
        let h = prepare(&view, &shading, &pts, &offs);
        for (i, v) in h.vertices.iter().enumerate() {
            let expect = i % 5 != 4 && i + 1 < (n / 5) * 5 && pts[i] != pts[i + 1];
            assert_eq!(v.rgb_flags & SEGMENT_FLAG != 0, expect, "particle {i}");
        }
    }
}
