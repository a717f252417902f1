//! Joint limits during the search: every iterate is projected back inside
//! them, and restarts draw inside them. Continuous joints wrap to
//! `[-pi, pi]`; a limited angular joint whose range spans at least a full
//! turn (UR5's +-2 pi) is shifted by whole turns into its range, which is the
//! same pose and never blocks the search; any other joint is clamped.

use std::f64::consts::{PI, TAU};

use crate::error::{check_vector, Error, Result};
use crate::model::{Joint, JointKind, Rng};
use crate::Model;

/// A `q0` outside the limits by at most this much (rad or m) is clamped
/// into them: encoder readings and rounded values land just outside a limit
/// at times. Further out it is an error that says by how much.
pub const Q0_LIMIT_SLACK: f64 = 1e-4;

#[derive(Debug, Clone, Copy)]
pub(crate) struct Bound {
    pub lower: f64,
    pub upper: f64,
    /// Continuous joint without limits: angles wrap to `[-pi, pi]`.
    pub wraps: bool,
    /// Limited angular joint with `upper - lower >= 2 pi`: values outside
    /// are shifted by whole turns into the range.
    pub periodic: bool,
    /// Interval that restarts sample.
    sample: (f64, f64),
    /// Middle and half-width of the range of a joint that blocks and has two
    /// finite limits (what the limit avoidance pulls towards); else `None`.
    pub centre: Option<(f64, f64)>,
}

impl Bound {
    #[inline(always)]
    pub fn project(&self, v: f64) -> f64 {
        if self.wraps {
            wrap_angle(v)
        } else if v >= self.lower && v <= self.upper {
            v
        } else if self.periodic && v.is_finite() {
            let turns = if v < self.lower { ((self.lower - v) / TAU).ceil() } else { -((v - self.upper) / TAU).ceil() };
            (v + turns * TAU).clamp(self.lower, self.upper)
        } else {
            v.clamp(self.lower, self.upper)
        }
    }

    /// True when the joint can stop the search: it has limits that a step can run into.
    #[inline(always)]
    pub fn blocks(&self) -> bool {
        !(self.wraps || self.periodic)
    }

    /// `b - a`, the short way round for a wrapping joint.
    #[inline(always)]
    pub fn difference(&self, a: f64, b: f64) -> f64 {
        if self.wraps {
            wrap_angle(b - a)
        } else {
            b - a
        }
    }
}

/// `v` wrapped to `[-pi, pi]`.
#[inline(always)]
pub(crate) fn wrap_angle(v: f64) -> f64 {
    if (-PI..=PI).contains(&v) {
        v
    } else {
        v - 2.0 * PI * (v / (2.0 * PI)).round()
    }
}

/// The search bounds of `joint`.
pub(crate) fn bound(j: &Joint) -> Bound {
    let wraps = matches!(j.kind, JointKind::Continuous) && !j.lower.is_finite() && !j.upper.is_finite();
    let default = if j.kind.is_angular() { PI } else { 1.0 };
    let lo = if j.lower.is_finite() { j.lower } else { -default };
    let hi = if j.upper.is_finite() { j.upper } else { default };
    // Not a helical joint: a whole turn of it moves the tip along its axis.
    let rotates = matches!(j.kind, JointKind::Revolute | JointKind::Continuous);
    let periodic = !wraps && rotates && j.upper - j.lower >= TAU;
    let blocks = !(wraps || periodic);
    let centre = (blocks && j.lower.is_finite() && j.upper.is_finite())
        .then_some((0.5 * (j.lower + j.upper), 0.5 * (j.upper - j.lower)));
    Bound { lower: j.lower, upper: j.upper, wraps, periodic, sample: (lo, hi), centre }
}

pub(crate) fn bounds(model: &Model) -> Vec<Bound> {
    model.joints().iter().map(bound).collect()
}

/// A configuration drawn uniformly within the limits (unlimited angles in
/// `[-pi, pi]`, unlimited prismatic joints in `[-1, 1]` m).
#[inline]
pub(crate) fn sample(bounds: &[Bound], rng: &mut Rng, q: &mut [f64]) {
    sample_within(bounds, rng, 1.0, q);
}

/// [`sample`] with the joints that block drawn from the middle `spread`
/// (in (0, 1]) of their ranges; the others from their whole range.
#[inline]
pub(crate) fn sample_within(bounds: &[Bound], rng: &mut Rng, spread: f64, q: &mut [f64]) {
    for (b, v) in bounds.iter().zip(q.iter_mut()) {
        let (lo, hi) = b.sample;
        let u = rng.next_f64();
        *v = if spread < 1.0 && b.blocks() {
            b.project(0.5 * (lo + hi) + (u - 0.5) * spread * (hi - lo))
        } else {
            b.project(lo + (hi - lo) * u)
        };
    }
}

