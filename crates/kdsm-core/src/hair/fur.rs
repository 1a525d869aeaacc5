//! Procedural fur on a triangle mesh: stratified root scattering and strand growth.
//!
//! Randomness comes from a counter-based hash of (seed, item index) rather than a shared
//! generator, so every strand or triangle is computed independently and the result is the
//! same for any thread count.
use glam::Vec3;
use rayon::prelude::*;

/// SplitMix64 finalizer: a well-mixed 64-bit hash.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform number in [0, 1) from (seed, stream, index, slot).
fn uniform(seed: u64, stream: u64, index: u64, slot: u64) -> f64 {
    let h = mix(mix(mix(seed ^ stream.wrapping_mul(0xA24B_AED4_963E_E407)) ^ index) ^ slot);
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

const STREAM_SCATTER: u64 = 1;
const STREAM_STRAND: u64 = 2;

/// Additive recurrence of the plastic number (R2 sequence): well spread 2D points for any
/// sample count, so the roots of one triangle are stratified without knowing the count first.
const R2_A1: f64 = 0.754_877_666_246_692_8;
const R2_A2: f64 = 0.569_840_290_998_053_3;

fn triangle_corners(vertices: &[[f32; 3]], t: [u32; 3]) -> [Vec3; 3] {
    [
        Vec3::from(vertices[t[0] as usize]),
        Vec3::from(vertices[t[1] as usize]),
        Vec3::from(vertices[t[2] as usize]),
    ]
}

/// Scatters exactly `count` roots over the mesh (`vertices` #V by 3, `triangles` #T by 3),
/// with probability proportional to triangle area times the mean of the per-vertex
/// `density` (#V, weights in [0, 1], clamped; None = uniform). Triangle counts come from
/// systematic sampling of the cumulative weight (one random offset), positions inside a
/// triangle from a randomly shifted R2 sequence. Returns (root triangle #S, barycentric
/// coordinates #S by 3). Deterministic for a seed.
/// Panics when `count > 0` and the total weight is zero.
pub fn scatter_roots(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    density: Option<&[f32]>,
    count: usize,
    seed: u64,
) -> (Vec<u32>, Vec<[f32; 3]>) {
    if let Some(d) = density {
        assert_eq!(d.len(), vertices.len(), "density needs one weight per vertex");
    }
    let weights: Vec<f64> = triangles
        .par_iter()
        .map(|&t| {
            let [a, b, c] = triangle_corners(vertices, t);
            let area = 0.5 * (b - a).cross(c - a).length() as f64;
            let dens = match density {
                Some(d) => {
                    let w = |i: u32| d[i as usize].clamp(0.0, 1.0) as f64;
                    (w(t[0]) + w(t[1]) + w(t[2])) / 3.0
                }
                None => 1.0,
            };
            area * dens
        })
        .collect();
    if count == 0 {
        return (Vec::new(), Vec::new());
    }
    let total: f64 = weights.iter().sum();
    assert!(total > 0.0, "scatter_roots: total area x density is zero");

    // first[i] = number of samples k with (k + u0) * total / count below the cumulative
    // weight before triangle i; monotone, ends at exactly `count`.
    let u0 = uniform(seed, STREAM_SCATTER, u64::MAX, 0);
    let mut first = Vec::with_capacity(triangles.len() + 1);
    first.push(0usize);
    let mut cumulative = 0.0f64;
    for (i, w) in weights.iter().enumerate() {
        cumulative += w;
        let n = if i + 1 == weights.len() {
            count
        } else {
            ((cumulative / total * count as f64 - u0).ceil().max(0.0) as usize).min(count)
        };
        first.push(n.max(*first.last().unwrap()));
    }

    let samples: Vec<(u32, [f32; 3])> = (0..count)
        .into_par_iter()
        .map(|k| {
            let tri = first.partition_point(|&f| f <= k) - 1;
            let j = (k - first[tri]) as f64;
            let s1 = uniform(seed, STREAM_SCATTER, tri as u64, 1);
            let s2 = uniform(seed, STREAM_SCATTER, tri as u64, 2);
            let r1 = (s1 + j * R2_A1).fract();
            let r2 = (s2 + j * R2_A2).fract();
            // Square-to-triangle map that preserves uniform density.
            let su = r1.sqrt();
            let b1 = (su * (1.0 - r2)) as f32;
            let b2 = (su * r2) as f32;
            let b0 = 1.0 - b1 - b2;
            (tri as u32, [b0, b1, b2])
        })
        .collect();
    samples.into_iter().unzip()
}

/// Shape of generated strands.
#[derive(Clone, Debug, PartialEq)]
pub struct FurParams {
    /// Mean strand length, metres.
    pub length: f32,
    /// Relative length variation: lengths are uniform in length * (1 ± length_jitter).
    pub length_jitter: f32,
    /// Rotation of the growth direction from the surface normal toward the comb direction
    /// between root and tip, radians (keep below ~1 so strands leave the surface).
    pub bend: f32,
    /// World direction strands lean toward, projected onto each root's tangent plane.
    pub comb: [f32; 3],
    /// Radius of the helical curl, metres.
    pub curl_amplitude: f32,
    /// Curl turns over a strand's length.
    pub curl_turns: f32,
    /// Amplitude of the smooth random wander, metres.
    pub noise: f32,
    /// Seed of every random choice.
    pub seed: u64,
}

impl Default for FurParams {
    fn default() -> Self {
        FurParams {
            length: 0.03,
            length_jitter: 0.2,
            bend: 0.5,
            comb: [0.0, -1.0, 0.0],
            curl_amplitude: 0.0,
            curl_turns: 0.0,
            noise: 0.001,
            seed: 0,
        }
    }
}

/// Per-strand lengths (#S, metres): `length * (1 + jitter * u)`, u uniform in [-1, 1) from
/// (seed, strand), never negative. `grow_strands` uses these when given no lengths.
pub fn jittered_lengths(count: usize, length: f32, jitter: f32, seed: u64) -> Vec<f32> {
    (0..count)
        .into_par_iter()
        .map(|s| {
            let u = uniform(seed, STREAM_STRAND, s as u64, 0) * 2.0 - 1.0;
            (length * (1.0 + jitter * u as f32)).max(0.0)
        })
        .collect()
}

/// Area-weighted vertex normals (#V by 3, unit; zero for unused vertices).
pub fn vertex_normals(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut acc = vec![Vec3::ZERO; vertices.len()];
    // Sequential scatter keeps the summation order, hence the bits, fixed.
    for &t in triangles {
        let [a, b, c] = triangle_corners(vertices, t);
        let n = (b - a).cross(c - a);
        for &i in &t {
            acc[i as usize] += n;
        }
    }
    acc.par_iter_mut().for_each(|n| *n = n.normalize_or_zero());
    acc
}

/// Splits `data` into the CSR ranges `offsets[s]..offsets[s+1]`, for parallel writes.
fn split_csr_mut<'a, T>(mut data: &'a mut [T], offsets: &[u32]) -> Vec<&'a mut [T]> {
    let mut parts = Vec::with_capacity(offsets.len().saturating_sub(1));
    for w in offsets.windows(2) {
        let (head, tail) = std::mem::take(&mut data).split_at_mut((w[1] - w[0]) as usize);
        parts.push(head);
        data = tail;
    }
    parts
}

