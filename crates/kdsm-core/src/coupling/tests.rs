use super::cells::cell_drag;
use super::porosity::tet_porosity;
use super::sample::{sample_scalar, sample_vector};
use super::transfer::gather_at_vertices;
use super::wetness::*;
use crate::geometry::tet::{corners, signed_volume};
use crate::geometry::tet_locator::TetLocator;
use crate::water::forces::{apply_forces, Forcing};
use crate::water::grid::{FaceField, MacGrid};

/// A cube [0, s]³ split into five tets.
fn cube(s: f32) -> (Vec<[f32; 3]>, Vec<[u32; 4]>) {
    let v = (0..8).map(|i| [s * (i & 1) as f32, s * ((i >> 1) & 1) as f32, s * ((i >> 2) & 1) as f32]).collect();
    (v, vec![[0, 1, 2, 4], [1, 3, 2, 7], [1, 4, 5, 7], [2, 7, 6, 4], [1, 2, 4, 7]])
}

/// A tiny deterministic generator (xorshift) in [0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Random strands of 6 particles in [-0.1, 1.1]³ (some midpoints fall outside the cube).
fn strands(rng: &mut Rng, s: usize) -> (Vec<[f32; 3]>, Vec<u32>, Vec<f32>) {
    let mut p = Vec::new();
    let mut off = vec![0u32];
    let mut r = Vec::new();
    for _ in 0..s {
        let mut x = [rng.next() * 1.2 - 0.1, rng.next() * 1.2 - 0.1, rng.next() * 1.2 - 0.1];
        for _ in 0..6 {
            p.push([x[0] as f32, x[1] as f32, x[2] as f32]);
            r.push((1e-3 * (1.0 + rng.next())) as f32);
            for a in 0..3 {
                x[a] += 0.1 * (rng.next() - 0.5);
            }
        }
        off.push(p.len() as u32);
    }
    (p, off, r)
}

#[test]
fn porosity_integrates_to_the_total_hair_volume() {
    let (v, t) = cube(1.0);
    let loc = TetLocator::new(&v, &t);
    let mut rng = Rng(7);
    let (p, off, r) = strands(&mut rng, 200);
    let n = 3.0;
    let (por, vol) = tet_porosity(&v, &t, &loc, &p, &off, &r, n, &[]);
    // A hint (right or wrong) changes nothing but the search.
    let hint: Vec<u32> = (0..p.len()).map(|i| (i % t.len()) as u32).collect();
    let (por_hint, _) = tet_porosity(&v, &t, &loc, &p, &off, &r, n, &hint);
    for (a, b) in por.iter().zip(&por_hint) {
        assert!((a - b).abs() <= 1e-12 * a.abs().max(1e-30));
    }
    let mut expect = 0.0;
    for w in off.windows(2) {
        for i in w[0] as usize + 1..w[1] as usize {
            let d: f64 = (0..3).map(|a| ((p[i][a] - p[i - 1][a]) as f64).powi(2)).sum::<f64>().sqrt();
            let rr = 0.5 * (r[i] as f64 + r[i - 1] as f64);
            expect += n * d * std::f64::consts::PI * rr * rr;
        }
    }
    let total: f64 = por
        .iter()
        .zip(&t)
        .map(|(phi, tt)| {
            let c = corners(&v, *tt);
            phi * signed_volume(c[0], c[1], c[2], c[3]).abs()
        })
        .sum();
    assert!((total - expect).abs() <= 1e-12 * expect, "{total} vs {expect}");
    assert!((vol.iter().sum::<f64>() - expect).abs() <= 1e-12 * expect);
}

/// A 6³ grid over the cube with a random face velocity field.
fn random_field(g: &MacGrid, rng: &mut Rng) -> FaceField {
    let mut f = FaceField::zeros(g);
    for a in 0..3 {
        f.u[a].iter_mut().for_each(|x| *x = 2.0 * rng.next() - 1.0);
    }
    f
}

