//! Collision objects of hair: the body through its signed distance, and analytic capsules
//! (brushes, combs) moving linearly over a frame. A particle closer than the object's
//! thickness is moved out along the outward normal (position correction) and loses its
//! velocity into the object relative to the object's velocity (velocity correction).
use crate::geometry::sdf::SignedDistance;

use super::vec3::*;

/// An object hair collides with.
#[derive(Clone, Copy)]
pub enum Collider<'a> {
    /// A signed distance field (the deformed body), static over the frame; its velocity at a
    /// particle is taken as the particle's target velocity (the skin carries the hair).
    Field {
        /// The signed distance.
        distance: &'a dyn SignedDistance,
        /// Distance to keep, m.
        thickness: f64,
        /// Deepest penetration searched for, m (deeper particles are not corrected).
        max_depth: f64,
    },
    /// A capsule (segment a–b, radius r) moving linearly from its start to its end pose over
    /// the frame.
    Capsule {
        /// Segment end a at the start and end of the frame, m.
        a: [V3; 2],
        /// Segment end b at the start and end of the frame, m.
        b: [V3; 2],
        /// Radius, m.
        radius: f64,
        /// Distance to keep, m.
        thickness: f64,
    },
}

/// The closest-surface query of a collider: signed distance minus thickness (negative =
/// too close), outward normal and the surface velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Signed distance minus thickness, m.
    pub gap: f64,
    /// Outward unit normal.
    pub normal: V3,
    /// Velocity of the object at the contact, m/s (None: use the particle's target velocity).
    pub velocity: Option<V3>,
}

impl Collider<'_> {
    /// The contact at `p` at frame fraction `tau` (0..1) of a frame `frame_dt` s long, when
    /// the gap is below `reach` m; None farther away.
    pub fn contact(&self, p: V3, tau: f64, frame_dt: f64, reach: f64) -> Option<Contact> {
        match *self {
            Collider::Field { distance, thickness, max_depth } => {
                let s = distance.sample(to_f32(p), (reach.max(0.0) + thickness + max_depth) as f32)?;
                let gap = s.signed_distance as f64 - thickness;
                if gap > reach {
                    return None;
                }
                Some(Contact { gap, normal: from_f32(s.normal), velocity: None })
            }
            Collider::Capsule { a, b, radius, thickness } => {
                let pa = axpy(a[0], tau, sub(a[1], a[0]));
                let pb = axpy(b[0], tau, sub(b[1], b[0]));
                let e = sub(pb, pa);
                let ee = dot(e, e);
                let s = if ee > 0.0 { (dot(sub(p, pa), e) / ee).clamp(0.0, 1.0) } else { 0.0 };
                let c = axpy(pa, s, e);
                let d = sub(p, c);
                let l = norm(d);
                let gap = l - radius - thickness;
                if gap > reach {
                    return None;
                }
                let normal = if l > 1e-15 { scale(d, 1.0 / l) } else { [0.0, 1.0, 0.0] };
                let va = scale(sub(a[1], a[0]), 1.0 / frame_dt);
                let vb = scale(sub(b[1], b[0]), 1.0 / frame_dt);
                Some(Contact { gap, normal, velocity: Some(axpy(scale(va, 1.0 - s), s, vb)) })
            }
        }
    }
}

/// Resolves contact of one particle at `x` with velocity `v` (target velocity `vt`): pushes it
/// out of every collider and removes its approaching relative velocity. Returns the
/// deepest penetration (−gap, m) found before the correction, 0 when none.
pub fn resolve(colliders: &[Collider], x: &mut V3, v: &mut V3, vt: V3, tau: f64, frame_dt: f64) -> f64 {
    let mut depth: f64 = 0.0;
    for c in colliders {
        if let Some(k) = c.contact(*x, tau, frame_dt, 0.0) {
            if k.gap < 0.0 {
                depth = depth.max(-k.gap);
                *x = axpy(*x, -k.gap, k.normal);
                let vo = k.velocity.unwrap_or(vt);
                let vn = dot(sub(*v, vo), k.normal);
                if vn < 0.0 {
                    *v = axpy(*v, -vn, k.normal);
                }
            }
        }
    }
    depth
}

/// Push-and-project iterations of [`resolve_on_sphere`].
const SPHERE_PUSH_ITERATIONS: usize = 8;

