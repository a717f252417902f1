//! The multi-target search: checks of the problem, the attempts (damped
//! least-squares steps of [`super::step`], accepted when they lower the
//! merit `E + D`, the targets' weighted error energy plus the fixed frames'
//! drift energy) and the restarts.

use std::time::Instant;

use nalgebra::{DVector, Matrix3xX, Matrix6xX, Vector3};

use super::step::{self, Limit, System};
use super::{FixedFrame, MultiIkOptions, MultiIkResult, TargetError, TargetSpec, FIXED_TOLERANCE};
use crate::collision::CollisionData;
use crate::error::{Error, Result};
use crate::ik::limits::{bound, Q0_LIMIT_SLACK};
use crate::ik::options::IkOptions;
use crate::ik::result::IkStatus;
use crate::ik::target::check_target;
use crate::ik::task::{Evaluation, Task};
use crate::jacobian::Reference;
use crate::model::{FrameId, JointKind};
use crate::spatial::SE3;
use crate::{Data, Model};

/// Levenberg-Marquardt's `mu` after a rejected step, and its bounds.
const REJECT_FACTOR: f64 = 4.0;
const MU_MIN: f64 = 1e-8;
const MU_MAX: f64 = 1e12;
/// This many rejected steps in a row end an attempt as stalled.
const MAX_REJECTIONS: usize = 10;
/// An attempt stalls when its merit after an accepted step is above
/// `STALL_RATIO` times the merit `STALL_WINDOW` accepted steps earlier.
const STALL_WINDOW: usize = 10;
const STALL_RATIO: f64 = 0.9;
/// A drift (m or rad) above which its step is damped like the targets'.
const RESTORE_DAMPED: f64 = 1e-3;
/// The interrupt callback is asked every this many iterations.
const ASK_EVERY: usize = 8;

/// A checked problem.
pub(super) struct Problem<'a> {
    model: &'a Model,
    options: &'a MultiIkOptions,
    frames: Vec<FrameId>,
    tasks: Vec<Task>,
    fixed_frames: Vec<FrameId>,
    fixed_tasks: Vec<Task>,
    limits: Vec<Limit>,
    /// `(q index, lower, upper)` of a base translation with finite limits.
    clamps: Vec<(usize, f64, f64)>,
    /// `q` ranges of the base joints, kept at `q0`'s by the restarts.
    base: Vec<std::ops::Range<usize>>,
    /// The limits' entries (index into `limits`) of joints that move a fixed frame.
    holding: Vec<bool>,
    q0: Vec<f64>,
    /// The centre of mass at `q0` and the axes held ([`MultiIkOptions::hold_com`]).
    com0: Option<(Vector3<f64>, [bool; 3])>,
}

/// Where an evaluation stands.
#[derive(Clone)]
struct Point {
    q: Vec<f64>,
    evs: Vec<Evaluation>,
    fixed: Vec<Evaluation>,
    /// Targets' energy `E`.
    energy: f64,
    /// Fixed frames' drift energy `D`.
    drift_energy: f64,
    /// Largest drift (m or rad), the centre of mass's included.
    drift: f64,
    /// The held axes' drift of the centre of mass, `c0 - c` (zero elsewhere).
    com_error: Vector3<f64>,
    met: bool,
    /// Met with the fixed frames held, but a pair of the collision model is
    /// closer than `min_distance` (measured only at such points).
    collides: bool,
}

impl Point {
    fn merit(&self) -> f64 {
        self.energy + self.drift_energy
    }

    fn converged(&self) -> bool {
        self.met && self.drift <= FIXED_TOLERANCE && !self.collides
    }
}

struct Attempt {
    status: IkStatus,
    iterations: usize,
}

fn frame_name(model: &Model, frame: FrameId) -> Result<String> {
    Ok(model.frame(frame)?.name.clone())
}

fn task(pose: SE3, mask: [bool; 6], weight: f64, position: f64, rotation: f64) -> Task {
    let options = IkOptions {
        weights: mask.map(|b| if b { weight } else { 0.0 }),
        position_tolerance: position,
        rotation_tolerance: rotation,
        ..IkOptions::default()
    };
    Task::new(pose, &options)
}

