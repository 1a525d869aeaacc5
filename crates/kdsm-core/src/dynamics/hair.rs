//! The individual-hair simulation: strands of three kinds (hardbound: on the mesh exactly;
//! shape preserving: stiffer guides; simulated), each particle anchored to its kinematic
//! target by a zero-length spring, soft constraints from simulated hairs to a guide hair
//! (hardbound or shape preserving) and clumping springs toward cluster-centre hairs,
//! collisions, adaptive activation with analytic return. Sequential in time: each frame
//! starts from the previous frame's state.
//!
//! Per substep: inactive strands are placed analytically; then shape preserving strands and
//! then simulated strands are solved, each group in parallel over strands (one banded
//! solve per strand), so a link always reads a partner already at the end of the substep.
use rayon::prelude::*;

use super::activation::{return_offset, select_active, ActivationParams, StrandMode};
use super::collision::{resolve, resolve_on_sphere, Collider};
use super::integrator::StepParticle;
use super::springs::{critical_damping, stiffness_per_length};
use super::strand::{step_strand, StrandRest, StrandStiffness, StrandWorkspace};
use super::substeps::{substep_count, SubstepParams};
use super::vec3::*;

mod state;
pub use state::HairState;

/// Kind of a strand.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StrandKind {
    /// Follows its target exactly (never simulated).
    Hardbound,
    /// Simulated with the shape preserving stiffnesses; solved before simulated strands.
    ShapePreserving,
    /// Simulated with the individual-hair stiffnesses.
    Simulated,
}

/// A spring from every particle of a strand to the matching particle of another strand.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Link {
    /// The partner strand (hardbound or shape preserving).
    pub other: u32,
    /// Stiffness, N (per the particle's reference length, as the anchors).
    pub k: f64,
    /// Soft constraint (keep the rest offset between the two targets) when true; clumping
    /// attraction (pull onto the partner, stiffness ramped from 0 at the root to k at the
    /// tip) when false.
    pub keep_offset: bool,
}

/// Everything constant over a hair simulation.
#[derive(Clone, Debug)]
pub struct HairSetup {
    /// Rest data of all strands.
    pub rest: StrandRest,
    /// Kind of each strand, #S.
    pub kinds: Vec<StrandKind>,
    /// Up to two links per strand (soft constraint, clump), #S.
    pub links: Vec<[Option<Link>; 2]>,
    /// Stiffnesses of shape preserving strands.
    pub shape_preserving: StrandStiffness,
    /// Stiffnesses of simulated strands.
    pub simulated: StrandStiffness,
    /// Gravity, m/s².
    pub gravity: V3,
    /// Activation.
    pub activation: ActivationParams,
    /// Substep choice.
    pub substeps: SubstepParams,
    /// Restore rest segment lengths root to tip after each substep (strain limiting).
    pub length_preservation: bool,
}

/// What a frame did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HairFrameReport {
    /// Strands simulated this frame.
    pub active_strands: usize,
    /// Strands returning analytically.
    pub returning_strands: usize,
    /// Substeps taken.
    pub substeps: usize,
    /// Deepest particle penetration found (before its correction), m.
    pub max_penetration: f64,
    /// Strands whose system was not positive definite (left unchanged; should be 0).
    pub failed_solves: usize,
}

/// The simulation state.
#[derive(Clone, Debug)]
pub struct HairSim {
    /// The setup.
    pub setup: HairSetup,
    /// Positions, m, #P.
    pub x: Vec<V3>,
    /// Velocities, m/s, #P.
    pub v: Vec<V3>,
    /// Mode of each strand, #S.
    pub modes: Vec<StrandMode>,
    /// Offset and relative velocity of returning particles at the switch, #P.
    ret: Vec<(V3, V3)>,
    /// Targets at the end of the last frame, #P.
    targets: Vec<V3>,
    /// Target velocity of the last frame, #P.
    target_velocity: Vec<V3>,
    /// Simulated time, s.
    pub time: f64,
    /// Strands whose trigger fires from outside on the next frames (e.g. touching water),
    /// #S or empty (none).
    pub triggered: Vec<bool>,
    /// External-force hook: per particle a drag rate (1/s) toward a flow velocity (m/s), the
    /// force `rate · mass · (flow − v)` implicit in each substep (e.g. the water's, set by the
    /// coupling before each frame), #P or empty (none). An input of the next frame, not state.
    pub drag: Vec<(f64, V3)>,
}