/// CSR offsets (#S+1) of strands with the given particle counts (#S).
pub fn strand_offsets(particles_per_strand: &[u32]) -> Vec<u32> {
    let mut offsets = Vec::with_capacity(particles_per_strand.len() + 1);
    let mut acc = 0u64;
    offsets.push(0);
    for &n in particles_per_strand {
        acc += n as u64;
        assert!(acc <= u32::MAX as u64, "too many particles for u32 offsets");
        offsets.push(acc as u32);
    }
    offsets
}

/// Grows one strand per root. A strand starts exactly at its root point, computed in f32 as
/// `b0*v0 + b1*v1 + b2*v2` per component, leaves along the interpolated vertex normal and
/// turns by `params.bend` toward the comb direction from root to tip, with a helical curl and
/// a smooth wander that both fade in over the first quarter so the root segment stays on the
/// normal. All segments of a strand have the same length (strand length / (n - 1)).
///
/// `root_triangle` #S, `root_bary` #S by 3, `particles_per_strand` #S (each ≥ 2),
/// `lengths` #S metres (None = `jittered_lengths(S, length, length_jitter, seed)`).
/// Returns (points #P by 3, offsets #S+1). Parallel over strands, deterministic.
pub fn grow_strands(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    root_triangle: &[u32],
    root_bary: &[[f32; 3]],
    particles_per_strand: &[u32],
    lengths: Option<&[f32]>,
    params: &FurParams,
) -> (Vec<[f32; 3]>, Vec<u32>) {
    let s_count = root_triangle.len();
    assert_eq!(root_bary.len(), s_count, "root_bary needs one row per strand");
    assert_eq!(particles_per_strand.len(), s_count, "particles_per_strand needs one per strand");
    assert!(particles_per_strand.iter().all(|&n| n >= 2), "every strand needs ≥ 2 particles");
    assert!(root_triangle.iter().all(|&t| (t as usize) < triangles.len()), "root triangle out of range");
    let own_lengths;
    let lengths = match lengths {
        Some(l) => {
            assert_eq!(l.len(), s_count, "lengths needs one per strand");
            l
        }
        None => {
            own_lengths = jittered_lengths(s_count, params.length, params.length_jitter, params.seed);
            &own_lengths[..]
        }
    };
    let normals = vertex_normals(vertices, triangles);
    let offsets = strand_offsets(particles_per_strand);
    let mut points = vec![[0.0f32; 3]; *offsets.last().unwrap() as usize];
    let comb = Vec3::from(params.comb);
    let tau = std::f32::consts::TAU;

    split_csr_mut(&mut points, &offsets).into_par_iter().enumerate().for_each(|(s, strand)| {
        let t = triangles[root_triangle[s] as usize];
        let [b0, b1, b2] = root_bary[s];
        let (v0, v1, v2) = (vertices[t[0] as usize], vertices[t[1] as usize], vertices[t[2] as usize]);
        let root = [
            b0 * v0[0] + b1 * v1[0] + b2 * v2[0],
            b0 * v0[1] + b1 * v1[1] + b2 * v2[1],
            b0 * v0[2] + b1 * v1[2] + b2 * v2[2],
        ];
        let [n0, n1, n2] = [normals[t[0] as usize], normals[t[1] as usize], normals[t[2] as usize]];
        let mut n = (n0 * b0 + n1 * b1 + n2 * b2).normalize_or_zero();
        if n == Vec3::ZERO {
            let [a, b, c] = triangle_corners(vertices, t);
            n = (b - a).cross(c - a).normalize_or(Vec3::Y);
        }
        let tangent_comb = comb - n * comb.dot(n);
        let (tangent, bend) = if tangent_comb.length() > 1e-4 * comb.length().max(1e-12) {
            (tangent_comb.normalize(), params.bend)
        } else {
            (n.any_orthonormal_vector(), 0.0)
        };
        let binormal = n.cross(tangent);
        let r = |slot: u64| uniform(params.seed, STREAM_STRAND, s as u64, slot) as f32;
        let length = lengths[s];
        let segments = (strand.len() - 1) as f32;
        let step = length / segments;
        let curl_phase = tau * r(1);
        let curl_gain = if length > 0.0 { tau * params.curl_turns * params.curl_amplitude / length } else { 0.0 };
        let (w1, w2) = (tau * (1.0 + r(2)), tau * (1.0 + r(3)));
        let (p1, p2) = (tau * r(4), tau * r(5));
        // A wander of amplitude `noise` at angular frequency w needs a slope of noise * w / length.
        let noise_gain = if length > 0.0 { params.noise / length } else { 0.0 };

        let mut p = Vec3::from(root);
        strand[0] = root;
        for k in 1..strand.len() {
            let sigma = (k as f32 - 0.5) / segments;
            let (sb, cb) = (bend * sigma).sin_cos();
            let dir = n * cb + tangent * sb;
            let side = tangent * cb - n * sb;
            let x = (sigma / 0.25).min(1.0);
            let ramp = x * x * (3.0 - 2.0 * x);
            let (sc, cc) = (tau * params.curl_turns * sigma + curl_phase).sin_cos();
            let curl = (binormal * cc - side * sc) * curl_gain;
            let wander = (side * (w1 * (w1 * sigma + p1).sin()) + binormal * (w2 * (w2 * sigma + p2).sin())) * noise_gain;
            let heading = (dir + (curl + wander) * ramp).normalize_or(dir);
            p += heading * step;
            strand[k] = p.into();
        }
    });
    (points, offsets)
}

