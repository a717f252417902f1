//! The hard limits of the QP controller, turned into bounds on `q_dot` for
//! one step of `dt`: joint positions, joint speeds and joint accelerations
//! (from the previous step's rates). The collision limits are rows of their
//! own.
//!
//! What the bounds keep, for `q_next = q + dt q_dot` (floating point
//! included: the limits are kept a relative `1e-12` inside):
//!
//! - a joint within its position limits stays within them; a joint outside
//!   moves back at its speed limit (or straight to the limit, when that is
//!   closer than one step at that speed), whatever the tasks ask, so it is
//!   inside within `distance / v_max + dt`;
//! - with an acceleration limit `a`, a joint never moves faster toward a
//!   limit than it can still stop before it: `dt |q_dot| + q_dot^2 / (2 a)
//!   <= distance` (the braking bound, [`braking_rate`]). The bound is
//!   viable: braking at `a` keeps it true at the next step, so position,
//!   speed and acceleration limits can all be kept from then on;
//! - the position limit's `gain` (the fraction of the remaining distance a
//!   step may cover) slows a joint before its limit; it gives way to the
//!   acceleration limit where the two conflict (the braking bound still
//!   holds). The acceleration limit gives way only where the joint already
//!   moves faster than it can stop (a start outside the limits, or previous
//!   rates that broke the braking bound): the joint then brakes as hard as
//!   the position and speed limits require, and the step is reported.

use super::controller::{check_rate_limits, check_velocity_limits};
use super::result::{ActiveConstraint, ConstraintKind};
use crate::error::{readable, Error, Result};
use crate::Model;

/// One hard limit of a [`QpController`](super::QpController).
#[derive(Debug, Clone, PartialEq)]
pub enum QpLimit {
    /// `gain (lower - q) / dt <= q_dot <= gain (upper - q) / dt`: with
    /// `gain` in (0, 1] the joint covers at most that fraction of its
    /// distance to a limit per step, so it slows down as it nears it and
    /// `q + dt q_dot` stays within the limits (0.5 is a good default). A
    /// joint already outside a limit is brought back at its speed limit
    /// (never an infeasible problem). See the module docs for what holds
    /// with an acceleration limit.
    Position {
        /// Fraction of the remaining distance per step, (0, 1].
        gain: f64,
    },
    /// `|q_dot_i| <= limits_i` (rad/s or m/s; inf for none).
    Velocity {
        /// One per joint.
        limits: Vec<f64>,
    },
    /// `|q_dot_i - q_dot_prev_i| <= limits_i dt` (rad/s^2 or m/s^2), and
    /// with a position limit the braking bound of the module docs. When
    /// braking within it would break a position or speed limit, those are
    /// kept and the joint is listed as an acceleration conflict.
    Acceleration {
        /// One per joint.
        limits: Vec<f64>,
    },
}

impl QpLimit {
    /// The model's own position and velocity limits, as `QP(robot)` uses.
    pub fn defaults(model: &Model) -> Vec<QpLimit> {
        vec![QpLimit::Position { gain: 0.5 }, QpLimit::Velocity { limits: model.velocity_limit() }]
    }

    /// Checks the parameters for `model`.
    pub fn check(&self, model: &Model) -> Result<()> {
        match self {
            Self::Position { gain } => {
                if gain.is_finite() && *gain > 0.0 && *gain <= 1.0 {
                    Ok(())
                } else {
                    Err(Error::invalid(
                        "gain",
                        format!("the position-limit gain must be in (0, 1], got {}", readable(*gain)),
                    ))
                }
            }
            Self::Velocity { limits } => check_velocity_limits(limits, model.nv()),
            Self::Acceleration { limits } => {
                check_rate_limits("acceleration_limits", "rad/s^2 or m/s^2", limits, model.nv())
            }
        }
    }
}

/// The bound on each side of each joint and the limit that set it.
#[derive(Debug, Clone)]
pub(crate) struct Bounds {
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub lower_kind: Vec<Option<ConstraintKind>>,
    pub upper_kind: Vec<Option<ConstraintKind>>,
    /// Joints whose acceleration limit had to give way this step.
    pub conflicts: Vec<usize>,
    /// Per entry of `v` of a model that is not a serial layout: the entry
    /// of `q` and the position limits of its one-value joint (`None` for a
    /// floating base's, a planar or ball joint's), made at the first step.
    position: Vec<Option<(usize, f64, f64)>>,
}

impl Bounds {
    pub fn new(n: usize) -> Self {
        Self {
            lower: vec![f64::NEG_INFINITY; n],
            upper: vec![f64::INFINITY; n],
            lower_kind: vec![None; n],
            upper_kind: vec![None; n],
            conflicts: Vec::with_capacity(n),
            position: Vec::new(),
        }
    }