impl HairSim {
    /// A simulation at rest on `targets` (#P by 3, m).
    pub fn new(setup: HairSetup, targets: &[V3]) -> HairSim {
        let p = targets.len();
        let s = setup.rest.strand_count();
        // With a window a strand starts on its target and wakes when the window opens.
        let awake = setup.activation.always_active && setup.activation.window.is_none();
        let modes = vec![if awake { StrandMode::Active { quiet: 0.0 } } else { StrandMode::Kinematic }; s];
        let mut modes = modes;
        for (m, k) in modes.iter_mut().zip(&setup.kinds) {
            if *k == StrandKind::Hardbound {
                *m = StrandMode::Kinematic;
            }
        }
        HairSim { setup, x: targets.to_vec(), v: vec![[0.0; 3]; p], modes, ret: vec![([0.0; 3], [0.0; 3]); p], targets: targets.to_vec(), target_velocity: vec![[0.0; 3]; p], time: 0.0, triggered: Vec::new(), drag: Vec::new() }
    }

    fn range(&self, s: usize) -> (usize, usize) {
        (self.setup.rest.offsets[s] as usize, self.setup.rest.offsets[s + 1] as usize)
    }

    /// Advances one frame of `frame_dt` s to the new `targets` (#P by 3, m: the kinematic
    /// hair of the frame, roots on the body). `colliders` push hair out; `trigger_colliders`
    /// (also collided with) activate the strands they touch.
    pub fn step_frame(&mut self, targets: &[V3], frame_dt: f64, colliders: &[Collider], trigger_colliders: &[Collider]) -> HairFrameReport {
        let st = &self.setup;
        let ns = st.rest.strand_count();
        let prev = std::mem::take(&mut self.targets);
        let vt: Vec<V3> = targets.par_iter().zip(prev.par_iter()).map(|(a, b)| scale(sub(*a, *b), 1.0 / frame_dt)).collect();
        // 1. Triggers (none outside the activation window: no strand is simulated there).
        let act = st.activation;
        let trig = act.triggers;
        let open = act.window_open(self.time + frame_dt);
        let eval: Vec<(bool, f64)> = (0..ns)
            .into_par_iter()
            .map(|s| {
                if !open || act.always_active || st.kinds[s] == StrandKind::Hardbound {
                    return (false, 0.0);
                }
                let (a, b) = self.range(s);
                let mut fired = self.triggered.get(s).copied().unwrap_or(false);
                let mut score = f64::INFINITY;
                if let Some(margin) = trig.contact_margin {
                    for i in a..b {
                        for c in trigger_colliders {
                            for p in [self.x[i], targets[i]] {
                                if let Some(k) = c.contact(p, 1.0, frame_dt, margin) {
                                    fired = true;
                                    score = score.min(k.gap);
                                }
                            }
                        }
                    }
                }
                if let Some((lo, hi)) = trig.region {
                    if (a..b).any(|i| (0..3).all(|k| targets[i][k] >= lo[k] && targets[i][k] <= hi[k])) {
                        fired = true;
                    }
                }
                if let (Some(d), StrandMode::Active { .. }) = (trig.deviation, self.modes[s]) {
                    if (a..b).any(|i| norm(sub(self.x[i], prev[i])) > d) {
                        fired = true;
                    }
                }
                (fired, score)
            })
            .collect();
        let fired: Vec<bool> = eval.iter().map(|e| e.0).collect();
        let score: Vec<f64> = eval.iter().map(|e| e.1).collect();
        let mut selected = select_active(&self.modes, &fired, &score, &act);
        for s in 0..ns {
            if !open || st.kinds[s] == StrandKind::Hardbound {
                selected[s] = false;
            }
        }
        // 2. Mode switches.
        for s in 0..ns {
            let (a, b) = self.range(s);
            let was_active = matches!(self.modes[s], StrandMode::Active { .. });
            if selected[s] {
                let quiet = match self.modes[s] {
                    StrandMode::Active { quiet } if !fired[s] => quiet + frame_dt,
                    _ => 0.0,
                };
                self.modes[s] = StrandMode::Active { quiet };
            } else if was_active {
                self.modes[s] = StrandMode::Returning { since: 0.0 };
                for i in a..b {
                    self.ret[i] = (sub(self.x[i], prev[i]), sub(self.v[i], self.target_velocity[i]));
                }
            }
        }
        // 3. Substeps from the active strands' target motion and strain rate.
        let (motion, strain, lmin) = (0..ns)
            .into_par_iter()
            .filter(|&s| selected[s])
            .map(|s| {
                let (a, b) = self.range(s);
                let mut m: f64 = 0.0;
                let mut r: f64 = 0.0;
                let mut l = f64::INFINITY;
                for i in a..b {
                    m = m.max(norm(sub(targets[i], prev[i])));
                    let la = st.rest.anchor_length[i];
                    r = r.max(norm(sub(self.v[i], vt[i])) / la);
                    l = l.min(la);
                }
                (m, r, l)
            })
            .reduce(|| (0.0, 0.0, f64::INFINITY), |x, y| (x.0.max(y.0), x.1.max(y.1), x.2.min(y.2)));
        let n_sub = if lmin.is_finite() { substep_count(motion, strain, lmin, frame_dt, &st.substeps) } else { 1 };
        let h = frame_dt / n_sub as f64;
        let mut report = HairFrameReport { substeps: n_sub, ..Default::default() };
        let all_colliders: Vec<Collider> = colliders.iter().chain(trigger_colliders.iter()).copied().collect();
        for j in 0..n_sub {
            let tau = (j + 1) as f64 / n_sub as f64;
            let t1: Vec<V3> = prev.par_iter().zip(targets.par_iter()).map(|(p, q)| axpy(*p, tau, sub(*q, *p))).collect();
            // Inactive strands: on the target or on the return curve.
            let modes = &mut self.modes;
            let offsets = &st.rest.offsets;
            let ret = &self.ret;
            let xs = split_by_strands(&mut self.x, offsets);
            let vs = split_by_strands(&mut self.v, offsets);
            xs.into_par_iter().zip(vs).zip(modes.par_iter_mut()).enumerate().for_each(|(s, ((xs, vs), mode))| {
                let a = offsets[s] as usize;
                match *mode {
                    StrandMode::Active { .. } => {}
                    StrandMode::Kinematic => {
                        for (k, (x, v)) in xs.iter_mut().zip(vs.iter_mut()).enumerate() {
                            *x = t1[a + k];
                            *v = vt[a + k];
                        }
                    }
                    StrandMode::Returning { since } => {
                        let since = since + h;
                        for (k, (x, v)) in xs.iter_mut().zip(vs.iter_mut()).enumerate() {
                            let (o, u) = ret[a + k];
                            let (ho, hv) = return_offset(o, u, since, act.return_time);
                            *x = add(t1[a + k], ho);
                            *v = add(vt[a + k], hv);
                        }
                        // Each particle's offset fades on its own, which would stretch the
                        // segments in between: the curve gives the directions, the rest
                        // lengths the distances, root to tip. (At both ends of the return the
                        // strand has its lengths already; at the end it is its target exactly.)
                        if st.length_preservation && since < act.return_time {
                            for k in 1..xs.len() {
                                let d = sub(xs[k], xs[k - 1]);
                                let dl = norm(d);
                                if dl > 1e-15 {
                                    xs[k] = axpy(xs[k - 1], st.rest.edge_l0[a + k] / dl, d);
                                }
                            }
                        }
                        *mode = if since >= act.return_time { StrandMode::Kinematic } else { StrandMode::Returning { since } };
                    }
                }
            });
            for group in [StrandKind::ShapePreserving, StrandKind::Simulated] {
                let k = if group == StrandKind::ShapePreserving { st.shape_preserving } else { st.simulated };
                let solved: Vec<(usize, Vec<V3>, Vec<V3>, f64, bool)> = (0..ns)
                    .into_par_iter()
                    .filter(|&s| selected[s] && st.kinds[s] == group)
                    .map_init(StrandWorkspace::default, |ws, s| {
                        let (a, b) = self.range(s);
                        let mut x: Vec<V3> = self.x[a..b].to_vec();
                        let mut v: Vec<V3> = self.v[a..b].to_vec();
                        let parts = self.particles(s, a, b, &t1, &vt, &k);
                        let ok = step_strand(&st.rest, a, b, &mut x, &mut v, &parts, &k, st.gravity, h, ws);
                        let mut depth: f64 = 0.0;
                        if ok && st.length_preservation {
                            // Root to tip, each particle put back at its rest distance from the
                            // final previous one and then pushed out over that sphere, so the
                            // collisions keep the lengths too.
                            for i in 1..b - a {
                                let l = st.rest.edge_l0[a + i];
                                let d = sub(x[i], x[i - 1]);
                                let dl = norm(d);
                                if dl > 1e-15 {
                                    let y = axpy(x[i - 1], l / dl, d);
                                    v[i] = axpy(v[i], 1.0 / h, sub(y, x[i]));
                                    x[i] = y;
                                }
                                let (prev, rest) = x.split_at_mut(i);
                                depth = depth.max(resolve_on_sphere(&all_colliders, prev[i - 1], l, &mut rest[0], &mut v[i], vt[a + i], tau, frame_dt));
                            }
                        } else {
                            for i in 1..b - a {
                                depth = depth.max(resolve(&all_colliders, &mut x[i], &mut v[i], vt[a + i], tau, frame_dt));
                            }
                        }
                        (s, x, v, depth, ok)
                    })
                    .collect();
                for (s, x, v, depth, ok) in solved {
                    let (a, b) = self.range(s);
                    self.x[a..b].copy_from_slice(&x);
                    self.v[a..b].copy_from_slice(&v);
                    report.max_penetration = report.max_penetration.max(depth);
                    if !ok {
                        report.failed_solves += 1;
                    }
                }
            }
        }
        report.active_strands = selected.iter().filter(|s| **s).count();
        report.returning_strands = self.modes.iter().filter(|m| matches!(m, StrandMode::Returning { .. })).count();
        self.targets = targets.to_vec();
        self.target_velocity = vt;
        self.time += frame_dt;
        report
    }