/// Splits `total` particles over strands in proportion to `weights` (#S, e.g. lengths, so
/// segments are similar across strands), each strand getting at least `min_per_strand`;
/// the remainder goes by largest fractional share (ties to the lower index). Sums to `total`.
/// Panics when `total < min_per_strand * S`.
pub fn distribute_particles(weights: &[f32], total: usize, min_per_strand: u32) -> Vec<u32> {
    let s_count = weights.len();
    let base = min_per_strand as usize * s_count;
    assert!(total >= base, "need at least {min_per_strand} particles per strand");
    let mut counts = vec![min_per_strand; s_count];
    if s_count == 0 {
        return counts;
    }
    let spare = (total - base) as f64;
    let w_sum: f64 = weights.iter().map(|&w| w.max(0.0) as f64).sum();
    let share = |s: usize| {
        if w_sum > 0.0 {
            spare * weights[s].max(0.0) as f64 / w_sum
        } else {
            spare / s_count as f64
        }
    };
    let mut given = 0usize;
    let mut fractions: Vec<(f64, usize)> = Vec::with_capacity(s_count);
    for (s, c) in counts.iter_mut().enumerate() {
        let q = share(s);
        let whole = q.floor();
        *c += whole as u32;
        given += whole as usize;
        fractions.push((q - whole, s));
    }
    let left = (total - base).saturating_sub(given);
    fractions.par_sort_unstable_by(|a, b| b.0.partial_cmp(&a.0).unwrap().then(a.1.cmp(&b.1)));
    for &(_, s) in fractions.iter().take(left) {
        counts[s] += 1;
    }
    counts
}