/// Squared joint-space distance, the short way round for wrapping joints.
#[inline]
pub(crate) fn distance_squared(bounds: &[Bound], a: &[f64], b: &[f64]) -> f64 {
    bounds.iter().zip(a.iter().zip(b)).map(|(bd, (x, y))| bd.difference(*x, *y).powi(2)).sum()
}

/// Largest joint difference, the short way round for wrapping joints.
#[inline]
pub(crate) fn distance_max(bounds: &[Bound], a: &[f64], b: &[f64]) -> f64 {
    bounds.iter().zip(a.iter().zip(b)).map(|(bd, (x, y))| bd.difference(*x, *y).abs()).fold(0.0, f64::max)
}

/// Checks an initial guess: `nq` finite values within the limits (beyond
/// [`Q0_LIMIT_SLACK`] it is an error naming the joint and saying by how
/// much). Returns it projected: clamped within the slack, continuous joints
/// wrapped.
pub(crate) fn check_q0(model: &Model, bounds: &[Bound], q0: &[f64], what: &str) -> Result<Vec<f64>> {
    let mut out = vec![0.0; q0.len()];
    check_q0_into(model, bounds, q0, what, &mut out)?;
    Ok(out)
}

/// [`check_q0`] into `out` (`nq` values), which it leaves unspecified on error.
pub(crate) fn check_q0_into(model: &Model, bounds: &[Bound], q0: &[f64], what: &str, out: &mut [f64]) -> Result<()> {
    // The message is made only on failure (a solve per call checks its start).
    if q0.len() != model.nq() || q0.iter().any(|v| !v.is_finite()) {
        check_vector(&format!("joint values in {what}"), q0, model.nq()).map_err(|e| match e {
            Error::NonFinite { index, value, .. } => {
                Error::NonFinite { what: format!("{what} (joint '{}')", model.joints()[index].name), index, value }
            }
            other => other,
        })?;
    }
    for (i, ((b, &v), o)) in bounds.iter().zip(q0).zip(out.iter_mut()).enumerate() {
        let excess = if b.wraps { 0.0 } else { (b.lower - v).max(v - b.upper) };
        if excess > Q0_LIMIT_SLACK {
            return Err(Error::invalid(
                what,
                format!(
                    "joint {} '{}' is {v}, outside its limits [{}, {}] by {}; give an initial guess within \
                     the limits (up to {} outside is clamped)",
                    i + 1,
                    model.joints()[i].name,
                    b.lower,
                    b.upper,
                    crate::error::readable(excess),
                    crate::error::py_float(Q0_LIMIT_SLACK)
                ),
            ));
        }
        *o = b.project(v);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

    use super::*;

    fn joint(kind: JointKind, lower: f64, upper: f64) -> Joint {
        Joint {
            name: "j".into(),
            child_link: "l".into(),
            kind,
            axis: nalgebra::Vector3::z(),
            mimic: None,
            lower,
            upper,
            velocity: f64::INFINITY,
            effort: f64::INFINITY,
        }
    }

    #[test]
    fn projection_clamps_wraps_and_shifts_whole_turns() {
        let clamp = bound(&joint(JointKind::Revolute, -1.0, 2.0));
        assert!(clamp.blocks());
        assert_eq!((clamp.project(-3.0), clamp.project(0.5), clamp.project(9.0)), (-1.0, 0.5, 2.0));
        let wrap = bound(&joint(JointKind::Continuous, f64::NEG_INFINITY, f64::INFINITY));
        assert!(wrap.wraps && !wrap.blocks());
        assert!((wrap.project(7.0) - (7.0 - TAU)).abs() < 1e-15);
        assert!((wrap.project(-4.0) - (-4.0 + TAU)).abs() < 1e-15);
        let turn = bound(&joint(JointKind::Revolute, -TAU, TAU));
        assert!(turn.periodic && !turn.blocks());
        for v in [7.0, 20.0, -7.0, -20.0] {
            let p = turn.project(v);
            assert!((-TAU..=TAU).contains(&p), "{v} -> {p}");
            let turns = (p - v) / TAU;
            assert!((turns - turns.round()).abs() < 1e-12, "{v} -> {p} is not a whole-turn shift");
        }
        // A helical joint's whole turn is not the same pose: clamped.
        let screw = bound(&joint(JointKind::Helical { pitch: 0.1 }, -10.0, 10.0));
        assert!(!screw.periodic && screw.blocks());
        assert_eq!(screw.project(12.0), 10.0);
        // Unlimited prismatic joints never block; restarts sample [-1, 1].
        let slide = bound(&joint(JointKind::Prismatic, f64::NEG_INFINITY, f64::INFINITY));
        assert_eq!(slide.project(123.0), 123.0);
        assert_eq!(slide.sample, (-1.0, 1.0));
    }

    #[test]
    fn wrap_angle_is_within_minus_pi_pi() {
        for k in -50..50 {
            let v = 0.37 * k as f64;
            let w = wrap_angle(v);
            assert!((-PI..=PI).contains(&w));
            assert!(((w - v) / TAU - ((w - v) / TAU).round()).abs() < 1e-12);
        }
    }
}