impl<'a> Problem<'a> {
    pub fn new(
        model: &'a Model,
        targets: &[TargetSpec],
        fixed: &[FixedFrame],
        q0: Option<&[f64]>,
        options: &'a MultiIkOptions,
    ) -> Result<Self> {
        options.validate()?;
        if let Some(c) = &options.collision {
            c.check(model)?;
        }
        if targets.is_empty() {
            return Err(Error::invalid("targets", "none given; pass at least one target (a frame and its pose)"));
        }
        let mut seen: Vec<FrameId> = Vec::new();
        let mut tasks = Vec::with_capacity(targets.len());
        for t in targets {
            let name = frame_name(model, t.frame)?;
            if seen.contains(&t.frame) {
                return Err(Error::invalid("targets", format!("frame '{name}' is given twice; give each frame once")));
            }
            seen.push(t.frame);
            if t.mask.count() == 0 {
                return Err(Error::invalid(
                    "mask",
                    format!("the mask of target '{name}' selects nothing; select at least one component"),
                ));
            }
            if !(t.weight.is_finite() && t.weight > 0.0) {
                return Err(Error::invalid(
                    "weight",
                    format!("the weight of target '{name}' is {}; pass a finite weight > 0", t.weight),
                ));
            }
            let pose = check_target(&t.pose, &format!("target of frame '{name}'"))?;
            tasks.push(task(pose, t.mask.0, t.weight, options.position_tolerance, options.rotation_tolerance));
        }
        let mut fixed_frames = Vec::with_capacity(fixed.len());
        for f in fixed {
            let name = frame_name(model, f.frame)?;
            if seen.contains(&f.frame) {
                let role = if fixed_frames.contains(&f.frame) { "fixed twice" } else { "both a target and fixed" };
                return Err(Error::invalid(
                    "fixed",
                    format!("frame '{name}' is {role}; a frame is either moved to a target or held, once"),
                ));
            }
            if f.mask.count() == 0 {
                return Err(Error::invalid(
                    "mask",
                    format!("the mask of fixed frame '{name}' selects nothing; select at least one component"),
                ));
            }
            seen.push(f.frame);
            fixed_frames.push(f.frame);
        }
        let q0 = check_start(model, q0)?;
        let mut data = model.data();
        model.forward_kinematics(&mut data, &q0)?;
        let fixed_tasks = fixed
            .iter()
            .map(|f| {
                let pose = model.frame_pose_unchecked(&data, f.frame);
                task(pose, f.mask.0, 1.0, FIXED_TOLERANCE, FIXED_TOLERANCE)
            })
            .collect();
        let (mut limits, mut clamps, mut base) = (Vec::new(), Vec::new(), Vec::new());
        let mut support = vec![false; model.joints().len()];
        for f in &fixed_frames {
            for &j in model.frame_support(*f) {
                support[j] = true;
            }
        }
        let mut holding = Vec::new();
        for (j, joint) in model.joints().iter().enumerate() {
            let (Some(qi), Some(vi)) = (model.idx_q(j), model.idx_v(j)) else { continue };
            if joint.mimic.is_some() {
                continue;
            }
            match joint.kind {
                JointKind::FreeFlyer | JointKind::Planar => {
                    let n = if matches!(joint.kind, JointKind::FreeFlyer) { 3 } else { 2 };
                    if joint.lower.is_finite() || joint.upper.is_finite() {
                        clamps.extend((qi..qi + n).map(|i| (i, joint.lower, joint.upper)));
                    }
                    if model.parents()[j].is_none() {
                        base.push(qi..qi + joint.kind.nq());
                    }
                }
                JointKind::Spherical => {}
                _ => {
                    limits.push(Limit { v: vi, q: qi, bound: bound(joint) });
                    holding.push(support[j]);
                }
            }
        }
        let com0 = match options.hold_com {
            Some(mask) => Some((model.com(&mut data, &q0)?, mask)),
            None => None,
        };
        Ok(Self {
            com0,
            model,
            options,
            frames: targets.iter().map(|t| t.frame).collect(),
            tasks,
            fixed_frames,
            fixed_tasks,
            limits,
            clamps,
            base,
            holding,
            q0,
        })
    }