/// Render widths per particle (#P, metres) for strands with CSR `offsets` (#S+1): linear from
/// `root_width` at the root to `tip_width` at the tip.
pub fn taper_widths(offsets: &[u32], root_width: f32, tip_width: f32) -> Vec<f32> {
    let mut widths = vec![0.0f32; offsets.last().copied().unwrap_or(0) as usize];
    split_csr_mut(&mut widths, offsets).into_par_iter().for_each(|strand| {
        let last = (strand.len().max(2) - 1) as f32;
        for (k, w) in strand.iter_mut().enumerate() {
            let u = k as f32 / last;
            *w = root_width + (tip_width - root_width) * u;
        }
    });
    widths
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::implicit::{Implicit, Primitive};
    use crate::geometry::isosurface::marching_tetrahedra;

    fn sphere(r: f32) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        let imp = Implicit { primitives: vec![Primitive::Ellipsoid { center: [0.0; 3], radii: [r; 3] }], blend: 0.0 };
        let h = r / 10.0;
        let n = 27;
        let o = [-13.0 * h; 3];
        marching_tetrahedra(&imp.sample_grid(o, h, [n; 3]), [n; 3], o, h)
    }

    fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(f)
    }

    #[test]
    fn scatter_gives_exact_count_and_follows_area_and_density() {
        // Two triangles, areas 1 and 3 (x-y plane).
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [3.0, 0.0, 0.0], [3.0, 2.0, 0.0], [6.0, 0.0, 0.0]];
        let t = [[0, 1, 2], [3, 5, 4]];
        // Second triangle is wider: base 3, height 2.
        let (tri, bary) = scatter_roots(&v, &t, None, 1001, 7);
        assert_eq!(tri.len(), 1001);
        let n1 = tri.iter().filter(|&&x| x == 1).count();
        assert!((n1 as i64 - 751).abs() <= 1, "{n1}");
        for b in &bary {
            assert!(b.iter().all(|&x| (0.0..=1.0).contains(&x)));
            assert!((b.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        }
        // Zero density on the second triangle's vertices: everything on the first.
        let dens = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
        let (tri, _) = scatter_roots(&v, &t, Some(&dens), 100, 7);
        assert!(tri.iter().all(|&x| x == 0));
    }

    #[test]
    fn scatter_is_stratified_inside_a_triangle() {
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let (_, bary) = scatter_roots(&v, &[[0, 1, 2]], None, 400, 3);
        let (_, bary2) = scatter_roots(&v, &[[0, 1, 2]], None, 400, 3);
        assert_eq!(bary, bary2);
        // The corner sub-triangle b0 > 3/4 holds 1/16 of the area: 25 of 400 samples.
        let near_corner = bary.iter().filter(|b| b[0] > 0.75).count();
        assert!((near_corner as i64 - 25).abs() <= 8, "{near_corner}");
    }

    #[test]
    fn results_do_not_depend_on_thread_count() {
        let (v, t) = sphere(0.1);
        let params = FurParams { curl_amplitude: 0.002, curl_turns: 2.0, noise: 0.002, ..Default::default() };
        let run = || {
            let (tri, bary) = scatter_roots(&v, &t, None, 3000, 11);
            let counts = vec![7u32; tri.len()];
            let (pts, off) = grow_strands(&v, &t, &tri, &bary, &counts, None, &params);
            (tri, bary, pts, off)
        };
        let a = in_pool(1, run);
        let b = in_pool(3, run);
        assert_eq!(a, b);
    }

    #[test]
    fn strands_start_at_roots_keep_equal_segments_and_leave_the_sphere() {
        let r = 0.1;
        let (v, t) = sphere(r);
        let params = FurParams {
            length: 0.05,
            length_jitter: 0.3,
            bend: 0.8,
            comb: [0.0, -1.0, 0.0],
            curl_amplitude: 0.004,
            curl_turns: 3.0,
            noise: 0.003,
            seed: 5,
        };
        let (tri, bary) = scatter_roots(&v, &t, None, 500, 2);
        let counts: Vec<u32> = (0..500).map(|s| 2 + (s % 13) as u32).collect();
        let (pts, off) = grow_strands(&v, &t, &tri, &bary, &counts, None, &params);
        let lengths = jittered_lengths(500, 0.05, 0.3, 5);
        assert_eq!(off.len(), 501);
        assert_eq!(*off.last().unwrap() as usize, pts.len());
        for s in 0..500 {
            let strand = &pts[off[s] as usize..off[s + 1] as usize];
            let tr = t[tri[s] as usize];
            let [b0, b1, b2] = bary[s];
            let (v0, v1, v2) = (v[tr[0] as usize], v[tr[1] as usize], v[tr[2] as usize]);
            let root = [0, 1, 2].map(|k| b0 * v0[k] + b1 * v1[k] + b2 * v2[k]);
            assert_eq!(strand[0], root);
            let step = lengths[s] / (strand.len() - 1) as f32;
            let root_radius = Vec3::from(root).length();
            for k in 1..strand.len() {
                let seg = (Vec3::from(strand[k]) - Vec3::from(strand[k - 1])).length();
                assert!((seg - step).abs() < 1e-5 * step.max(1e-3) + 1e-7, "{seg} vs {step}");
                assert!(Vec3::from(strand[k]).length() > root_radius, "particle inside the sphere");
            }
        }
    }

    #[test]
    fn particle_split_is_exact_and_proportional() {
        let counts = distribute_particles(&[1.0, 2.0, 1.0, 0.0], 20, 2);
        assert_eq!(counts.iter().sum::<u32>(), 20);
        assert!(counts.iter().all(|&c| c >= 2));
        assert_eq!(counts, vec![5, 8, 5, 2]);
        let w = taper_widths(&strand_offsets(&[3, 2]), 1.0, 0.0);
        assert_eq!(w, vec![1.0, 0.5, 0.0, 1.0, 0.0]);
    }
}