    /// The per-particle forces of strand `s` (particles a..b) at the end of a substep.
    fn particles(&self, s: usize, a: usize, b: usize, t1: &[V3], vt: &[V3], k: &StrandStiffness) -> Vec<StepParticle> {
        let st = &self.setup;
        let n = b - a;
        (0..n)
            .map(|i| {
                let g = a + i;
                let m = st.rest.mass[g];
                let mut p = StepParticle::free(m);
                if i == 0 {
                    p.prescribed = Some(t1[g]);
                    return p;
                }
                if let Some(&(rate, flow)) = self.drag.get(g) {
                    if rate > 0.0 {
                        p.drag = rate * m;
                        p.flow_velocity = flow;
                    }
                }
                let l = st.rest.anchor_length[g];
                let ks = stiffness_per_length(k.anchor, l);
                p.add_anchor(ks, critical_damping(ks, m, k.zeta), t1[g], vt[g]);
                for link in st.links[s].iter().flatten() {
                    let o = link.other as usize;
                    let (oa, ob) = self.range(o);
                    if ob <= oa {
                        continue;
                    }
                    let j = oa + i.min(ob - oa - 1);
                    let ramp = if link.keep_offset { 1.0 } else { i as f64 / (n - 1).max(1) as f64 };
                    let ks = stiffness_per_length(link.k, l) * ramp;
                    if ks <= 0.0 {
                        continue;
                    }
                    let target = if link.keep_offset { add(self.x[j], sub(t1[g], t1[j])) } else { self.x[j] };
                    p.add_anchor(ks, critical_damping(ks, m, k.zeta), target, self.v[j]);
                }
                p
            })
            .collect()
    }

    /// Positions as f32, #P by 3.
    pub fn positions_f32(&self) -> Vec<[f32; 3]> {
        self.x.par_iter().map(|p| to_f32(*p)).collect()
    }
}

/// Splits `x` into one mutable slice per strand.
fn split_by_strands<'a>(x: &'a mut [V3], offsets: &[u32]) -> Vec<&'a mut [V3]> {
    let mut out = Vec::with_capacity(offsets.len().saturating_sub(1));
    let mut rest = x;
    for s in 0..offsets.len().saturating_sub(1) {
        let (h, t) = rest.split_at_mut((offsets[s + 1] - offsets[s]) as usize);
        out.push(h);
        rest = t;
    }
    out
}
