//! Behaviour of the integrator and the simulations: no overshoot of a critically damped
//! return, energy never increasing, static equilibrium, stability at the paper's stiffnesses.
use super::banded::BandedMatrix;
use super::collision::Collider;
use super::hair::{HairSetup, HairSim, StrandKind};
use super::integrator::{assemble, StepParticle};
use super::mesh::{DynamicMesh, MeshParams};
use super::springs::{critical_damping, spring_force, spring_jacobian, stiffness_per_length};
use super::strand::{step_strand, strand_potential, StrandRest, StrandStiffness, StrandWorkspace};
use super::substeps::SubstepParams;
use super::activation::ActivationParams;
use super::vec3::*;
use crate::test_util::worst;

fn box_mesh(h: f64) -> (Vec<V3>, Vec<[u32; 4]>) {
    let v = (0..8).map(|i| [h * (i & 1) as f64, h * ((i >> 1) & 1) as f64, h * ((i >> 2) & 1) as f64]).collect();
    (v, vec![[0, 1, 2, 4], [1, 3, 2, 7], [1, 4, 5, 7], [2, 7, 6, 4], [1, 2, 4, 7]])
}

fn one_step(x: &mut V3, v: &mut V3, p: &StepParticle, dt: f64) {
    let mut m = BandedMatrix::zeros(3, 2);
    let mut rhs = vec![[0.0; 3]];
    let xs = [*x];
    assemble(&xs, &[*v], std::slice::from_ref(p), &[], [0.0; 3], dt, &mut m, &mut rhs);
    m.factor().unwrap();
    let mut b = rhs[0].to_vec();
    m.solve(&mut b);
    *v = [b[0], b[1], b[2]];
    *x = axpy(*x, dt, *v);
}

#[test]
fn critically_damped_zero_length_spring_returns_without_overshoot() {
    for dt in [1e-3, 1.0 / 240.0, 1.0 / 24.0] {
        let (m, k, l_ref) = (0.01, 0.0414, 0.01);
        let ks = stiffness_per_length(k, l_ref);
        let mut p = StepParticle::free(m);
        p.add_anchor(ks, critical_damping(ks, m, 1.0), [0.0; 3], [0.0; 3]);
        let (mut x, mut v) = ([0.02, 0.0, 0.0], [0.0; 3]);
        let mut last = x[0];
        for _ in 0..(2.0 / dt) as usize {
            one_step(&mut x, &mut v, &p, dt);
            assert!(x[0] >= -1e-15, "overshoot at dt {dt}: {}", x[0]);
            assert!(x[0] <= last + 1e-15, "not monotone at dt {dt}");
            last = x[0];
        }
        assert!(x[0] < 1e-4 * 0.02, "returned: {} at dt {dt}", x[0]);
        // Underdamped (ζ = 0.2) does overshoot at a small step: the test can fail.
        if dt == 1e-3 {
            let mut q = StepParticle::free(m);
            q.add_anchor(ks, critical_damping(ks, m, 0.2), [0.0; 3], [0.0; 3]);
            let (mut x, mut v) = ([0.02, 0.0, 0.0], [0.0; 3]);
            let mut min: f64 = 0.0;
            for _ in 0..2000 {
                one_step(&mut x, &mut v, &q, dt);
                min = min.min(x[0]);
            }
            assert!(min < -1e-4);
        }
    }
}

#[test]
fn undriven_damped_mesh_never_gains_energy() {
    let (rest, tets) = box_mesh(0.1);
    let mass = vec![0.05; 8];
    let params = MeshParams { k_altitude: 0.0, gravity: [0.0, -9.81, 0.0], substeps: SubstepParams { min_substeps: 1, max_substeps: 1, ..Default::default() }, ..Default::default() };
    let mut m = DynamicMesh::new(&rest, &tets, &mass, &rest, params);
    for (i, v) in m.v.iter_mut().enumerate() {
        *v = [((i * 7) % 5) as f64 * 0.3 - 0.6, ((i * 3) % 4) as f64 * 0.2 - 0.3, ((i * 5) % 3) as f64 * 0.4 - 0.4];
    }
    for dt in [1.0 / 24.0, 1.0 / 240.0] {
        let mut mm = m.clone();
        let mut e = mm.energy();
        for _ in 0..200 {
            mm.step_frame(&rest, dt, &[], &[], &[]);
            let e1 = mm.energy();
            assert!(e1 <= e + 1e-12 * e.abs().max(1.0), "energy grew at dt {dt}: {e} -> {e1}");
            e = e1;
        }
    }
    // With altitude springs too, the undriven mesh comes to rest at its twin (up to the sag).
    let params = MeshParams { gravity: [0.0; 3], ..Default::default() };
    let mut m2 = DynamicMesh::new(&rest, &tets, &mass, &rest, params);
    m2.v = m.v.clone();
    for _ in 0..96 {
        m2.step_frame(&rest, 1.0 / 24.0, &[], &[], &[]);
    }
    assert!(m2.x.iter().zip(&rest).all(|(a, b)| norm(sub(*a, *b)) < 1e-6));
}