    /// FK at `q` into `data` and the errors there.
    fn evaluate(&self, data: &mut Data, q: &[f64]) -> Result<Point> {
        self.model.forward_kinematics(data, q)?;
        let evs: Vec<Evaluation> = self
            .frames
            .iter()
            .zip(&self.tasks)
            .map(|(f, t)| t.evaluate(&self.model.frame_pose_unchecked(data, *f)))
            .collect();
        let fixed: Vec<Evaluation> = self
            .fixed_frames
            .iter()
            .zip(&self.fixed_tasks)
            .map(|(f, t)| t.evaluate(&self.model.frame_pose_unchecked(data, *f)))
            .collect();
        let met = evs.iter().zip(&self.tasks).all(|(e, t)| t.converged(e));
        let mut com_error = Vector3::zeros();
        if let Some((c0, mask)) = &self.com0 {
            let c = self.model.com(data, q)?;
            for (i, &held) in mask.iter().enumerate() {
                com_error[i] = if held { c0[i] - c[i] } else { 0.0 };
            }
        }
        Ok(Point {
            q: q.to_vec(),
            energy: evs.iter().map(|e| e.energy).sum(),
            drift_energy: fixed.iter().map(|e| e.energy).sum::<f64>() + 0.5 * com_error.norm_squared(),
            drift: fixed.iter().fold(com_error.amax(), |m, e| m.max(e.position_error).max(e.rotation_error)),
            com_error,
            evs,
            fixed,
            met,
            collides: false,
        })
    }

    /// [`Problem::evaluate`], and where the targets are met with the fixed
    /// frames held, the collision model's pairs (`data` holds the poses).
    fn evaluate_clear(&self, data: &mut Data, cdata: &mut Option<CollisionData>, q: &[f64]) -> Result<Point> {
        let mut p = self.evaluate(data, q)?;
        if let (Some(c), Some(cd)) = (&self.options.collision, cdata.as_mut()) {
            if p.met && p.drift <= FIXED_TOLERANCE {
                c.model.compute(self.model, data, cd, c.min_distance)?;
                p.collides = cd.min_distance() < c.min_distance;
            }
        }
        Ok(p)
    }

    /// Rows of the fixed part: six per fixed frame, three for a held centre of mass.
    fn fixed_rows(&self) -> usize {
        6 * self.fixed_frames.len() + if self.com0.is_some() { 3 } else { 0 }
    }

    /// The linearised system at `p`, whose FK is in `data`.
    fn linearise(&self, data: &mut Data, p: &Point, sys: &mut System, jac: &mut Matrix6xX<f64>) -> Result<()> {
        let parts = [
            (&self.frames, &self.tasks, &p.evs, &mut sys.jt, &mut sys.et),
            (&self.fixed_frames, &self.fixed_tasks, &p.fixed, &mut sys.jf, &mut sys.ef),
        ];
        for (frames, tasks, evs, j_out, e_out) in parts {
            for (i, ((f, t), ev)) in frames.iter().zip(tasks.iter()).zip(evs.iter()).enumerate() {
                let j = self.model.frame_jacobian_after_fk(data, *f, Reference::World)?;
                t.scale_jacobian(j, ev, jac);
                j_out.view_mut((6 * i, 0), (6, jac.ncols())).copy_from(&*jac);
                e_out.rows_mut(6 * i, 6).copy_from(&ev.e);
            }
        }
        if let Some((_, mask)) = &self.com0 {
            // the last three rows of the fixed part: the held axes of J_c
            let mut jc = Matrix3xX::zeros(self.model.nv());
            self.model.com_jacobian(data, &p.q, &mut jc)?;
            let r0 = 6 * self.fixed_frames.len();
            for (i, &held) in mask.iter().enumerate() {
                let mut row = sys.jf.row_mut(r0 + i);
                if held {
                    row.copy_from(&jc.row(i));
                } else {
                    row.fill(0.0);
                }
                sys.ef[r0 + i] = p.com_error[i];
            }
        }
        Ok(())
    }

