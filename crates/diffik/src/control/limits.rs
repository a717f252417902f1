//! The hard limits of the QP controller, turned into bounds on `q_dot` for
//! one step of `dt`: joint positions (as rates that reach the limit no
//! sooner than the step after next), joint speeds, joint accelerations
//! (from the previous step's rates). The collision limits are rows of their
//! own.

use super::controller::check_velocity_limits;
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
    /// (never an infeasible problem).
    Position {
        /// Fraction of the remaining distance per step, (0, 1].
        gain: f64,
    },
    /// `|q_dot_i| <= limits_i` (rad/s or m/s; inf for none).
    Velocity {
        /// One per joint.
        limits: Vec<f64>,
    },
    /// `|q_dot_i - q_dot_prev_i| <= limits_i dt` (rad/s^2 or m/s^2). When
    /// braking within it would break a position or speed limit, those are
    /// kept and the step is reported infeasible.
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
            Self::Velocity { limits } | Self::Acceleration { limits } => check_velocity_limits(limits, model.nv()),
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
}

impl Bounds {
    pub fn new(n: usize) -> Self {
        Self {
            lower: vec![f64::NEG_INFINITY; n],
            upper: vec![f64::INFINITY; n],
            lower_kind: vec![None; n],
            upper_kind: vec![None; n],
            conflicts: Vec::with_capacity(n),
        }
    }

    /// Computes the bounds at `q` from `limits`, `prev` the last rates.
    pub fn compute(&mut self, model: &Model, limits: &[QpLimit], q: &[f64], prev: &[f64], dt: f64) {
        let n = model.nv();
        self.conflicts.clear();
        for i in 0..n {
            let mut v = f64::INFINITY;
            for l in limits {
                if let QpLimit::Velocity { limits } = l {
                    v = v.min(limits[i]);
                }
            }
            let (mut lo, mut hi) = (-v, v);
            let (mut lo_k, mut hi_k) = if v.is_finite() {
                (Some(ConstraintKind::Velocity), Some(ConstraintKind::Velocity))
            } else {
                (None, None)
            };
            for l in limits {
                if let QpLimit::Position { gain } = l {
                    let j = &model.joints()[i];
                    // rates that cover `gain` of the distance this step, kept within the speed limit
                    // so that a joint outside its limits returns at that speed
                    let p_lo = (gain * (j.lower - q[i]) / dt).min(v);
                    let p_hi = (gain * (j.upper - q[i]) / dt).max(-v);
                    if p_lo > lo {
                        lo = p_lo;
                        lo_k = Some(ConstraintKind::PositionLower);
                    }
                    if p_hi < hi {
                        hi = p_hi;
                        hi_k = Some(ConstraintKind::PositionUpper);
                    }
                }
            }
            for l in limits {
                if let QpLimit::Acceleration { limits } = l {
                    let (a_lo, a_hi) = (prev[i] - limits[i] * dt, prev[i] + limits[i] * dt);
                    if a_lo > hi {
                        // must slow faster than allowed: keep the position/speed side, as close as it gets
                        lo = hi;
                        lo_k = hi_k;
                        self.conflicts.push(i);
                    } else if a_hi < lo {
                        hi = lo;
                        hi_k = lo_k;
                        self.conflicts.push(i);
                    } else {
                        if a_lo > lo {
                            lo = a_lo;
                            lo_k = Some(ConstraintKind::Acceleration);
                        }
                        if a_hi < hi {
                            hi = a_hi;
                            hi_k = Some(ConstraintKind::Acceleration);
                        }
                    }
                }
            }
            self.lower[i] = lo;
            self.upper[i] = hi;
            self.lower_kind[i] = lo_k;
            self.upper_kind[i] = hi_k;
        }
    }

    /// The constraint behind an active bound.
    pub fn active(&self, joint: usize, upper: bool) -> Option<ActiveConstraint> {
        let kind = if upper { self.upper_kind[joint] } else { self.lower_kind[joint] };
        kind.map(|kind| ActiveConstraint { kind, index: joint })
    }
}
