//! Running a whole path: sample the trajectory, step the controller at the
//! measured `q`, integrate with Euler steps `q += dt q_dot` (the notes'
//! loop; `Model::integrate` on a whole robot), and log every step.

use std::time::{Duration, Instant};

use super::result::{check_dt, ActiveConstraint, ControlStatus, Controller};
use super::waypoints::Timed;
use crate::error::{try_vec, Error, Result};
use crate::spatial::SE3;

/// Most steps one [`track`] call runs (the log holds every one).
pub const MAX_TRACK_STEPS: usize = 10_000_000;

/// Longest time [`track`] runs without asking whether it was interrupted.
const POLL_PERIOD: Duration = Duration::from_millis(50);

/// Every step of a [`track`] run, as flat arrays (`K` steps, `nq` values
/// of `q`, `nv` of the rates).
#[derive(Debug, Clone, Default)]
pub struct TrackLog {
    /// Entries of each rate (`nv`).
    pub nv: usize,
    /// Entries of each configuration (`nq`).
    pub nq: usize,
    /// Times `t_k = k dt` (K).
    pub t: Vec<f64>,
    /// Configurations at the start of each step (K x nq, row-major).
    pub q: Vec<f64>,
    /// Rates applied over each step (K x nv).
    pub q_dot: Vec<f64>,
    /// Pose of the controlled frame at `q_k` (K).
    pub pose: Vec<SE3>,
    /// Desired pose at `t_k` (K).
    pub desired: Vec<SE3>,
    /// `|p_d - p|` (m, K).
    pub position_error: Vec<f64>,
    /// Orientation error norm (rad for axis-angle, K).
    pub orientation_error: Vec<f64>,
    /// Smallest singular value of the task rows (K).
    pub sigma_min: Vec<f64>,
    /// Manipulability of the task rows (K).
    pub manipulability: Vec<f64>,
    /// Velocity scale factor (K).
    pub scale: Vec<f64>,
    /// Status of each step (K).
    pub status: Vec<ControlStatus>,
    /// `(step, constraint)` for every constraint active at a step.
    pub active: Vec<(usize, ActiveConstraint)>,
    /// Wall time of the controller calls (s, all steps together).
    pub controller_seconds: f64,
}

/// The figures a reader looks at first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackSummary {
    /// Steps run.
    pub steps: usize,
    /// Largest and root-mean-square position error (m).
    pub max_position_error: f64,
    /// Root-mean-square position error (m).
    pub rms_position_error: f64,
    /// Largest orientation error (rad for axis-angle).
    pub max_orientation_error: f64,
    /// Largest `|q_dot_i|` over every joint and step.
    pub max_joint_rate: f64,
    /// Smallest `sigma_min` along the run.
    pub min_sigma: f64,
    /// Steps whose rates were scaled to meet the velocity limits.
    pub scaled_steps: usize,
    /// Steps that were infeasible or hit the iteration limit.
    pub failed_steps: usize,
    /// Mean controller time per step (s).
    pub seconds_per_step: f64,
}

impl TrackLog {
    /// Number of steps logged.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when nothing was logged.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Max and RMS errors, max joint rate, min sigma, time per step.
    pub fn summary(&self) -> TrackSummary {
        let k = self.len().max(1) as f64;
        let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
        TrackSummary {
            steps: self.len(),
            max_position_error: max(&self.position_error),
            rms_position_error: (self.position_error.iter().map(|e| e * e).sum::<f64>() / k).sqrt(),
            max_orientation_error: max(&self.orientation_error),
            max_joint_rate: self.q_dot.iter().fold(0.0, |m: f64, v| m.max(v.abs())),
            min_sigma: self.sigma_min.iter().copied().fold(f64::INFINITY, f64::min),
            scaled_steps: self.status.iter().filter(|s| **s == ControlStatus::Scaled).count(),
            failed_steps: self
                .status
                .iter()
                .filter(|s| matches!(s, ControlStatus::Infeasible | ControlStatus::IterationLimit))
                .count(),
            seconds_per_step: self.controller_seconds / k,
        }
    }
}