    /// The linearised system at `q` and its stacked error (targets, then fixed frames).
    #[cfg(test)]
    pub fn system_at(&self, q: &[f64]) -> Result<(System, DVector<f64>)> {
        let mut data = self.model.data();
        let p = self.evaluate(&mut data, q)?;
        let mut sys = System::new(self.tasks.len(), self.fixed_rows(), self.model.nv());
        self.linearise(&mut data, &p, &mut sys, &mut Matrix6xX::zeros(self.model.nv()))?;
        let e = DVector::from_iterator(sys.et.len() + sys.ef.len(), sys.et.iter().chain(sys.ef.iter()).copied());
        Ok((sys, e))
    }

    /// `integrate(q, dv)`, projected into the limits, into `out`.
    fn advance(&self, q: &[f64], dv: &DVector<f64>, out: &mut [f64]) -> Result<()> {
        self.model.integrate_into(q, dv.as_slice(), out)?;
        for l in &self.limits {
            out[l.q] = l.bound.project(out[l.q]);
        }
        for &(i, lo, hi) in &self.clamps {
            out[i] = out[i].clamp(lo, hi);
        }
        Ok(())
    }

    pub fn solve(&self, interrupted: &dyn Fn() -> bool) -> Result<MultiIkResult> {
        let started = Instant::now();
        let mut data = self.model.data();
        let mut cdata = self.options.collision.as_ref().map(|c| c.model.data(self.model));
        let mut best = self.evaluate_clear(&mut data, &mut cdata, &self.q0)?;
        let (mut iterations, mut restarts) = (0, 0);
        let mut status;
        let mut start = self.q0.clone();
        loop {
            let a = self.attempt(&mut data, &mut cdata, &start, &mut best, started, interrupted)?;
            iterations += a.iterations;
            status = a.status;
            let out_of_time = self.options.max_time.is_some_and(|t| started.elapsed() >= t);
            if status == IkStatus::Converged || restarts >= self.options.max_restarts || out_of_time {
                if out_of_time && status != IkStatus::Converged {
                    status = IkStatus::Timeout;
                }
                break;
            }
            if interrupted() {
                return Err(Error::Interrupted);
            }
            restarts += 1;
            start = self.restart(restarts)?;
        }
        let p = self.evaluate_clear(&mut data, &mut cdata, &best.q)?;
        if p.converged() {
            status = IkStatus::Converged;
        } else if p.collides {
            status = IkStatus::Collision;
        }
        let targets = self
            .frames
            .iter()
            .zip(&self.tasks)
            .zip(&p.evs)
            .map(|((f, t), e)| TargetError {
                frame: *f,
                position_error: e.position_error,
                rotation_error: e.rotation_error,
                met: t.converged(e),
            })
            .collect();
        Ok(MultiIkResult {
            success: status == IkStatus::Converged,
            status,
            targets,
            fixed_drift: p.fixed.iter().map(|e| e.position_error.max(e.rotation_error)).collect(),
            com_drift: self.com0.map(|_| p.com_error.amax()),
            q: p.q,
            iterations,
            restarts,
            elapsed: started.elapsed(),
        })
    }

    /// The start of restart `k` (from 1): a random configuration, the base
    /// kept at `q0`'s, the joints that move a fixed frame drawn a fraction
    /// `k / 4` (at most 1) of the way from `q0`'s towards it.
    fn restart(&self, k: usize) -> Result<Vec<f64>> {
        let seed = self.options.seed.wrapping_add(0x9E37_79B9_7F4A_7C15_u64.wrapping_mul(k as u64));
        let mut q = self.model.random_configurations(1, seed)?;
        for r in &self.base {
            q[r.clone()].copy_from_slice(&self.q0[r.clone()]);
        }
        let spread = (0.25 * k as f64).min(1.0);
        for (l, &holds) in self.limits.iter().zip(&self.holding) {
            let v = if holds {
                let from = self.q0[l.q];
                from + spread * l.bound.difference(from, q[l.q])
            } else {
                q[l.q]
            };
            q[l.q] = l.bound.project(v);
        }
        Ok(q)
    }

