//! The checks of [`MpcOptions`] and what the controller keeps of them: the
//! tasks as position-level residuals, and the limits summed up per joint.

use nalgebra::Vector6;

use super::super::limits::QpLimit;
use super::super::qp_tasks::QpTask;
use super::super::result::check_dt;
use super::options::MpcOptions;
use crate::error::{readable, Error, Result};
use crate::{FrameId, Model};

/// The checked options, as the controller uses them.
pub(super) struct Checked {
    /// Every task with unit gain and no feedforward (the horizon corrects the error).
    pub tasks: Vec<QpTask>,
    /// The frame of the first frame task (the one that follows the target).
    pub frame: FrameId,
    /// Speed limit per joint (inf for none), and the acceleration limits if any.
    pub vmax: Vec<f64>,
    pub amax: Option<Vec<f64>>,
    pub has_position: bool,
    /// The velocity and acceleration limits, for the first step's box.
    pub box_limits: Vec<QpLimit>,
}

fn positive(name: &str, x: f64, what: &str) -> Result<()> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(name, format!("{what} must be finite and > 0, got {}", readable(x))))
    }
}

/// Longest step of the horizon (s): a kinematic plan of steps longer than
/// this previews minutes, and `dt^2` enters the costs.
pub(super) const MAX_MPC_DT: f64 = 10.0;

/// Largest weight the horizon's QP may give a term: every cost times the
/// terminal weight times `(horizon dt)^2` (the squared reach of a rate over
/// the horizon). The solver squares such entries; 1e100 keeps them finite.
const MAX_WEIGHT: f64 = 1e100;

/// Checks a cap on a step's band-solver iterations ([`MpcOptions::max_iterations`]).
pub(super) fn check_cap(cap: usize) -> Result<()> {
    let most = super::options::MAX_ITERATIONS_CAP;
    if cap == 0 || cap > most {
        return Err(Error::invalid(
            "max_iterations",
            format!(
                "give 1 to {most} interior-point iterations per step (the bound on a step's time; a step that reaches \
                 it applies the clamped shifted plan), got {cap}"
            ),
        ));
    }
    Ok(())
}

/// Checks `options` (the horizon is checked by the caller) against `model`.
pub(super) fn check(model: &Model, options: &MpcOptions) -> Result<Checked> {
    let n = model.nv();
    crate::control::controller::check_has_joints(model)?;
    check_dt(options.dt)?;
    if options.dt > MAX_MPC_DT {
        return Err(Error::invalid(
            "dt",
            format!(
                "the MPC's step must be at most {} s (the horizon previews horizon * dt seconds), got {} s",
                readable(MAX_MPC_DT),
                readable(options.dt)
            ),
        ));
    }
    positive("input_cost", options.input_cost, "the input cost (it keeps the QP strictly convex)")?;
    positive("terminal_weight", options.terminal_weight, "the terminal weight")?;
    for (name, what, x) in [
        ("rate_cost", "the rate cost", options.rate_cost),
        ("clearance_cost", "the clearance cost", options.clearance_cost),
    ] {
        if !(x.is_finite() && x >= 0.0) {
            return Err(Error::invalid(name, format!("{what} must be finite and >= 0, got {}", readable(x))));
        }
    }
    if options.clearance_cost > 0.0 && options.collision.is_none() {
        return Err(Error::invalid(
            "clearance_cost",
            "a clearance cost needs a collision limit (CollisionLimit) to measure the clearance; add one or set it to 0",
        ));
    }
    if options.iterations == 0 || options.iterations > 100 {
        return Err(Error::invalid(
            "iterations",
            format!("give 1 (real-time iteration) to 100 QPs per step, got {}", options.iterations),
        ));
    }
    if let Some(cap) = options.max_iterations {
        check_cap(cap)?;
    }
    let span = options.horizon as f64 * options.dt;
    let largest_cost = options
        .tasks
        .iter()
        .map(|t| match t {
            QpTask::Frame { cost, .. } => cost.iter().copied().fold(0.0, f64::max),
            QpTask::Posture { cost, .. } | QpTask::Damping { cost } => *cost,
            _ => 0.0,
        })
        .chain([options.input_cost, options.rate_cost, options.clearance_cost])
        .fold(0.0, f64::max);
    let weight = largest_cost * options.terminal_weight.max(1.0) * span.max(1.0) * span.max(1.0);
    if !weight.is_finite() || weight > MAX_WEIGHT {
        return Err(Error::invalid(
            "costs",
            format!(
                "the largest cost ({}) times the terminal weight ({}) times (horizon * dt)^2 ({} s)^2 is {}; \
                 keep it at most {} so that the horizon's QP stays finite (smaller costs, or a shorter horizon)",
                readable(largest_cost),
                readable(options.terminal_weight),
                readable(span),
                readable(weight),
                readable(MAX_WEIGHT)
            ),
        ));
    }
    let Some(frame) = options.tasks.iter().find_map(|t| match t {
        QpTask::Frame { task, .. } => Some(task.frame),
        _ => None,
    }) else {
        return Err(Error::invalid("tasks", "the MPC needs a frame task (FrameTask) to follow the target"));
    };
    for t in &options.tasks {
        if matches!(t, QpTask::Com(_) | QpTask::Relative(_) | QpTask::PostureOf { .. }) {
            return Err(Error::invalid(
                "tasks",
                "the MPC takes frame, posture (of every joint), damping and manipulability tasks; a centre-of-mass \
                 task (ComTask), a relative frame task (RelativeTask) or a posture of some joints (posture_of) is a \
                 task of the QP controller (QpController) only: drop it, or use a QpController",
            ));
        }
        t.check(model)?;
    }
    for l in &options.limits {
        l.check(model)?;
    }
    // every task as a position-level residual: unit gain, no feedforward
    let tasks: Vec<QpTask> = options
        .tasks
        .iter()
        .cloned()
        .map(|t| match t {
            QpTask::Frame { mut task, cost } => {
                task.gain = [1.0; 6];
                task.target_twist = Vector6::zeros();
                QpTask::Frame { task, cost }
            }
            QpTask::Posture { q_ref, cost, .. } => QpTask::Posture { q_ref, cost, gain: 1.0 },
            other => other,
        })
        .collect();
    let mut vmax = vec![f64::INFINITY; n];
    let mut amax: Option<Vec<f64>> = None;
    let mut has_position = false;
    for l in &options.limits {
        match l {
            QpLimit::Velocity { limits } => {
                for (v, l) in vmax.iter_mut().zip(limits) {
                    *v = v.min(*l);
                }
            }
            QpLimit::Acceleration { limits } => {
                let a = amax.get_or_insert_with(|| vec![f64::INFINITY; n]);
                for (v, l) in a.iter_mut().zip(limits) {
                    *v = v.min(*l);
                }
            }
            QpLimit::Position { .. } => has_position = true,
        }
    }
    let box_limits: Vec<QpLimit> =
        options.limits.iter().filter(|l| !matches!(l, QpLimit::Position { .. })).cloned().collect();
    Ok(Checked { tasks, frame, vmax, amax, has_position, box_limits })
}
