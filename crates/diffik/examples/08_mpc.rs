//! 08 — Model-predictive control: braking in time for a joint limit, against
//! the one-step QP (Python twin: examples/08_mpc.py; the same scenario and
//! numbers).
//!
//! The Panda's tool is sent along a line 0.5 m forward and 0.2 m up in 1 s,
//! out of reach: the elbow (joint 4) straightens toward its upper limit at
//! speed. Both controllers track the tool position within the position and
//! speed limits and an acceleration limit of 10 rad/s^2. The one-step QP
//! brakes too late (infeasible steps that break the acceleration limit to
//! keep the position limit); the MPC (20 steps of 10 ms, previewing the
//! line) keeps every limit.

use std::sync::Arc;

use diffik::control::{
    track, Controller, MpcController, MpcOptions, Path, QpController, QpLimit, QpOptions, QpTask, TimeScaling,
    TrackLog, Trajectory,
};
use diffik::robots;
use nalgebra::Vector3;

const DT: f64 = 0.01;
const AMAX: f64 = 10.0;

fn position_only(tasks: &mut [QpTask]) {
    for t in tasks {
        if let QpTask::Frame { cost, .. } = t {
            *cost = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
        }
    }
}

/// Largest joint acceleration of the run, from rest (rad/s^2).
fn max_acceleration(log: &TrackLog) -> f64 {
    let n = log.nv;
    let mut prev = vec![0.0; n];
    let mut worst: f64 = 0.0;
    for rates in log.q_dot.chunks(n) {
        for (p, v) in prev.iter_mut().zip(rates) {
            worst = worst.max((v - *p).abs() / DT);
            *p = *v;
        }
    }
    worst
}

fn main() -> diffik::Result<()> {
    let model = Arc::new(robots::panda()?);
    let q0 = [0.0, 0.0, 0.0, -1.2, 0.0, 1.2, 0.78];
    let start = model.fk(&mut model.data(), &q0)?;
    let mut end = start;
    end.translation += Vector3::new(0.5, 0.0, 0.2);
    let line = Arc::new(Trajectory::new(Path::Line { start, end }, TimeScaling::Quintic { duration: 1.0 })?);
    let mut limits = QpLimit::defaults(&model);
    limits.push(QpLimit::Acceleration { limits: vec![AMAX; 7] });

    let mut qo = QpOptions { limits: limits.clone(), ..QpOptions::defaults(&model)? };
    position_only(&mut qo.levels[0]);
    let mut qp = QpController::new(model.clone(), qo)?;
    let mut mo = MpcOptions { limits, horizon: 20, dt: DT, ..MpcOptions::defaults(&model)? };
    position_only(&mut mo.tasks);
    let mut mpc = MpcController::new(model.clone(), mo)?;
    mpc.set_reference(line.clone(), 0.0)?;

    println!(
        "{:<10} {:>8} {:>9} {:>8} {:>10} {:>8} {:>8}",
        "controller", "rms mm", "final mm", "max acc", "infeasible", "max q4", "us/step"
    );
    let controllers: [(&str, &mut dyn Controller); 2] = [("QP", &mut qp), ("MPC", &mut mpc)];
    for (name, c) in controllers {
        let log = track(c, line.as_ref(), DT, &q0, &|| false, &mut |_, _| {})?;
        let s = log.summary();
        let q4 = log.q.chunks(7).map(|q| q[3]).fold(f64::NEG_INFINITY, f64::max);
        let last = log.position_error.last().copied().unwrap_or(0.0);
        println!(
            "{name:<10} {:8.1} {:9.1} {:8.2} {:10} {q4:8.4} {:8.0}",
            1e3 * s.rms_position_error,
            1e3 * last,
            max_acceleration(&log),
            s.failed_steps,
            1e6 * s.seconds_per_step
        );
    }
    let plan = mpc.plan()?;
    println!(
        "MPC plan at the end: {} steps, predicted tip moves {:.1} mm",
        plan.u.len() / plan.nv,
        1e3 * (plan.tip[plan.tip.len() - 1] - plan.tip[0]).norm()
    );
    Ok(())
}
