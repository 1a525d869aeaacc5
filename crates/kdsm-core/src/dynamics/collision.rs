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
}