/// A strand of `n` particles from the origin along +x, `seg` m apart, `m` kg each.
fn strand(n: usize, seg: f64, m: f64) -> (StrandRest, Vec<V3>) {
    let x: Vec<V3> = (0..n).map(|i| [seg * i as f64, 0.0, 0.0]).collect();
    (StrandRest::new(&[0, n as u32], &x, &vec![m; n]), x)
}

/// Static equilibrium by Newton's method on the nonlinear energy (independent of the
/// integrator: it uses the nonlinear force and Jacobian of `springs`), root fixed.
fn newton_equilibrium(rest: &StrandRest, k: &StrandStiffness, g: V3, mut x: Vec<V3>) -> Vec<V3> {
    let n = x.len();
    let dof = 3 * (n - 1);
    let springs: Vec<(usize, usize, f64, f64)> = (1..n)
        .flat_map(|i| {
            let mut s = vec![(i - 1, i, stiffness_per_length(k.edge, rest.edge_l0[i]), rest.edge_l0[i])];
            if i >= 2 {
                s.push((i - 2, i, stiffness_per_length(k.bend, rest.bend_l0[i]), rest.bend_l0[i]));
            }
            if i >= 3 {
                s.push((i - 3, i, stiffness_per_length(k.twist, rest.twist_l0[i]), rest.twist_l0[i]));
            }
            s
        })
        .collect();
    for _ in 0..100 {
        let mut grad = vec![0.0; dof];
        let mut hess = vec![vec![0.0; dof]; dof];
        for i in 1..n {
            for c in 0..3 {
                grad[3 * (i - 1) + c] -= rest.mass[i] * g[c];
            }
        }
        for &(a, b, ks, l0) in &springs {
            let f = spring_force(x[a], x[b], ks, l0);
            let j = spring_jacobian(x[a], x[b], ks, l0);
            for (p, sgn) in [(a, -1.0), (b, 1.0)] {
                if p == 0 {
                    continue;
                }
                for c in 0..3 {
                    grad[3 * (p - 1) + c] -= -sgn * f[c] * -1.0 * -1.0; // −force on p
                }
            }
            // Hessian of the energy = −∂f/∂x: blocks +J (aa, bb), −J (ab, ba).
            for (p, q, s) in [(a, a, 1.0), (b, b, 1.0), (a, b, -1.0), (b, a, -1.0)] {
                if p == 0 || q == 0 {
                    continue;
                }
                for r in 0..3 {
                    for c in 0..3 {
                        hess[3 * (p - 1) + r][3 * (q - 1) + c] += s * j[r][c];
                    }
                }
            }
        }
        let gn: f64 = grad.iter().map(|g| g * g).sum::<f64>().sqrt();
        if gn < 1e-13 {
            break;
        }
        // Dense Gaussian elimination.
        let mut a = hess.clone();
        let mut b: Vec<f64> = grad.iter().map(|g| -g).collect();
        for col in 0..dof {
            let piv = (col..dof).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs())).unwrap();
            a.swap(col, piv);
            b.swap(col, piv);
            for r in col + 1..dof {
                let f = a[r][col] / a[col][col];
                for c in col..dof {
                    a[r][c] -= f * a[col][c];
                }
                b[r] -= f * b[col];
            }
        }
        for r in (0..dof).rev() {
            let s: f64 = (r + 1..dof).map(|c| a[r][c] * b[c]).sum();
            b[r] = (b[r] - s) / a[r][r];
        }
        let e0 = strand_potential(rest, 0, n, &x, k, g);
        let mut t = 1.0;
        loop {
            let y: Vec<V3> = (0..n).map(|i| if i == 0 { x[0] } else { axpy(x[i], t, [b[3 * (i - 1)], b[3 * (i - 1) + 1], b[3 * (i - 1) + 2]]) }).collect();
            if strand_potential(rest, 0, n, &y, k, g) <= e0 || t < 1e-8 {
                x = y;
                break;
            }
            t *= 0.5;
        }
    }
    x
}