    fn attempt(
        &self,
        data: &mut Data,
        cdata: &mut Option<CollisionData>,
        start: &[f64],
        best: &mut Point,
        started: Instant,
        interrupted: &dyn Fn() -> bool,
    ) -> Result<Attempt> {
        let (nv, o) = (self.model.nv(), self.options);
        let mut sys = System::new(self.tasks.len(), self.fixed_rows(), nv);
        let mut jac = Matrix6xX::zeros(nv);
        let mut dv = DVector::zeros(nv);
        let mut held = vec![None; nv];
        let mut q_new = vec![0.0; self.model.nq()];
        let mut p = self.evaluate_clear(data, cdata, start)?;
        self.linearise(data, &p, &mut sys, &mut jac)?;
        let mut mu = o.damping;
        let (mut rejections, mut iterations) = (0, 0);
        let mut history: Vec<f64> = vec![p.merit()];
        let end = |status, iterations| Ok(Attempt { status, iterations });
        loop {
            consider(best, &p);
            if p.converged() {
                return end(IkStatus::Converged, iterations);
            }
            if iterations >= o.max_iterations {
                return end(IkStatus::MaxIterations, iterations);
            }
            if o.max_time.is_some_and(|t| started.elapsed() >= t) {
                return end(IkStatus::Timeout, iterations);
            }
            if iterations % ASK_EVERY == ASK_EVERY - 1 && interrupted() {
                return Err(Error::Interrupted);
            }
            let lambda = mu * p.energy + o.damping_bias;
            let lambda_f = if p.drift > RESTORE_DAMPED { lambda } else { 0.0 };
            step::step(&sys, lambda, lambda_f, &self.limits, &p.q, &mut held, &mut dv);
            let norm = dv.norm();
            if !norm.is_finite() {
                return end(IkStatus::Stalled, iterations);
            }
            if norm > o.max_step {
                dv *= o.max_step / norm;
            }
            if norm < o.step_tolerance {
                return end(IkStatus::Stalled, iterations);
            }
            iterations += 1;
            self.advance(&p.q, &dv, &mut q_new)?;
            let trial = self.evaluate_clear(data, cdata, &q_new)?;
            let restoring = trial.met && trial.drift < p.drift;
            if trial.merit() < p.merit() || restoring {
                p = trial;
                self.linearise(data, &p, &mut sys, &mut jac)?;
                mu = mu.max(MU_MIN);
                rejections = 0;
                history.push(p.merit());
                if history.len() > STALL_WINDOW {
                    let old = history[history.len() - 1 - STALL_WINDOW];
                    if p.merit() > STALL_RATIO * old && !p.met {
                        consider(best, &p);
                        return end(IkStatus::Stalled, iterations);
                    }
                }
            } else {
                mu = (mu * REJECT_FACTOR).min(MU_MAX);
                rejections += 1;
                if rejections >= MAX_REJECTIONS {
                    return end(IkStatus::Stalled, iterations);
                }
            }
        }
    }
}

/// Keeps `p` as the best when its fixed frames are held and its targets'
/// energy is lower (a converged point always wins).
fn consider(best: &mut Point, p: &Point) {
    if p.drift > FIXED_TOLERANCE {
        return;
    }
    let better = if p.converged() != best.converged() { p.converged() } else { p.energy < best.energy };
    if better {
        *best = p.clone();
    }
}

/// The checked start: `q0` (finite, unit quaternions, the one-value joints
/// within their limits up to [`Q0_LIMIT_SLACK`], then projected), or the
/// neutral configuration.
fn check_start(model: &Model, q0: Option<&[f64]>) -> Result<Vec<f64>> {
    let mut q = match q0 {
        Some(q) => {
            model.check_configuration(q)?;
            q.to_vec()
        }
        None => model.neutral(),
    };
    for (j, joint) in model.joints().iter().enumerate() {
        let Some(qi) = model.idx_q(j) else { continue };
        if joint.mimic.is_some() || !joint.kind.is_one_value() {
            continue;
        }
        let b = bound(joint);
        let v = q[qi];
        let excess = if b.wraps { 0.0 } else { (b.lower - v).max(v - b.upper) };
        if excess > Q0_LIMIT_SLACK {
            return Err(Error::invalid(
                "q0",
                format!(
                    "joint '{}' (q[{qi}]) is {v}, outside its limits [{}, {}] by {excess:.3e}; give a start within \
                     the limits (up to {Q0_LIMIT_SLACK:e} outside is clamped)",
                    joint.name, b.lower, b.upper
                ),
            ));
        }
        q[qi] = b.project(v);
    }
    Ok(q)
}