#[test]
fn drag_never_adds_kinetic_energy_and_shrinks_the_relative_velocity_monotonically() {
    let (v, t) = cube(1.0);
    let g = MacGrid::new([6, 6, 6], 1.0 / 6.0, [0.0; 3]);
    let mut rng = Rng(11);
    let por: Vec<f64> = (0..t.len()).map(|i| if i == 2 { 0.0 } else { 0.05 + 0.2 * rng.next() }).collect();
    for hair in [[0.0, 0.0, 0.0], [0.7, -0.3, 0.2]] {
        let nodes = vec![hair; v.len()];
        let drag = cell_drag(&g, &v, &t, &por, &nodes, 400.0);
        assert!(drag.cells > 0 && drag.cells < g.cell_count());
        let forcing = Forcing { acceleration: vec![], drag_k: drag.drag_k.clone(), drag_target: drag.drag_target.clone() };
        let mut u = random_field(&g, &mut rng);
        let rel = |u: &FaceField| -> Vec<f64> { (0..3).flat_map(|a| u.u[a].iter().map(move |x| (x - hair[a]).abs())).collect() };
        let ke = |u: &FaceField| -> f64 { (0..3).map(|a| u.u[a].iter().map(|x| x * x).sum::<f64>()).sum() };
        let mut prev_rel = rel(&u);
        let mut prev_ke = ke(&u);
        for _ in 0..10 {
            apply_forces(&g, &mut u, [0.0; 3], &forcing, 0.01);
            let r = rel(&u);
            assert!(r.iter().zip(&prev_rel).all(|(a, b)| a <= b), "relative velocity grew");
            assert!(r.iter().zip(&prev_rel).any(|(a, b)| a < b), "drag did nothing");
            if hair == [0.0; 3] {
                let e = ke(&u);
                assert!(e <= prev_ke, "kinetic energy grew: {e} > {prev_ke}");
                prev_ke = e;
            }
            prev_rel = r;
        }
    }
}

#[test]
fn cells_outside_the_kdsm_box_or_in_hairless_tets_get_no_drag() {
    let (mut v, t) = cube(0.5);
    v.iter_mut().for_each(|p| p[0] += 0.25);
    let g = MacGrid::new([8, 4, 4], 0.25, [0.0; 3]);
    let por = vec![0.1; t.len()];
    let nodes: Vec<[f64; 3]> = v.iter().map(|p| [p[0] as f64, 2.0 * p[1] as f64, 0.0]).collect();
    let d = cell_drag(&g, &v, &t, &por, &nodes, 10.0);
    for c in 0..g.cell_count() {
        let x = g.center(g.ijk(c));
        let inside = (0..3).all(|a| x[a] > v[0][a] as f64 && x[a] < v[7][a] as f64);
        assert_eq!(d.drag_k[c] > 0.0, inside, "cell {c} at {x:?}");
        if inside {
            // The node velocity is linear in position, so the interpolated target is exact.
            assert!((d.drag_target[c][0] - x[0]).abs() < 1e-6 && (d.drag_target[c][1] - 2.0 * x[1]).abs() < 1e-6);
            assert!((d.drag_k[c] - 1.0).abs() < 1e-12);
        }
    }
    let none = cell_drag(&g, &v, &t, &vec![0.0; t.len()], &nodes, 10.0);
    assert_eq!(none.cells, 0);
}

#[test]
fn absorption_follows_its_closed_form_whatever_the_steps() {
    let (a, total) = (3.0, 0.8);
    let mut w = 0.1;
    for _ in 0..16 {
        w = absorb(w, a, total / 16.0);
    }
    let exact = 1.0 - 0.9 * (-a * total).exp();
    assert!((w - exact).abs() < 1e-12);
}