    /// Computes the bounds at `q` from `limits`, `prev` the last rates.
    ///
    /// Per joint, three intervals: the hard one (speed limit; with a
    /// position limit, `q + dt q_dot` within the limits and, with an
    /// acceleration limit, no faster than the joint can still stop within
    /// its range, see [`braking_rate`]), the soft one (the position limit's
    /// `gain` of the remaining distance per step) and the acceleration box
    /// around `prev`. The soft bounds give way to the acceleration box; the
    /// acceleration box gives way to the hard interval (a conflict, listed
    /// in `conflicts`), which is never empty.
    pub fn compute(&mut self, model: &Model, limits: &[QpLimit], q: &[f64], prev: &[f64], dt: f64) {
        let n = model.nv();
        self.conflicts.clear();
        let mut gain = None;
        for l in limits {
            if let QpLimit::Position { gain: g } = l {
                gain = Some(gain.map_or(*g, |old: f64| old.min(*g)));
            }
        }
        if model.has_one_value_joints() {
            // q[i] and v[i] are joint i's
            for (i, (j, &qi)) in model.joints().iter().zip(q).enumerate().take(n) {
                self.entry(i, gain.map(|g| (g, qi, j.lower, j.upper)), limits, prev, dt);
            }
            return;
        }
        if self.position.len() != n {
            self.position = position_limits_of_v(model);
        }
        for i in 0..n {
            let position = self.position[i].and_then(|(at, lower, upper)| gain.map(|g| (g, q[at], lower, upper)));
            self.entry(i, position, limits, prev, dt);
        }
    }

    /// The bounds of entry `i` of `v`; `position` is `(gain, q value,
    /// lower, upper)` of its one-value joint when a position limit applies.
    fn entry(&mut self, i: usize, position: Option<(f64, f64, f64, f64)>, limits: &[QpLimit], prev: &[f64], dt: f64) {
        let (mut v, mut a) = (f64::INFINITY, f64::INFINITY);
        for l in limits {
            match l {
                QpLimit::Velocity { limits } => v = v.min(limits[i]),
                QpLimit::Acceleration { limits } => a = a.min(limits[i]),
                QpLimit::Position { .. } => {}
            }
        }
        let speed = v.is_finite().then_some(ConstraintKind::Velocity);
        // rates toward each limit: -q_dot <= lo.hard, q_dot <= hi.hard
        let mut lo = Side { hard: v, soft: v, hard_kind: speed, soft_kind: speed };
        let mut hi = lo;
        if let Some((gain, qi, lower, upper)) = position {
            let (lower, upper) = inner_limits(lower, upper);
            hi.position(upper - qi, v, a, gain, dt, ConstraintKind::PositionUpper);
            lo.position(qi - lower, v, a, gain, dt, ConstraintKind::PositionLower);
        }
        let (mut lo_h, mut hi_h) = (-lo.hard, hi.hard);
        let (mut lo_hk, mut hi_hk) = (lo.hard_kind, hi.hard_kind);
        if lo_h > hi_h {
            // beyond one limit (inside both the interval is never empty): the way back wins over the
            // braking bound of the other side
            if hi_h < 0.0 {
                (lo_h, lo_hk) = (hi_h, hi_hk);
            } else {
                (hi_h, hi_hk) = (lo_h, lo_hk);
            }
        }
        let (lo_s, lo_sk) = if -lo.soft > lo_h { ((-lo.soft).min(hi_h), lo.soft_kind) } else { (lo_h, lo_hk) };
        let (hi_s, hi_sk) = if hi.soft < hi_h { (hi.soft.max(lo_s), hi.soft_kind) } else { (hi_h, hi_hk) };
        let lo = Side { hard: lo_h, soft: lo_s, hard_kind: lo_hk, soft_kind: lo_sk };
        let hi = Side { hard: hi_h, soft: hi_s, hard_kind: hi_hk, soft_kind: hi_sk };
        let accel = a.is_finite().then(|| (prev[i] - a * dt, prev[i] + a * dt));
        let (l, u, lk, uk) = match accel {
            None => (lo.soft, hi.soft, lo.soft_kind, hi.soft_kind),
            Some((a_lo, a_hi)) => {
                let (h_lo, h_hi) = (lo.hard.max(a_lo), hi.hard.min(a_hi));
                if h_lo <= h_hi {
                    // the soft bounds clamped into the acceleration box within the hard interval
                    let (mut l, mut lk) =
                        (h_lo, if a_lo > lo.hard { Some(ConstraintKind::Acceleration) } else { lo.hard_kind });
                    let (mut u, mut uk) =
                        (h_hi, if a_hi < hi.hard { Some(ConstraintKind::Acceleration) } else { hi.hard_kind });
                    if lo.soft > l {
                        (l, lk) = (lo.soft.min(u), lo.soft_kind);
                    }
                    if hi.soft < u {
                        (u, uk) = (hi.soft.max(l), hi.soft_kind);
                    }
                    (l, u, lk, uk)
                } else {
                    // moving faster than it can stop (a start outside the limits, or the rates given
                    // before): the hard interval's point nearest the acceleration box
                    self.conflicts.push(i);
                    let x = if a_lo > hi.hard { hi.hard } else { lo.hard };
                    let k = if a_lo > hi.hard { hi.hard_kind } else { lo.hard_kind };
                    (x, x, k, k)
                }
            }
        };
        self.lower[i] = l;
        self.upper[i] = u;
        self.lower_kind[i] = lk;
        self.upper_kind[i] = uk;
    }