#[test]
fn hanging_strand_settles_to_the_static_equilibrium() {
    let n = 10;
    let (rest, x0) = strand(n, 0.01, 1e-3);
    let k = StrandStiffness { edge: 0.414, bend: 0.0414, twist: 0.0414, altitude: 0.0, anchor: 0.0, zeta: 1.0 };
    let g = [0.0, -9.81, 0.0];
    let mut x = x0.clone();
    let mut v = vec![[0.0; 3]; n];
    let mut parts = vec![StepParticle::free(1e-3); n];
    parts[0].prescribed = Some(x0[0]);
    let mut ws = StrandWorkspace::default();
    // Air drag toward still air damps the pendulum swing (the springs only damp stretching);
    // it vanishes at rest, so the equilibrium is unchanged. Substeps of 1/240 s keep each
    // step's rotation small, as the frame's substep rule does.
    for p in parts.iter_mut().skip(1) {
        p.drag = 2e-3;
    }
    for _ in 0..4800 {
        assert!(step_strand(&rest, 0, n, &mut x, &mut v, &parts, &k, g, 1.0 / 240.0, &mut ws));
    }
    // Newton from a different start: hanging straight down, slightly stretched.
    let start: Vec<V3> = (0..n).map(|i| [1e-4 * i as f64, -0.0101 * i as f64, 0.0]).collect();
    let eq = newton_equilibrium(&rest, &k, g, start);
    let err = worst(x.iter().zip(&eq).map(|(a, b)| norm(sub(*a, *b))));
    assert!(err < 1e-6, "dynamic rest vs static solve: {err} m");
    assert!(eq[n - 1][1] < -0.08, "it hangs: {:?}", eq[n - 1]);
}

#[test]
fn stable_at_the_paper_stiffnesses_with_a_frame_step() {
    // Dynamic mesh: 41.4 N edge and anchor, 4.14 N altitude, one step per 1/24 s frame while
    // the KDSM jumps around by a metre per frame.
    let (rest, tets) = box_mesh(0.09);
    let mass = vec![1e-3; 8];
    let params = MeshParams { substeps: SubstepParams { min_substeps: 1, max_substeps: 1, ..Default::default() }, ..Default::default() };
    let mut m = DynamicMesh::new(&rest, &tets, &mass, &rest, params);
    // Bounded lag. Backward Euler on a critically damped anchor (ω = √(k/m), step h) leaves
    // e' = β (e + J) of an offset e after the target jumps by J, β = (1 + 2ωh)/(1 + 2ωh + ω²h²)
    // (plus a J/(1 + 2ωh + ω²h²) of carried momentum, folded in below); so e ≤ β J/(1 − β) with
    // J the largest jump so far. The softest anchor is 41.4 N over the longest edge (a face
    // diagonal, 0.09√2 m): ωh = 24, β = 0.079. Twice that bound for the edge springs and the
    // rotation, which the one-vertex model leaves out (measured: 0.114 m against 0.23 m).
    let (omega, h) = ((41.4 / (0.09 * 2f64.sqrt()) / 1e-3).sqrt(), 1.0 / 24.0);
    let beta = (1.0 + 2.0 * omega * h) / (1.0 + 2.0 * omega * h + (omega * h).powi(2));
    let mut prev_pose = rest.clone();
    let mut largest_jump: f64 = 0.0;
    for f in 0..96 {
        let a = f as f64 * 1.3;
        let pose: Vec<V3> = rest.iter().map(|p| [p[0] * a.cos() - p[2] * a.sin() + (a * 0.7).sin(), p[1] + (a * 1.1).cos(), p[0] * a.sin() + p[2] * a.cos()]).collect();
        largest_jump = worst(std::iter::once(largest_jump).chain(pose.iter().zip(&prev_pose).map(|(a, b)| norm(sub(*a, *b)))));
        let r = m.step_frame(&pose, h, &[], &[], &[]);
        assert!(m.x.iter().flatten().all(|v| v.is_finite()));
        let bound = 2.0 * beta * largest_jump / (1.0 - beta);
        assert!(r.max_offset <= bound, "frame {f}: offset {} > {bound} m ({r:?})", r.max_offset);
        prev_pose = pose;
    }
    assert!(largest_jump > 1.0, "the KDSM jumps by a metre: {largest_jump}");
    // Strands: the paper's hair stiffnesses, tiny masses, the root shaken by 5 cm a frame. The
    // same lag bound on each particle's anchor (0.0414 N over 8 mm, 0.1 mg: ωh = 300, β = 0.0066,
    // lag 3.3e-4 m), twice it, plus the sag m g / k (2e-7 m); measured: 3.0e-4 m.
    let k_strand = stiffness_per_length(StrandStiffness::simulated().anchor, 0.008);
    let omega = (k_strand / 1e-7).sqrt();
    let beta = (1.0 + 2.0 * omega * h) / (1.0 + 2.0 * omega * h + (omega * h).powi(2));
    let strand_bound = 2.0 * beta * 0.05 / (1.0 - beta) + 1e-7 * 9.81 / k_strand;
    let (rest, x0) = strand(12, 0.008, 1e-7);
    for k in [StrandStiffness::simulated(), StrandStiffness::shape_preserving()] {
        let mut x = x0.clone();
        let mut v = vec![[0.0; 3]; 12];
        let mut ws = StrandWorkspace::default();
        for f in 0..96 {
            let root = [0.05 * ((f % 2) as f64), 0.0, 0.0];
            let parts: Vec<StepParticle> = (0..12)
                .map(|i| {
                    let mut p = StepParticle::free(1e-7);
                    if i == 0 {
                        p.prescribed = Some(root);
                    } else {
                        let ks = stiffness_per_length(k.anchor, 0.008);
                        p.add_anchor(ks, critical_damping(ks, 1e-7, 1.0), add(x0[i], root), [0.0; 3]);
                    }
                    p
                })
                .collect();
            assert!(step_strand(&rest, 0, 12, &mut x, &mut v, &parts, &k, [0.0, -9.81, 0.0], 1.0 / 24.0, &mut ws));
            let dev = worst(x.iter().zip(&x0).map(|(a, b)| norm(sub(*a, add(*b, root)))));
            assert!(dev <= strand_bound, "frame {f}: {dev} > {strand_bound} m");
        }
    }
}

