//! Solver choice, task mask and weights, tolerances and the search budget.

use std::time::Duration;

use super::collision::IkCollision;
use super::objective::IkObjective;
use crate::error::{Error, Result};
use crate::model::FrameId;
use crate::Model;

/// The iteration that turns a pose error into a joint step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum IkMethod {
    /// Levenberg-Marquardt: `dq = (J^T W J + lambda I)^-1 J^T W e`, with the
    /// damping `lambda = mu * E + bias` scaled by the error energy
    /// `E = e^T W e / 2` (Sugihara 2011) and `mu` adapted by accepting only
    /// steps that lower `E` (Marquardt). The default.
    #[default]
    LevenbergMarquardt,
    /// Newton-Raphson as in the lecture notes: `dq = J^+ dx`, every step taken.
    Newton,
    /// Jacobian transpose (gradient descent on `E`): `dq = alpha J^T W e` with
    /// the step length `alpha` of Buss & Kim. Slow; for comparison and teaching.
    Transpose,
}

impl IkMethod {
    /// Parses "lm", "newton" or "transpose" (and their long names); the error lists them.
    pub fn parse(name: &str) -> Result<Self> {
        match name.to_ascii_lowercase().as_str() {
            "lm" | "levenberg_marquardt" | "levenberg-marquardt" => Ok(Self::LevenbergMarquardt),
            "newton" | "nr" | "newton_raphson" | "newton-raphson" => Ok(Self::Newton),
            "transpose" | "jt" | "jacobian_transpose" => Ok(Self::Transpose),
            _ => Err(Error::UnknownName {
                kind: "IK method",
                name: name.to_string(),
                available: vec!["lm".into(), "newton".into(), "transpose".into()],
            }),
        }
    }

    /// Short name: "lm", "newton" or "transpose".
    pub fn name(&self) -> &'static str {
        match self {
            Self::LevenbergMarquardt => "lm",
            Self::Newton => "newton",
            Self::Transpose => "transpose",
        }
    }
}

/// The axes in which the six error components (and so the mask and
/// weights) are expressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TaskAxes {
    /// Base-frame axes (the lecture's J). The default.
    #[default]
    Base,
    /// The target frame's axes: masking its z rotation leaves the roll about
    /// the tool axis free, as a 5-axis arm or a symmetric tool needs.
    Target,
}

impl TaskAxes {
    /// Parses "base" (or "world") or "target" (or "tool").
    pub fn parse(name: &str) -> Result<Self> {
        match name.to_ascii_lowercase().as_str() {
            "base" | "world" => Ok(Self::Base),
            "target" | "tool" => Ok(Self::Target),
            _ => Err(Error::UnknownName {
                kind: "task axes",
                name: name.to_string(),
                available: vec!["base".into(), "target".into()],
            }),
        }
    }
}

/// Longest stall window ([`IkOptions::stall_window`]): the attempt keeps
/// the error energies of this many accepted steps in a ring on the stack.
pub const STALL_WINDOW_MAX: usize = 8;

/// Weights of the three position components only.
pub const POSITION_ONLY: [f64; 6] = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
/// Weights of the three rotation components only.
pub const ORIENTATION_ONLY: [f64; 6] = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
/// All six components, equally weighted (1 m of position error counts as 1 rad).
pub const FULL_POSE: [f64; 6] = [1.0; 6];