/// [`resolve`] for the end `x` of a segment of rest length `l` whose start `prev` is final
/// (docs/design.md §3.4.3, the same pushout the kinematic hair gets): the particle moves over
/// the sphere of radius `l` around `prev`, to its point nearest the deepest collider's offset
/// surface (taken as locally flat), up to 8 times, so the segment keeps its length exactly
/// while it leaves the object; the approaching relative velocity is removed as in
/// `resolve`. Returns the deepest penetration (−gap, m) found before the correction.
#[allow(clippy::too_many_arguments)]
pub fn resolve_on_sphere(colliders: &[Collider], prev: V3, l: f64, x: &mut V3, v: &mut V3, vt: V3, tau: f64, frame_dt: f64) -> f64 {
    let mut depth: f64 = 0.0;
    for it in 0..SPHERE_PUSH_ITERATIONS {
        let worst = colliders
            .iter()
            .filter_map(|c| c.contact(*x, tau, frame_dt, 0.0))
            .filter(|k| k.gap < 0.0)
            .min_by(|p, q| p.gap.total_cmp(&q.gap));
        let Some(k) = worst else { break };
        if it == 0 {
            depth = -k.gap;
        }
        *x = onto_offset_plane(prev, l, *x, k.normal, -k.gap);
        let vo = k.velocity.unwrap_or(vt);
        let vn = dot(sub(*v, vo), k.normal);
        if vn < 0.0 {
            *v = axpy(*v, -vn, k.normal);
        }
    }
    depth
}

/// The point of the sphere of radius `l` around `prev` nearest to `y` on the plane through
/// `y + push·n` normal to the unit `n`; the top of the sphere along `n` when the plane is
/// out of its reach.
fn onto_offset_plane(prev: V3, l: f64, y: V3, n: V3, push: f64) -> V3 {
    let t = sub(y, prev);
    let tn = dot(t, n);
    let h = tn + push;
    if h >= l {
        return axpy(prev, l, n);
    }
    let mut tan = axpy(t, -tn, n);
    if norm(tan) < 1e-12 * l.max(1e-300) {
        // Straight along the normal: any tangent will do; pick one deterministically.
        let a = if n[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
        tan = axpy(a, -dot(a, n), n);
    }
    let r = (l * l - h * h).max(0.0).sqrt() / norm(tan);
    let p = axpy(axpy(prev, h, n), r, tan);
    // Exactly l from prev, whatever the rounding above.
    let d = sub(p, prev);
    axpy(prev, l / norm(d), d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::sdf::Sphere;

    #[test]
    fn particles_are_pushed_out_and_stop_approaching() {
        let sphere = Sphere { center: [0.0; 3], radius: 1.0 };
        let cols = [Collider::Field { distance: &sphere, thickness: 0.01, max_depth: 0.5 }];
        let mut x = [0.0, 0.9, 0.0];
        let mut v = [0.0, -2.0, 1.0];
        let d = resolve(&cols, &mut x, &mut v, [0.0; 3], 1.0, 1.0 / 24.0);
        assert!((d - 0.11).abs() < 1e-5);
        assert!((norm(x) - 1.01).abs() < 1e-5);
        assert!(v[1].abs() < 1e-12 && v[2] == 1.0);
        // A moving capsule: contact at its interpolated pose with its velocity.
        let cap = Collider::Capsule { a: [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], b: [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]], radius: 0.1, thickness: 0.0 };
        let k = cap.contact([0.5, 0.05, 0.5], 0.5, 0.5, 1.0).unwrap();
        assert!((k.gap + 0.05).abs() < 1e-12);
        assert_eq!(k.velocity, Some([2.0, 0.0, 0.0]));
        assert!(cap.contact([0.5, 3.0, 0.5], 0.5, 0.5, 0.1).is_none());
    }

    #[test]
    fn a_segment_pushed_out_keeps_its_length() {
        let sphere = Sphere { center: [0.0; 3], radius: 1.0 };
        let cols = [Collider::Field { distance: &sphere, thickness: 0.01, max_depth: 0.5 }];
        // A root on the skin and its segment of 5 cm dipping into the sphere at various angles.
        let prev = [0.0, 1.0, 0.0];
        for angle in [0.1f64, 0.5, 1.0, 1.5] {
            let l = 0.05;
            let mut x = [l * angle.sin(), 1.0 - l * angle.cos(), 0.0];
            let mut v = [0.0; 3];
            let d = resolve_on_sphere(&cols, prev, l, &mut x, &mut v, [0.0; 3], 1.0, 1.0 / 24.0);
            assert!(d > 0.0, "angle {angle}: it was inside");
            assert!((norm(sub(x, prev)) - l).abs() < 1e-12, "angle {angle}: length {}", norm(sub(x, prev)));
            assert!(norm(x) >= 1.01 - 1e-4, "angle {angle}: still inside: {}", norm(x));
            // Along the sphere from where it was, not straight up: it keeps its side.
            assert!(x[0] > 0.0, "angle {angle}: {x:?}");
        }
    }
}