/// Runs `controller` along `trajectory` from `q0` with period `dt`: at each
/// `t_k = k dt` for `k = 0 ..= floor(duration / dt)`, the target is the
/// sample at `t_k` (pose and twist), the controller answers at `q_k`, and
/// `q_{k+1} = q_k + dt q_dot_k` (`Model::integrate(q_k, dt q_dot_k)` on a
/// model that is not a serial layout). `interrupted` (Ctrl-C) and
/// `progress(done, total)` are called every 1024 steps, and after any step
/// that ends 50 ms (`POLL_PERIOD`) or more after the last call, so a slow
/// controller (an MPC over a long horizon) stops within a step or two.
pub fn track(
    controller: &mut dyn Controller,
    trajectory: &dyn Timed,
    dt: f64,
    q0: &[f64],
    interrupted: &dyn Fn() -> bool,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<TrackLog> {
    check_dt(dt)?;
    let n = controller.model().nv();
    controller.model().check_configuration(q0)?;
    let steps_f = (trajectory.duration() / dt).floor() + 1.0;
    if steps_f.is_nan() || steps_f > MAX_TRACK_STEPS as f64 {
        return Err(Error::invalid(
            "dt",
            format!(
                "{} s at dt = {} s is {steps_f:.0} steps, more than {MAX_TRACK_STEPS}; use a larger dt or a shorter trajectory",
                trajectory.duration(),
                dt
            ),
        ));
    }
    let steps = steps_f as usize;
    let mut log = TrackLog { nv: n, nq: q0.len(), ..TrackLog::default() };
    log.q = try_vec("tracked configurations", steps, q0.len())?;
    log.q_dot = try_vec("tracked rates", steps, n)?;
    for v in [
        &mut log.t,
        &mut log.position_error,
        &mut log.orientation_error,
        &mut log.sigma_min,
        &mut log.manipulability,
        &mut log.scale,
    ] {
        *v = try_vec("tracked values", steps, 1)?;
    }
    log.pose.reserve(steps);
    log.desired.reserve(steps);
    log.status.reserve(steps);
    let mut q = q0.to_vec();
    let (nq, simple) = (q0.len(), controller.model().has_one_value_joints());
    let mut step = vec![0.0; n];
    let mut seconds = 0.0;
    let mut polled = Instant::now();
    for k in 0..steps {
        if k % 1024 == 0 || polled.elapsed() >= POLL_PERIOD {
            if interrupted() {
                return Err(Error::Interrupted);
            }
            progress(k, steps);
            polled = Instant::now();
        }
        let t = k as f64 * dt;
        let sample = trajectory.sample(t)?;
        controller.set_target(sample.pose, sample.twist);
        let start = Instant::now();
        let r = controller.solve(&q, dt)?;
        seconds += start.elapsed().as_secs_f64();
        log.t.push(t);
        log.q.extend_from_slice(&q);
        log.q_dot.extend_from_slice(r.q_dot.as_slice());
        log.pose.push(r.pose);
        log.desired.push(sample.pose);
        log.position_error.push(r.position_error());
        log.orientation_error.push(r.orientation_error());
        log.sigma_min.push(r.sigma_min);
        log.manipulability.push(r.manipulability);
        log.scale.push(r.scale);
        log.status.push(r.status);
        log.active.extend(r.active.iter().map(|a| (k, *a)));
        if simple {
            for (qi, vi) in q.iter_mut().zip(r.q_dot.iter()) {
                *qi += dt * vi;
            }
        } else {
            for (s, vi) in step.iter_mut().zip(r.q_dot.iter()) {
                *s = dt * vi;
            }
            controller.model().integrate_into(&log.q[k * nq..(k + 1) * nq], &step, &mut q)?;
        }
    }
    progress(steps, steps);
    log.controller_seconds = seconds;
    Ok(log)
}