fn carpet_strands(nx: usize, n: usize) -> (StrandRest, Vec<V3>) {
    let mut pts = Vec::new();
    let mut off = vec![0u32];
    for s in 0..nx * nx {
        let (i, j) = ((s % nx) as f64, (s / nx) as f64);
        for k in 0..n {
            pts.push([0.01 * i + 0.0005 * k as f64, 0.004 * k as f64, 0.01 * j]);
        }
        off.push(pts.len() as u32);
    }
    let m = vec![1e-5; pts.len()];
    (StrandRest::new(&off, &pts, &m), pts)
}

/// Every strand of `rest` simulated, unlinked, under gravity, with activation `act`.
fn simulated_setup(rest: &StrandRest, act: ActivationParams) -> HairSetup {
    let n = rest.strand_count();
    HairSetup {
        kinds: vec![StrandKind::Simulated; n],
        links: vec![[None, None]; n],
        rest: rest.clone(),
        shape_preserving: StrandStiffness::shape_preserving(),
        simulated: StrandStiffness::simulated(),
        gravity: [0.0, -9.81, 0.0],
        activation: act,
        substeps: SubstepParams::default(),
        length_preservation: true,
    }
}

#[test]
fn brushed_hair_stays_out_of_the_brush_and_adaptive_caps_active_strands() {
    let (rest, pts) = carpet_strands(8, 10);
    let mk = |act: ActivationParams| simulated_setup(&rest, act);
    let mut all = HairSim::new(mk(ActivationParams::default()), &pts);
    let adaptive = ActivationParams { always_active: false, max_active: 5, triggers: super::activation::Triggers { contact_margin: Some(0.005), region: None, deviation: Some(1e-4) }, ..Default::default() };
    let mut ad = HairSim::new(mk(adaptive), &pts);
    let frames = 24;
    let mut moved: f64 = 0.0;
    for f in 0..frames {
        let z = |f: usize| -0.02 + 0.1 * f as f64 / frames as f64;
        let brush = Collider::Capsule { a: [[-0.05, 0.025, z(f)], [-0.05, 0.025, z(f + 1)]], b: [[0.15, 0.025, z(f)], [0.15, 0.025, z(f + 1)]], radius: 0.006, thickness: 0.0 };
        let ra = all.step_frame(&pts, 1.0 / 24.0, &[], &[brush]);
        let rb = ad.step_frame(&pts, 1.0 / 24.0, &[], &[brush]);
        assert_eq!(ra.active_strands, 64);
        assert!(rb.active_strands <= 5, "{rb:?}");
        for x in &all.x {
            let c = brush.contact(*x, 1.0, 1.0 / 24.0, 1.0);
            assert!(c.is_none_or(|c| c.gap > -1e-9), "inside the brush at frame {f}");
        }
        assert_eq!(ra.failed_solves, 0);
        moved = worst(std::iter::once(moved).chain(all.x.iter().zip(&pts).map(|(a, b)| norm(sub(*a, *b)))));
    }
    // The brush moved the hair it passed (the carpet is dynamic, not just kinematic).
    assert!(moved > 1e-3, "{moved}");
}