/// Options of [`Model::ik`] and friends. Build with [`IkOptions::default`]
/// (Levenberg-Marquardt) or [`IkOptions::for_method`] and change fields;
/// every solve validates them first ([`IkOptions::validate`]).
#[derive(Debug, Clone, PartialEq)]
pub struct IkOptions {
    /// The iteration.
    pub method: IkMethod,
    /// The frame to place; `None` is the model's tip.
    pub frame: Option<FrameId>,
    /// Non-negative weights of the error components `[x, y, z, rx, ry, rz]`
    /// (position in m, rotation vector in rad) in `axes`; a weight of 0 masks
    /// the component out. Default [`FULL_POSE`].
    pub weights: [f64; 6],
    /// The axes of the components that `weights` refer to. Default base.
    pub axes: TaskAxes,
    /// Success when the norm of the selected position components is at most
    /// this (m). Default 1e-6.
    pub position_tolerance: f64,
    /// ... and the norm of the selected rotation components (rad; the
    /// rotation angle when all three are selected) is at most this. Default 1e-6.
    pub rotation_tolerance: f64,
    /// An attempt stops, not converged, when a step is shorter than this
    /// (Euclidean norm, rad or m): the notes' `||dq|| < epsilon`. Default 1e-12.
    pub step_tolerance: f64,
    /// Iterations per attempt before a restart.
    pub max_iterations: usize,
    /// Attempts after the first one from `q0`: from the entries of the
    /// model's pose library nearest the target (the first ten), then from
    /// random configurations (see the restart strategy in docs/ik.md).
    pub max_restarts: usize,
    /// Wall-time budget of a solve (of each item of a batch); `None`, the
    /// default, for no limit: `max_iterations` and `max_restarts` bound the
    /// work, and the result does not depend on the machine's load.
    pub max_time: Option<Duration>,
    /// Seed of the restarts' random configurations (those after the pose
    /// library's). Results depend on it alone, unless a `max_time` runs out.
    pub seed: u64,
    /// Which solution to return when there are several
    /// ([`IkObjective`]): the first (default), or the best by a criterion
    /// among the distinct solutions of every attempt within the budget
    /// (the others in [`IkResult::alternatives`](super::IkResult::alternatives)).
    pub objective: IkObjective,
    /// Keep searching after a solution is found, through all restarts within
    /// the budget, and return the converged solution nearest to `q0`
    /// (`objective` nearest, when it is first). On a redundant arm the
    /// null-space motion of `limit_avoidance` then pulls towards `q0`
    /// instead of the middle of the ranges, so the iteration is not the
    /// first-solution search's.
    pub prefer_nearest: bool,
    /// Collision-free IK ([`IkCollision`]): every success keeps each pair of
    /// the collision model at least `min_distance` apart. Default none.
    pub collision: Option<IkCollision>,
    /// Largest joint step per iteration (infinity norm, rad or m); a longer
    /// step is scaled down. Default: infinite for LM and Newton.
    pub max_step: f64,
    /// Levenberg-Marquardt: the initial factor `mu` of the damping
    /// `lambda = mu * E + damping_bias`; `mu` grows fourfold on a rejected
    /// step and is kept on an accepted one. Default 0.1.
    pub damping: f64,
    /// Levenberg-Marquardt: the floor of the damping, so that steps stay
    /// bounded at singular configurations where `E` is small. Default 1e-9:
    /// small enough that solutions near a singularity (singular values of
    /// `J` near 1e-4) still converge fast; 1e-6 left a few UR5 targets
    /// crawling at the tolerance.
    pub damping_bias: f64,
    /// Stall detection: an attempt ends (status stalled, then a restart)
    /// when the error energy after an accepted step is above `stall_ratio`
    /// times the energy `stall_window` accepted steps earlier, or after five
    /// rejected steps in a row. Converging attempts shrink the energy by
    /// orders of magnitude per step; attempts caught at a joint limit or in
    /// a local minimum plateau, and restarting them early is the cheapest
    /// way to a solution. 0 turns it off. At most 8. Default 2 (0 for the
    /// transpose, which converges linearly).
    pub stall_window: usize,
    /// See `stall_window`; in (0, 1]. Default 0.7.
    pub stall_ratio: f64,
    /// After convergence, take one more step and keep it if it lowers the
    /// error, so that a solution at the tolerance comes out near rounding.
    /// Default true.
    pub polish: bool,
    /// Gain of a secondary motion, in the task's null space, that pulls
    /// limited joints away from their limits (`z_i = -gain h u |u|` with
    /// `u` the offset from the middle of the range in half-ranges `h`).
    /// Used only where there is a null space (more joints than selected
    /// task components) and not by the transpose; it fades out with the
    /// error, so the last steps are pure task steps. 0 turns it off.
    /// Default 0.3.
    pub limit_avoidance: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self::for_method(IkMethod::LevenbergMarquardt)
    }
}