    /// The constraint behind an active bound.
    pub fn active(&self, joint: usize, upper: bool) -> Option<ActiveConstraint> {
        let kind = if upper { self.upper_kind[joint] } else { self.lower_kind[joint] };
        kind.map(|kind| ActiveConstraint { kind, index: joint })
    }
}

/// The bounds of one side of a joint, as rates toward that side's limit
/// (`>= 0` inside the limits).
#[derive(Debug, Clone, Copy)]
struct Side {
    hard: f64,
    soft: f64,
    hard_kind: Option<ConstraintKind>,
    soft_kind: Option<ConstraintKind>,
}

impl Side {
    /// Adds a position limit `r` away (m or rad; negative: beyond it).
    fn position(&mut self, r: f64, v: f64, a: f64, gain: f64, dt: f64, kind: ConstraintKind) {
        if r.is_nan() || r == f64::INFINITY {
            return;
        }
        // beyond the limit: back at the speed limit, or onto the limit when that is closer
        let hard = if r < 0.0 { (r / dt).max(-v) } else { braking_rate(r, a, dt) };
        if hard < self.hard {
            (self.hard, self.hard_kind) = (hard, Some(kind));
        }
        let soft = if r < 0.0 { self.hard } else { gain * r / dt };
        if soft < self.soft {
            (self.soft, self.soft_kind) = (soft, Some(kind));
        }
        if self.soft > self.hard {
            (self.soft, self.soft_kind) = (self.hard, self.hard_kind);
        }
    }
}

/// The fastest rate toward a limit `r >= 0` away (m or rad) from which the
/// joint can still stop before it, braking at `a` (inf: no acceleration
/// limit) in steps of `dt`: the largest `v` with `dt v + v^2 / (2 a) <= r`,
/// `2 r / (dt + sqrt(dt^2 + 2 r / a))` (`r / dt` for `a = inf`). Braking
/// from `v` at `a` covers at most `v^2 / (2 a)` after this step, so the
/// limit is not passed; and `v - a dt` meets the bound at the next
/// position, so the bound can be kept at every step (Del Prete, "Joint
/// position and velocity bounds in discrete-time acceleration/torque
/// control of robot manipulators", 2018, in its simplest form).
pub(crate) fn braking_rate(r: f64, a: f64, dt: f64) -> f64 {
    let r = r.max(0.0);
    let ratio = if a == f64::INFINITY { 0.0 } else { 2.0 * r / a };
    2.0 * r / (dt + (dt * dt + ratio).sqrt())
}

/// Per entry of `v`: the entry of `q` and the position limits of the
/// one-value joint it moves, narrowed by the limits of the mimic joints
/// that follow it (`q_mimic = multiplier q + offset`); `None` for the
/// entries of a free-flyer, planar or spherical joint (their translations
/// are bounded by rows of their own, [`super::base_limits`]).
pub(crate) fn position_limits_of_v(model: &Model) -> Vec<Option<(usize, f64, f64)>> {
    let mut out = vec![None; model.nv()];
    for (j, joint) in model.joints().iter().enumerate() {
        let (Some(a), Some(b)) = (model.idx_q(j), model.idx_v(j)) else { continue };
        if joint.mimic.is_some() || !joint.kind.is_one_value() {
            continue;
        }
        out[b] = Some((a, joint.lower, joint.upper));
    }
    for joint in model.joints() {
        let Some(m) = joint.mimic else { continue };
        let Some(b) = model.idx_v(m.master) else { continue };
        let Some((a, lo, hi)) = out[b] else { continue };
        if m.multiplier == 0.0 {
            continue;
        }
        // the mimic's limits as limits of its master's value
        let (x, y) = ((joint.lower - m.offset) / m.multiplier, (joint.upper - m.offset) / m.multiplier);
        let (x, y) = if m.multiplier > 0.0 { (x, y) } else { (y, x) };
        let (lo, hi) = (lo.max(if x.is_nan() { lo } else { x }), hi.min(if y.is_nan() { hi } else { y }));
        out[b] = Some((a, lo, hi.max(lo)));
    }
    out
}

/// The limits moved a relative `1e-12` inward, so that `q + dt q_dot`
/// computed in floating point lands within the limits, not an ulp beyond.
fn inner_limits(lower: f64, upper: f64) -> (f64, f64) {
    let scale = [1.0, lower.abs(), upper.abs()].into_iter().filter(|x| x.is_finite()).fold(0.0, f64::max);
    let margin = 1e-12 * scale;
    if upper - lower > 4.0 * margin {
        (lower + margin, upper - margin)
    } else {
        (lower, upper)
    }
}