/// RK4 integration of dw/dt = −drip (w − r)⁺ − dry w with tiny steps.
fn integrate(mut w: f64, p: &WetnessParams, t: f64) -> f64 {
    let f = |w: f64| -p.drip * (w - p.retention).max(0.0) - p.dry * w;
    let n = 200_000;
    let h = t / n as f64;
    for _ in 0..n {
        let k1 = f(w);
        let k2 = f(w + 0.5 * h * k1);
        let k3 = f(w + 0.5 * h * k2);
        let k4 = f(w + h * k3);
        w += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    w
}

#[test]
fn drip_and_dry_follow_their_ode_across_the_retention_level() {
    for p in [
        WetnessParams { absorption: 1.0, retention: 0.5, drip: 2.0, dry: 0.3, diffusion: 0.0 },
        WetnessParams { absorption: 1.0, retention: 0.4, drip: 1.0, dry: 0.0, diffusion: 0.0 },
        WetnessParams { absorption: 1.0, retention: 0.4, drip: 0.0, dry: 0.5, diffusion: 0.0 },
    ] {
        for (w0, t) in [(1.0, 0.1), (1.0, 3.0), (0.45, 1.0), (0.3, 2.0)] {
            let got = decay(w0, &p, t);
            let want = integrate(w0, &p, t);
            assert!((got - want).abs() < 1e-9, "{p:?} w0 {w0} t {t}: {got} vs {want}");
        }
    }
}

#[test]
fn spreading_keeps_each_strand_sum_and_the_unit_range() {
    let mut w = vec![1.0, 1.0, 0.0, 0.0, 0.3, 0.0];
    let len = vec![0.0, 0.01, 0.002, 0.01, 0.001, 0.01];
    let before: f64 = w.iter().sum();
    for _ in 0..400 {
        spread(&mut w, &len, 1e-3, 0.04);
        assert!(w.iter().all(|x| (0.0..=1.0).contains(x)));
    }
    assert!((w.iter().sum::<f64>() - before).abs() < 1e-12);
    // Enough steps even it out.
    assert!(w.iter().all(|x| (x - before / 6.0).abs() < 1e-3));
}

#[test]
fn look_is_dry_under_water_and_lags_out_of_it() {
    let mut look = vec![0.5, 0.5];
    step_look(&mut look, &[0.9, 0.9], &[-0.01, 0.01], &[2.0], 0.25);
    assert!((look[0] - 0.5 * (-0.5f64).exp()).abs() < 1e-12);
    assert!((look[1] - (0.9 - 0.4 * (-0.5f64).exp())).abs() < 1e-12);
}

#[test]
fn trilinear_sampling_is_exact_for_a_linear_field() {
    let g = MacGrid::new([5, 4, 3], 0.1, [-0.2, 0.0, 0.1]);
    let f = |x: [f64; 3]| 2.0 * x[0] - x[1] + 0.5 * x[2] + 0.3;
    let vals: Vec<f64> = g.centers().into_iter().map(f).collect();
    let vecs: Vec<[f64; 3]> = g.centers().into_iter().map(|x| [f(x), -f(x), 0.0]).collect();
    let pts = vec![[-0.1f32, 0.12, 0.2], [0.2, 0.31, 0.33], [0.05, 0.05, 0.15]];
    let s = sample_scalar(&g, &vals, &pts, f64::INFINITY);
    let sv = sample_vector(&g, &vecs, &pts);
    for (p, (a, b)) in pts.iter().zip(s.iter().zip(sv)) {
        let x = [p[0] as f64, p[1] as f64, p[2] as f64];
        assert!((a - f(x)).abs() < 1e-9 && (b[1] + f(x)).abs() < 1e-9);
    }
    assert_eq!(sample_scalar(&g, &vals, &[[5.0, 0.0, 0.0]], 7.0), vec![7.0]);
}

#[test]
fn gathered_weights_sum_to_the_particle_count() {
    let (v, t) = cube(1.0);
    let tet = vec![0u32, 1, 4, 4, 2];
    let bary = vec![[0.25f32, 0.25, 0.25], [0.1, 0.2, 0.3], [1.0, 0.0, 0.0], [0.0, 0.5, 0.5], [0.3, 0.3, 0.3]];
    let vals = vec![1.0, 2.0, 3.0, 4.0, 5.0];
    let (s, w) = gather_at_vertices(v.len(), &t, &tet, &bary, &vals);
    assert!((w.iter().sum::<f64>() - 5.0).abs() < 1e-6);
    assert!((s.iter().sum::<f64>() - 15.0).abs() < 1e-5);
}

mod strand_drag {
    use super::super::strand_drag::strand_water_drag;
    use crate::dynamics::activation::ActivationParams;
    use crate::dynamics::hair::{HairSetup, HairSim, StrandKind};
    use crate::dynamics::strand::{StrandRest, StrandStiffness};
    use crate::dynamics::substeps::SubstepParams;
    use crate::water::grid::MacGrid;

    /// A grid whose water fills y < 0.25 (φ = y − 0.25) and moves at u = (1 + x, 0.5, −z).
    fn pool() -> (MacGrid, Vec<f64>, Vec<[f64; 3]>) {
        let g = MacGrid::new([4, 6, 5], 0.1, [0.0, 0.0, 0.0]);
        let c = g.centers();
        (g, c.iter().map(|p| p[1] - 0.25).collect(), c.iter().map(|p| [1.0 + p[0], 0.5, -p[2]]).collect())
    }

    #[test]
    fn only_particles_under_water_get_the_rate_and_the_water_velocity_there() {
        let (g, phi, u) = pool();
        // Within the outer cell centres, so trilinear sampling is exact for the linear fields.
        let pts = [[0.12f32, 0.1, 0.2], [0.3, 0.2, 0.33], [0.2, 0.3, 0.2], [0.31, 0.52, 0.4], [2.0, 0.1, 0.2]];
        let d = strand_water_drag(&g, &phi, &u, &pts, 7.5);
        for (p, (rate, flow)) in pts.iter().zip(&d) {
            let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
            if y < 0.25 && x < 0.4 {
                assert_eq!(*rate, 7.5, "{p:?}");
                for (a, b) in flow.iter().zip([1.0 + x, 0.5, -z]) {
                    assert!((a - b).abs() < 1e-12, "{p:?}: {flow:?}");
                }
            } else {
                assert_eq!((*rate, *flow), (0.0, [0.0; 3]), "{p:?} is out of the water");
            }
        }
        assert!(strand_water_drag(&g, &phi, &u, &pts, 0.0).iter().all(|d| *d == (0.0, [0.0; 3])));
    }

    /// Strands of `n` particles 1 cm apart along x, roots at z = 0.02 s.
    fn setup(strands: usize, n: usize, k: StrandStiffness, gravity: f64) -> (HairSetup, Vec<[f64; 3]>) {
        let pts: Vec<[f64; 3]> = (0..strands * n).map(|i| [0.01 * (i % n) as f64, 0.0, 0.02 * (i / n) as f64]).collect();
        let off: Vec<u32> = (0..=strands).map(|s| (s * n) as u32).collect();
        let setup = HairSetup {
            rest: StrandRest::new(&off, &pts, &vec![1e-5; pts.len()]),
            kinds: vec![StrandKind::Simulated; strands],
            links: vec![[None, None]; strands],
            shape_preserving: k,
            simulated: k,
            gravity: [0.0, gravity, 0.0],
            activation: ActivationParams::default(),
            substeps: SubstepParams::default(),
            length_preservation: false,
        };
        (setup, pts)
    }

    #[test]
    fn a_free_particle_in_flowing_water_relaxes_to_its_velocity_as_backward_euler_of_exp() {
        // No springs, no gravity: only the drag acts, m dv/dt = rate m (u − v), so the velocity
        // relative to the water decays as e^{−rate t}; backward Euler takes (1 + rate h)^{−1}
        // a substep, exactly.
        let none = StrandStiffness { edge: 0.0, bend: 0.0, twist: 0.0, altitude: 0.0, anchor: 0.0, zeta: 1.0 };
        let (setup, pts) = setup(1, 3, none, 0.0);
        let mut sim = HairSim::new(setup, &pts);
        let (rate, u) = (3.0, [0.2, -0.1, 0.4]);
        let v0 = [[0.0; 3], [1.0, 0.5, 0.0], [-0.3, 0.0, 0.6]];
        sim.v.copy_from_slice(&v0);
        sim.drag = vec![(rate, u); 3];
        let dt = 1.0 / 24.0;
        let (mut t, mut discrete) = (0.0, 1.0);
        for _ in 0..24 {
            let r = sim.step_frame(&pts, dt, &[], &[]);
            let h = dt / r.substeps as f64;
            discrete /= (1.0 + rate * h).powi(r.substeps as i32);
            t += dt;
            for i in 1..3 {
                for a in 0..3 {
                    let rel = sim.v[i][a] - u[a];
                    let want = (v0[i][a] - u[a]) * discrete;
                    assert!((rel - want).abs() <= 1e-12, "particle {i} axis {a} t {t}: {rel} vs {want}");
                    // Against the exact law: backward Euler's error per unit time is O(rate² h).
                    let exact = (v0[i][a] - u[a]) * (-rate * t).exp();
                    assert!((rel - exact).abs() <= rate * rate * h * t * (v0[i][a] - u[a]).abs() + 1e-15, "{rel} vs {exact}");
                }
            }
        }
        assert!(discrete < 0.06, "the particles reached the water's velocity: {discrete}");
        assert_eq!(sim.v[0], [0.0; 3], "the root stays on its target");
    }

    #[test]
    fn a_zero_rate_is_exactly_the_simulation_without_drag() {
        let (setup, pts) = setup(3, 6, StrandStiffness::simulated(), -9.81);
        let mut plain = HairSim::new(setup.clone(), &pts);
        let mut zero = HairSim::new(setup.clone(), &pts);
        let mut wet = HairSim::new(setup, &pts);
        let p = pts.len();
        zero.drag = vec![(0.0, [1.0, 2.0, 3.0]); p];
        // Only the second strand is under water.
        wet.drag = (0..p).map(|i| if (6..12).contains(&i) { (20.0, [0.0; 3]) } else { (0.0, [0.0; 3]) }).collect();
        for f in 0..6 {
            let targets: Vec<[f64; 3]> = pts.iter().map(|q| [q[0], q[1] + 0.002 * f as f64, q[2]]).collect();
            plain.step_frame(&targets, 1.0 / 24.0, &[], &[]);
            zero.step_frame(&targets, 1.0 / 24.0, &[], &[]);
            wet.step_frame(&targets, 1.0 / 24.0, &[], &[]);
            assert_eq!(plain.x, zero.x, "frame {f}");
            assert_eq!(plain.v, zero.v, "frame {f}");
            assert_eq!(plain.x[..6], wet.x[..6], "frame {f}: a dry strand feels nothing");
            assert_eq!(plain.x[12..], wet.x[12..], "frame {f}: a dry strand feels nothing");
        }
        // The wet strand is held back in the still water: it sags less under gravity.
        let sag = |s: &HairSim| pts[6..12].iter().zip(&s.x[6..12]).map(|(a, b)| a[1] - b[1]).sum::<f64>();
        assert!(sag(&wet) < 0.9 * sag(&plain), "{} vs {}", sag(&wet), sag(&plain));
    }
}