impl IkOptions {
    /// Defaults for `method`: 60 iterations per attempt for LM, 100 for
    /// Newton, 2000 for the transpose; 100 restarts; no time limit; seed 0.
    pub fn for_method(method: IkMethod) -> Self {
        let (max_iterations, max_step, stall_window) = match method {
            IkMethod::LevenbergMarquardt => (60, f64::INFINITY, 2),
            IkMethod::Newton => (100, f64::INFINITY, 2),
            IkMethod::Transpose => (2000, 0.5, 0),
        };
        Self {
            method,
            frame: None,
            weights: FULL_POSE,
            axes: TaskAxes::Base,
            position_tolerance: 1e-6,
            rotation_tolerance: 1e-6,
            step_tolerance: 1e-12,
            max_iterations,
            max_restarts: 100,
            max_time: None,
            seed: 0,
            objective: IkObjective::First,
            prefer_nearest: false,
            collision: None,
            max_step,
            damping: 0.1,
            damping_bias: 1e-9,
            stall_window,
            stall_ratio: 0.7,
            polish: true,
            limit_avoidance: 0.3,
        }
    }

    /// Checks every field against `model`: [`IkOptions::check`], that
    /// `frame` is one of its frames, and that the collision model (if any)
    /// was made for it.
    pub fn validate(&self, model: &Model) -> Result<()> {
        match self.frame {
            Some(frame) => model.check_frame(frame)?,
            None => model.default_frame().map(|_| ())?,
        }
        if let Some(c) = &self.collision {
            c.check(model)?;
        }
        self.check()
    }

    /// The objective the search follows: `objective`, or nearest when
    /// `prefer_nearest` is set with the first.
    pub(crate) fn effective_objective(&self) -> IkObjective {
        match self.objective {
            IkObjective::First if self.prefer_nearest => IkObjective::Nearest,
            o => o,
        }
    }

    /// Checks every field that does not depend on a model; the error names
    /// the field, its value and what would be valid.
    pub fn check(&self) -> Result<()> {
        for (i, w) in self.weights.iter().enumerate() {
            if !(w.is_finite() && *w >= 0.0) {
                return Err(Error::invalid(
                    "weights",
                    format!("weight {i} is {w}; weights must be finite and >= 0 (0 masks a component out)"),
                ));
            }
        }
        if self.weights.iter().all(|w| *w == 0.0) {
            return Err(Error::invalid(
                "weights",
                "every weight is 0, so there is nothing to solve; select at least one of the six components",
            ));
        }
        positive("position_tolerance", self.position_tolerance, false)?;
        positive("rotation_tolerance", self.rotation_tolerance, false)?;
        positive("step_tolerance", self.step_tolerance, true)?;
        positive("max_step", self.max_step, false)?;
        positive("damping", self.damping, false)?;
        positive("damping_bias", self.damping_bias, true)?;
        positive("limit_avoidance", self.limit_avoidance, true)?;
        if self.stall_window > STALL_WINDOW_MAX {
            return Err(Error::invalid(
                "stall_window",
                format!("got {}; must be at most {STALL_WINDOW_MAX} (0 turns stall detection off)", self.stall_window),
            ));
        }
        if !(self.stall_ratio > 0.0 && self.stall_ratio <= 1.0) {
            return Err(Error::invalid("stall_ratio", format!("got {}; must be in (0, 1]", self.stall_ratio)));
        }
        if self.max_iterations == 0 {
            return Err(Error::invalid("max_iterations", "must be at least 1"));
        }
        if let Some(c) = &self.collision {
            c.check_distances()?;
        }
        if let Some(t) = self.max_time {
            if t.is_zero() {
                return Err(Error::invalid("max_time", "must be positive, or None for no time limit"));
            }
        }
        Ok(())
    }

    /// The frame to place: `frame` or the model's tip.
    pub(crate) fn target_frame(&self, model: &Model) -> FrameId {
        self.frame.unwrap_or(model.tip())
    }
}

/// `value` must be positive (or zero when `zero_ok`); not NaN. Infinity is
/// allowed for tolerances and `max_step` (no limit), not for the others.
fn positive(name: &str, value: f64, zero_ok: bool) -> Result<()> {
    let ok = if zero_ok { value >= 0.0 } else { value > 0.0 };
    let finite_needed = matches!(name, "damping" | "damping_bias" | "step_tolerance" | "limit_avoidance");
    if !ok || value.is_nan() || (finite_needed && !value.is_finite()) {
        let bound = if zero_ok { ">= 0" } else { "> 0" };
        let finite = if finite_needed { "finite and " } else { "" };
        return Err(Error::invalid(name, format!("got {value}; must be {finite}{bound}")));
    }
    Ok(())
}