#[test]
fn strands_are_simulated_only_inside_the_activation_window() {
    // 16 strands under gravity on a still target, window [0.25 s, 0.5 s] at 24 frames/s:
    // frames ending before 0.25 s leave the hair exactly on its target, frames inside simulate
    // every strand (it sags off the target), and after the window the strands return
    // analytically, on the target exactly once the return time has passed.
    let (rest, pts) = carpet_strands(4, 10);
    let act = ActivationParams { window: Some((0.25, 0.5)), return_time: 0.2, ..Default::default() };
    let mut sim = HairSim::new(simulated_setup(&rest, act), &pts);
    let dt = 1.0 / 24.0;
    let off = |sim: &HairSim| worst(sim.x.iter().zip(&pts).map(|(a, b)| norm(sub(*a, *b))));
    for f in 1..=24 {
        let r = sim.step_frame(&pts, dt, &[], &[]);
        let t = f as f64 * dt;
        if t < 0.25 - 1e-9 {
            assert_eq!((r.active_strands, r.returning_strands), (0, 0), "frame {f}");
            assert_eq!(sim.x, pts, "frame {f}: before the window the hair is its target");
        } else if t <= 0.5 + 1e-9 {
            assert_eq!(r.active_strands, 16, "frame {f}");
            if f > 6 {
                assert!(off(&sim) > 1e-7, "frame {f}: simulated hair sags");
            }
        } else {
            assert_eq!(r.active_strands, 0, "frame {f}");
            if t > 0.5 + 0.2 + dt + 1e-9 {
                assert_eq!(r.returning_strands, 0, "frame {f}");
                assert_eq!(sim.x, pts, "frame {f}: returned onto the target");
            }
        }
    }
}

#[test]
fn a_returning_strand_keeps_its_segment_lengths() {
    // Horizontal strands sag while a time window activates them, then return to their
    // (straight) targets along the analytic curve: each particle's offset fades on its own,
    // the segments in between keep their rest lengths.
    let (rest, pts) = {
        let mut pts = Vec::new();
        let mut off = vec![0u32];
        for s in 0..4 {
            for k in 0..8 {
                pts.push([0.01 * k as f64, 0.0, 0.02 * s as f64]);
            }
            off.push(pts.len() as u32);
        }
        // Heavy particles, so that the sag (m g / anchor stiffness) is millimetres.
        let m = vec![1e-3; pts.len()];
        (StrandRest::new(&off, &pts, &m), pts)
    };
    let act = ActivationParams { settle_time: 0.05, return_time: 0.3, window: Some((0.0, 0.2)), ..Default::default() };
    let mut sim = HairSim::new(simulated_setup(&rest, act), &pts);
    let mut returned = 0;
    for f in 0..20 {
        let r = sim.step_frame(&pts, 1.0 / 24.0, &[], &[]);
        returned = returned.max(r.returning_strands);
        let sagged = sim.x.iter().zip(&pts).map(|(a, b)| norm(sub(*a, *b))).fold(0.0, f64::max);
        for s in 0..4 {
            let (a, b) = (rest.offsets[s] as usize, rest.offsets[s + 1] as usize);
            for i in a + 1..b {
                let l = norm(sub(sim.x[i], sim.x[i - 1]));
                assert!((l - rest.edge_l0[i]).abs() <= 1e-12, "frame {f} particle {i}: {l} vs {}", rest.edge_l0[i]);
            }
        }
        assert!(f != 4 || sagged > 1e-3, "frame {f}: the active strands sag ({sagged} m)");
    }
    assert_eq!(returned, 4, "every strand returned");
    assert!(sim.x.iter().zip(&pts).all(|(a, b)| norm(sub(*a, *b)) < 1e-12), "back on the targets");
}
