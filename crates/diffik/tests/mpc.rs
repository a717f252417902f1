//! The receding-horizon MPC against the one-step QP controller: braking in
//! time for a joint limit within the acceleration limits, a smaller
//! tracking error on a fast path, every planned step within every limit,
//! the real-time iteration converging to the SQP solution, and clearance
//! from an obstacle on the path.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::sync::Arc;

use common::{cases, Rng, SEED};
use diffik::control::{
    track, ConstraintKind, ControlStatus, Controller, MpcController, MpcOptions, Path, QpController, QpLimit,
    QpOptions, QpTask, TimeScaling, Timed, TrackLog, Trajectory, Waypoints,
};
use diffik::{robots, Model};
use nalgebra::Vector3;

const DT: f64 = 0.01;

fn panda() -> Arc<Model> {
    Arc::new(robots::panda().unwrap())
}

fn limits(model: &Model, amax: f64) -> Vec<QpLimit> {
    let mut l = QpLimit::defaults(model);
    l.push(QpLimit::Acceleration { limits: vec![amax; model.nv()] });
    l
}

fn line(model: &Model, q0: &[f64], shift: Vector3<f64>, duration: f64) -> Trajectory {
    let start = model.fk(&mut model.data(), q0).unwrap();
    let mut end = start;
    end.translation += shift;
    Trajectory::new(Path::Line { start, end }, TimeScaling::Quintic { duration }).unwrap()
}

fn run(c: &mut dyn Controller, path: &dyn Timed, q0: &[f64]) -> TrackLog {
    track(c, path, DT, q0, &|| false, &mut |_, _| {}).unwrap()
}

/// Largest `|q_dot_k - q_dot_{k-1}| / dt` (from rest) and largest step out of the position limits.
fn worst(model: &Model, log: &TrackLog) -> (f64, f64) {
    let n = log.nv;
    let (lo, hi) = (model.lower(), model.upper());
    let mut acc: f64 = 0.0;
    let mut out: f64 = 0.0;
    for k in 0..log.len() {
        for i in 0..n {
            let prev = if k == 0 { 0.0 } else { log.q_dot[(k - 1) * n + i] };
            acc = acc.max((log.q_dot[k * n + i] - prev).abs() / DT);
            let q = log.q[k * n + i];
            out = out.max(lo[i] - q).max(q - hi[i]);
        }
    }
    (acc, out)
}

fn position_only(tasks: &mut [QpTask]) {
    for t in tasks {
        if let QpTask::Frame { cost, .. } = t {
            *cost = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
        }
    }
}

/// A line out of reach drives joint 4 (the elbow) toward its upper limit at
/// speed; with acceleration limits the MPC brakes in time, never breaking
/// the acceleration or position limits, and so does the one-step QP through
/// its braking bound (no faster than it can stop before the limit).
#[test]
fn the_mpc_brakes_in_time_for_a_joint_limit() {
    let model = panda();
    let amax = 10.0;
    let q0 = vec![0.0, 0.0, 0.0, -1.2, 0.0, 1.2, 0.78];
    let path = Arc::new(line(&model, &q0, Vector3::new(0.5, 0.0, 0.2), 1.0));
    let mut mo = MpcOptions { limits: limits(&model, amax), ..MpcOptions::defaults(&model).unwrap() };
    let mut qo = QpOptions { limits: limits(&model, amax), ..QpOptions::defaults(&model).unwrap() };
    position_only(&mut mo.tasks);
    position_only(&mut qo.levels[0]);
    let mut m = MpcController::new(model.clone(), mo).unwrap();
    m.set_reference(path.clone(), 0.0).unwrap();
    let lm = run(&mut m, path.as_ref(), &q0);
    let mut p = QpController::new(model.clone(), qo).unwrap();
    let lp = run(&mut p, path.as_ref(), &q0);
    let (sm, sp) = (lm.summary(), lp.summary());
    let ((am, om), (ap, op)) = (worst(&model, &lm), worst(&model, &lp));
    let q4 = |l: &TrackLog| (0..l.len()).map(|k| l.q[k * 7 + 3]).fold(f64::NEG_INFINITY, f64::max);
    println!(
        "MPC: rms {:.4} m, max acceleration {am:.3} rad/s^2, failed steps {}, q4 max {:.4}",
        sm.rms_position_error,
        sm.failed_steps,
        q4(&lm)
    );
    println!(
        "QP:  rms {:.4} m, max acceleration {ap:.3} rad/s^2, failed steps {}, q4 max {:.4}",
        sp.rms_position_error,
        sp.failed_steps,
        q4(&lp)
    );
    assert!(am <= amax * (1.0 + 1e-9), "the MPC broke the acceleration limit: {am}");
    assert!(om <= 0.0 && op <= 0.0, "a position limit was broken: {om} {op}");
    assert_eq!(sm.failed_steps, 0);
    assert!(ap <= amax * (1.0 + 1e-9), "the QP broke the acceleration limit: {ap}");
    assert_eq!(sp.failed_steps, 0, "the QP's braking bound keeps every step feasible");
}

/// A fast corner (two straight segments, at rest at the via point) within
/// every limit: the MPC, which sees the corner coming, tracks it with a
/// smaller RMS error than the one-step QP with feedforward.
#[test]
fn the_mpc_tracks_a_fast_corner_better_than_the_qp() {
    let model = panda();
    let q0 = vec![0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.78];
    let start = model.fk(&mut model.data(), &q0).unwrap();
    let mut via = start;
    via.translation += Vector3::new(0.15, 0.0, 0.0);
    let mut end = via;
    end.translation += Vector3::new(0.0, 0.15, 0.05);
    let path = Arc::new(Waypoints::new(&[start, via, end], TimeScaling::Quintic { duration: 0.3 }).unwrap());
    let mut m = MpcController::with_defaults(model.clone()).unwrap();
    m.set_reference(path.clone(), 0.0).unwrap();
    let lm = run(&mut m, path.as_ref(), &q0);
    let mut p = QpController::with_defaults(model.clone()).unwrap();
    let lp = run(&mut p, path.as_ref(), &q0);
    let (sm, sp) = (lm.summary(), lp.summary());
    println!(
        "corner: MPC rms {:.3e} m (max {:.3e}), QP rms {:.3e} m (max {:.3e}); failed {} / {}",
        sm.rms_position_error,
        sm.max_position_error,
        sp.rms_position_error,
        sp.max_position_error,
        sm.failed_steps,
        sp.failed_steps
    );
    assert_eq!(sm.failed_steps + sp.failed_steps, 0);
    assert!(sm.rms_position_error < sp.rms_position_error);
}

/// Random starts and targets, at speed: every planned step of every control
/// step meets the position, speed and acceleration limits to the solver's
/// precision.
#[test]
fn every_planned_step_meets_every_limit() {
    let model = panda();
    let n = model.nv();
    let amax = 20.0;
    let mut rng = Rng::new(SEED ^ 81);
    let (lo, hi, vmax) = (model.lower(), model.upper(), model.velocity_limit());
    let tol = 1e-9;
    let mut checked = 0;
    // each case runs 25 horizon solves: capped so that CI's case counts stay within a minute in debug
    for _ in 0..cases().div_ceil(4).min(60) {
        let mut q: Vec<f64> = (0..n).map(|i| rng.uniform(lo[i] + 0.1, hi[i] - 0.1)).collect();
        let mut target = model.fk(&mut model.data(), &q).unwrap();
        target.translation += rng.vector3(-0.3, 0.3);
        let options = MpcOptions { horizon: 10, limits: limits(&model, amax), ..MpcOptions::defaults(&model).unwrap() };
        let mut m = MpcController::new(model.clone(), options).unwrap();
        m.set_target(target, nalgebra::Vector6::zeros());
        let mut prev = vec![0.0; n];
        for _ in 0..25 {
            let r = m.solve(&q, DT).unwrap().clone();
            assert!(r.q_dot.iter().all(|v| v.is_finite()));
            let plan = m.plan().unwrap();
            if r.status == ControlStatus::Ok {
                checked += 1;
                for k in 0..10 {
                    for i in 0..n {
                        let u = plan.u[k * n + i];
                        let before = if k == 0 { prev[i] } else { plan.u[(k - 1) * n + i] };
                        let qk = plan.q[(k + 1) * n + i];
                        assert!(u.abs() <= vmax[i] * (1.0 + tol), "speed {u} at step {k}, joint {i}");
                        assert!((u - before).abs() <= amax * DT * (1.0 + tol) + tol, "acceleration at step {k}");
                        assert!(qk >= lo[i] - tol && qk <= hi[i] + tol, "position {qk} at step {k}, joint {i}");
                    }
                }
            }
            prev.copy_from_slice(r.q_dot.as_slice());
            for (qi, v) in q.iter_mut().zip(r.q_dot.iter()) {
                *qi += DT * v;
            }
        }
    }
    assert!(checked > 0);
}

/// On one fixed problem, repeated real-time iterations (each one QP
/// linearised at the last plan) converge to the solution of the SQP
/// controller (many iterations in one step).
#[test]
fn real_time_iteration_converges_to_the_sqp_solution() {
    let model = panda();
    let mut rng = Rng::new(SEED ^ 82);
    // each case runs 80 horizon solves (capped as above)
    for _ in 0..cases().div_ceil(10).min(20) {
        let q0 = vec![rng.uniform(-0.5, 0.5), rng.uniform(-0.3, 0.3), 0.0, -2.0, 0.0, 1.8, 0.78];
        let mut target = model.fk(&mut model.data(), &q0).unwrap();
        target.translation += rng.vector3(-0.1, 0.1);
        target.rotation = diffik::spatial::exp_so3(&rng.vector3(-0.3, 0.3)) * target.rotation;
        let options = |iterations| MpcOptions {
            horizon: 10,
            iterations,
            limits: limits(&model, 50.0),
            ..MpcOptions::defaults(&model).unwrap()
        };
        let mut sqp = MpcController::new(model.clone(), options(40)).unwrap();
        sqp.set_target(target, nalgebra::Vector6::zeros());
        sqp.solve(&q0, DT).unwrap();
        let reference = sqp.plan().unwrap().u;
        let mut rti = MpcController::new(model.clone(), options(1)).unwrap();
        rti.set_target(target, nalgebra::Vector6::zeros());
        rti.solve(&q0, DT).unwrap();
        let gap = |c: &MpcController| {
            c.plan().unwrap().u.iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
        };
        let first = gap(&rti);
        for _ in 0..30 {
            rti.refine().unwrap();
        }
        let last = gap(&rti);
        println!("RTI vs SQP: {first:.3e} after one QP, {last:.3e} after 31");
        assert!(first > 1e-6, "the problem should be nonlinear enough to tell");
        assert!(last < 1e-9 * (1.0 + reference.iter().fold(0.0_f64, |m, v| m.max(v.abs()))), "{last}");
    }
}

/// Moving far too fast toward a joint limit to brake within the
/// acceleration limit: the step is infeasible, answered with finite rates
/// that keep the position limit (the acceleration limit gives way, listed
/// as active) and a status that says so.
#[test]
fn an_impossible_stop_is_reported_with_finite_rates() {
    let model = panda();
    let n = model.nv();
    let mut q = vec![0.0, 0.0, 0.0, -0.2, 0.0, 1.2, 0.78];
    let options = MpcOptions { horizon: 10, limits: limits(&model, 5.0), ..MpcOptions::defaults(&model).unwrap() };
    let mut m = MpcController::new(model.clone(), options).unwrap();
    let target = model.fk(&mut model.data(), &q).unwrap();
    m.set_target(target, nalgebra::Vector6::zeros());
    let mut prev = vec![0.0; n];
    prev[3] = 2.0;
    m.set_previous_rates(&prev).unwrap();
    let r = m.solve(&q, DT).unwrap().clone();
    assert_eq!(r.status, ControlStatus::Infeasible);
    assert!(r.q_dot.iter().all(|v| v.is_finite()));
    assert!(r.active.iter().any(|a| a.kind == ConstraintKind::Acceleration && a.index == 3), "{:?}", r.active);
    let (lower, upper) = (model.lower(), model.upper());
    for step in 0..50 {
        let r = m.solve(&q, DT).unwrap();
        assert!(r.q_dot.iter().all(|v| v.is_finite()));
        for (qi, v) in q.iter_mut().zip(r.q_dot.iter()) {
            *qi += DT * v;
        }
        for i in 0..n {
            assert!(q[i] >= lower[i] && q[i] <= upper[i], "step {step} joint {}: {} outside its limits", i + 1, q[i]);
        }
    }
}
/// The smallest distance (m) from the robot at `q` to an obstacle of `cm`,
/// by an independent query of every pair.
fn obstacle_distance(
    model: &Model,
    cm: &diffik::collision::CollisionModel,
    data: &mut diffik::Data,
    cdata: &mut diffik::collision::CollisionData,
    q: &[f64],
) -> f64 {
    use diffik::collision::Side;
    model.forward_kinematics(data, q).unwrap();
    cm.compute(model, data, cdata, f64::INFINITY).unwrap();
    let pairs = cm.pairs().iter().zip(cdata.results());
    pairs.filter(|(pair, _)| matches!(pair.b, Side::Obstacle(_))).map(|(_, r)| r.distance).fold(f64::INFINITY, f64::min)
}

/// The robot's capsules and a ball of radius 4 cm `dz` above the middle of
/// the tool's 0.4 m straight path from `q0` (no self-collision pairs).
struct BallScene {
    model: Arc<Model>,
    cm: diffik::collision::CollisionModel,
    q0: Vec<f64>,
    start: diffik::SE3,
    shift: Vector3<f64>,
}

const BALL_SAFETY: f64 = 0.02;

fn ball_scene(dz: f64) -> BallScene {
    use diffik::collision::{CollisionModel, Shape};
    let model = panda();
    let q0 = vec![0.0, 0.0, 0.0, -2.0, 0.0, 1.9, 0.8];
    let shift = Vector3::new(0.0, 0.4, 0.0);
    let start = model.fk(&mut model.data(), &q0).unwrap();
    let ball = start.translation + 0.5 * shift + Vector3::new(0.0, 0.0, dz);
    let builtin = CollisionModel::builtin(&model).unwrap();
    let mut cm = CollisionModel::new(&model, builtin.geometries().to_vec(), Some(&[])).unwrap();
    cm.add_obstacle("ball", Shape::sphere(0.04).unwrap(), diffik::SE3::new(nalgebra::Matrix3::identity(), ball))
        .unwrap();
    BallScene { model, cm, q0, start, shift }
}

impl BallScene {
    fn limit(&self) -> diffik::control::CollisionLimit {
        diffik::control::CollisionLimit { collision: self.cm.clone(), influence: 0.10, safety: BALL_SAFETY, gain: 0.5 }
    }

    /// An independent query at every logged q: the closest robot-ball
    /// distance (m), and the first step the tool is 2 mm off the line.
    fn measure(&self, log: &TrackLog) -> (f64, usize) {
        let (model, cm) = (&self.model, &self.cm);
        let (mut data, mut cdata) = (model.data(), cm.data(model));
        let mut closest = f64::INFINITY;
        let mut first_off = None;
        let n = log.nv;
        let along = self.shift.normalize();
        for k in 0..log.len() {
            closest = closest.min(obstacle_distance(model, cm, &mut data, &mut cdata, &log.q[k * n..k * n + n]));
            let off = log.pose[k].translation - self.start.translation;
            if first_off.is_none() && (off - along * off.dot(&along)).norm() > 0.002 {
                first_off = Some(k);
            }
        }
        (closest, first_off.unwrap_or(usize::MAX))
    }
}

/// A ball just above the tool's straight path: with the collision rows at
/// every predicted configuration the MPC keeps every robot capsule at least
/// the safety distance from it (to the linearisation's error, 1 mm) and gets
/// farther past it than the one-step QP with the velocity dampers, which
/// stalls against it. (Without a clearance cost both leave the line at
/// about the same step: the MPC defers the detour, which costs tracking
/// error, to the last step it can; see the next test.)
#[test]
fn the_mpc_keeps_clear_of_an_obstacle_and_gets_past_it() {
    let scene = ball_scene(0.06);
    let model = &scene.model;
    let path = Arc::new(line(model, &scene.q0, scene.shift, 1.5));
    let options = MpcOptions { horizon: 15, collision: Some(scene.limit()), ..MpcOptions::defaults(model).unwrap() };
    let mut m = MpcController::new(model.clone(), options).unwrap();
    m.set_reference(path.clone(), 0.0).unwrap();
    let lm = run(&mut m, path.as_ref(), &scene.q0);
    let qp_options = QpOptions { collision: Some(scene.limit()), ..QpOptions::defaults(model).unwrap() };
    let mut p = QpController::new(model.clone(), qp_options).unwrap();
    let lp = run(&mut p, path.as_ref(), &scene.q0);
    let ((dm, km), (dp, kp)) = (scene.measure(&lm), scene.measure(&lp));
    println!("MPC: closest {dm:.4} m, off the line from step {km}; QP: closest {dp:.4} m, from step {kp}");
    println!(
        "final errors: MPC {:.4} m, QP {:.4} m",
        lm.position_error.last().unwrap(),
        lp.position_error.last().unwrap()
    );
    assert!(dm >= BALL_SAFETY - 1e-3, "the MPC came within {dm} m");
    let (em, ep) = (lm.position_error.last().unwrap(), lp.position_error.last().unwrap());
    assert!(em + 0.05 < *ep, "the MPC ended {em} m from the target, the QP {ep} m");
}

/// The same ball with a clearance cost: the MPC sees the robot within the
/// ball's influence distance at the far steps of its horizon and leaves the
/// line well before the one-step QP, whose damper acts only once the
/// present configuration is within the influence distance, keeping the
/// safety distance (to the linearisation's error, 1 mm). With the larger
/// weight it plans round the ball and reaches the target, where the QP
/// stalls against it.
#[test]
fn with_a_clearance_cost_the_mpc_deviates_before_the_one_step_qp() {
    let scene = ball_scene(0.06);
    let model = &scene.model;
    let path = Arc::new(line(model, &scene.q0, scene.shift, 1.5));
    let qp_options = QpOptions { collision: Some(scene.limit()), ..QpOptions::defaults(model).unwrap() };
    let mut p = QpController::new(model.clone(), qp_options).unwrap();
    let lp = run(&mut p, path.as_ref(), &scene.q0);
    let (dp, kp) = scene.measure(&lp);
    let ep = *lp.position_error.last().unwrap();
    println!("QP: closest {dp:.4} m, off the line from step {kp}, final error {ep:.4} m");
    for clearance_cost in [0.1, 0.3] {
        let options = MpcOptions {
            horizon: 15,
            collision: Some(scene.limit()),
            clearance_cost,
            ..MpcOptions::defaults(model).unwrap()
        };
        let mut m = MpcController::new(model.clone(), options).unwrap();
        m.set_reference(path.clone(), 0.0).unwrap();
        let lm = run(&mut m, path.as_ref(), &scene.q0);
        let (dm, km) = scene.measure(&lm);
        let em = *lm.position_error.last().unwrap();
        println!("MPC, clearance cost {clearance_cost}: closest {dm:.4} m, off the line from step {km}, final error {em:.4} m");
        assert!(dm >= BALL_SAFETY - 1e-3, "the MPC came within {dm} m");
        assert!(km + 10 < kp, "the MPC left the line at step {km}, the QP at {kp}");
        if clearance_cost >= 0.3 {
            assert!(em < 0.05 && em + 0.2 < ep, "the MPC ended {em} m from the target, the QP {ep} m");
        }
    }
}

/// A ball that moves onto the tool's path: it starts 20 cm to the side of
/// the middle of the line and crosses it at 0.2 m/s a quarter second after
/// the tool would pass. Told the ball's velocity and with a clearance cost,
/// the MPC keeps the safety distance at every step and leaves the line
/// before the one-step QP, which sees the ball where it is and reacts once
/// the arm is within the influence distance (both measured by an
/// independent distance query with the ball where it is at each step).
#[test]
fn a_ball_moving_onto_the_path_is_avoided_earlier_by_the_mpc() {
    let mut scene = ball_scene(0.0);
    let model = scene.model.clone();
    let (mid, velocity) = (scene.start.translation + 0.5 * scene.shift, Vector3::new(-0.2, 0.0, 0.0));
    let at = |t: f64| diffik::SE3::new(nalgebra::Matrix3::identity(), mid + Vector3::new(0.2, 0.0, 0.0) + velocity * t);
    scene.cm.set_obstacle_pose("ball", at(0.0)).unwrap();
    let path = Arc::new(line(&model, &scene.q0, scene.shift, 1.5));
    let options = MpcOptions {
        horizon: 15,
        collision: Some(scene.limit()),
        clearance_cost: 0.3,
        ..MpcOptions::defaults(&model).unwrap()
    };
    let mut m = MpcController::new(model.clone(), options).unwrap();
    m.set_reference(path.clone(), 0.0).unwrap();
    m.set_obstacle_velocity("ball", velocity).unwrap();
    let qp_options = QpOptions { collision: Some(scene.limit()), ..QpOptions::defaults(&model).unwrap() };
    let mut p = QpController::new(model.clone(), qp_options).unwrap();
    let along = scene.shift.normalize();
    let mut probe = scene.cm.clone();
    let (mut data, mut cdata) = (model.data(), probe.data(&model));
    let mut measure = |mpc: bool| {
        let (mut q, mut closest, mut first_off) = (scene.q0.clone(), f64::INFINITY, usize::MAX);
        for k in 0..=150 {
            let t = k as f64 * DT;
            let r = if mpc {
                m.collision_mut().unwrap().set_obstacle_pose("ball", at(t)).unwrap();
                m.solve(&q, DT).unwrap().clone()
            } else {
                let sample = path.sample(t).unwrap();
                p.set_target(sample.pose, sample.twist);
                p.collision_mut().unwrap().set_obstacle_pose("ball", at(t)).unwrap();
                p.solve(&q, DT).unwrap().clone()
            };
            for (qi, v) in q.iter_mut().zip(r.q_dot.iter()) {
                *qi += DT * v;
            }
            probe.set_obstacle_pose("ball", at(t + DT)).unwrap();
            closest = closest.min(obstacle_distance(&model, &probe, &mut data, &mut cdata, &q));
            // the tool at q_k (the result's pose), off the line by more than 2 mm
            let off = r.pose.translation - scene.start.translation;
            if first_off == usize::MAX && (off - along * off.dot(&along)).norm() > 0.002 {
                first_off = k;
            }
        }
        (closest, first_off)
    };
    let ((dm, km), (dp, kp)) = (measure(true), measure(false));
    println!(
        "ball onto the path: MPC closest {dm:.4} m, off the line from step {km}; QP closest {dp:.4} m, from step {kp}"
    );
    assert!(dm >= BALL_SAFETY - 1e-3, "the MPC came within {dm} m");
    assert!(km < kp, "the MPC left the line at step {km}, the QP at {kp}");
}

/// A ball thrown at the held tool at 0.3 m/s: told the ball's velocity, the
/// MPC predicts it at every step of the horizon and dodges it keeping the
/// safety distance; predicting it at rest (the velocity unknown), it lets
/// the ball come closer.
#[test]
fn a_moving_obstacle_is_dodged_when_its_velocity_is_known() {
    use diffik::collision::{CollisionModel, Shape};
    use diffik::control::CollisionLimit;
    let model = panda();
    let (influence, safety) = (0.10, 0.02);
    let q0 = vec![0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.78];
    let hold = model.fk(&mut model.data(), &q0).unwrap();
    let velocity = Vector3::new(0.0, -0.3, 0.0);
    let ball0 = hold.translation + Vector3::new(0.0, 0.3, 0.0);
    let builtin = CollisionModel::builtin(&model).unwrap();
    let mut cm = CollisionModel::new(&model, builtin.geometries().to_vec(), Some(&[])).unwrap();
    let at = |t: f64| diffik::SE3::new(nalgebra::Matrix3::identity(), ball0 + velocity * t);
    cm.add_obstacle("ball", Shape::sphere(0.04).unwrap(), at(0.0)).unwrap();
    let run = |informed: bool| {
        let limit = CollisionLimit { collision: cm.clone(), influence, safety, gain: 0.5 };
        let options = MpcOptions { horizon: 10, collision: Some(limit), ..MpcOptions::defaults(&model).unwrap() };
        let mut m = MpcController::new(model.clone(), options).unwrap();
        if informed {
            m.set_obstacle_velocity("ball", velocity).unwrap();
        }
        m.set_target(hold, nalgebra::Vector6::zeros());
        let mut probe = cm.clone();
        let (mut data, mut cdata) = (model.data(), probe.data(&model));
        let mut q = q0.clone();
        let mut closest = f64::INFINITY;
        for k in 0..100 {
            let t = k as f64 * DT;
            m.collision_mut().unwrap().set_obstacle_pose("ball", at(t)).unwrap();
            let r = m.solve(&q, DT).unwrap();
            for (qi, v) in q.iter_mut().zip(r.q_dot.iter()) {
                *qi += DT * v;
            }
            probe.set_obstacle_pose("ball", at(t + DT)).unwrap();
            closest = closest.min(obstacle_distance(&model, &probe, &mut data, &mut cdata, &q));
        }
        closest
    };
    let (known, unknown) = (run(true), run(false));
    println!("closest approach: {known:.4} m with the velocity, {unknown:.4} m without");
    assert!(known >= safety - 1e-3, "{known}");
    assert!(unknown < known, "{unknown} vs {known}");
}

/// The band interior-point solver (predicted configurations as variables)
/// and the dense active-set solver (condensed rates) solve the same QP: on
/// random targets with speed, acceleration and position limits and an
/// obstacle near the path, stepped along a control loop from the same
/// linearisation point, the band answer is no worse by the objective (to
/// 1e-9 relative), the two are as close as strong convexity allows for the
/// objectives' difference, and the band solver answered every step.
#[test]
fn the_band_and_dense_solvers_give_the_same_plan() {
    use diffik::collision::{CollisionModel, Shape};
    use diffik::control::{CollisionLimit, MpcSolver};
    let model = panda();
    let mut rng = Rng::new(SEED ^ 97);
    let mut worst: f64 = 0.0;
    let (mut skipped, count) = (0, cases().div_ceil(10).clamp(2, 6));
    for case in 0..count {
        let q0 = vec![rng.uniform(-0.5, 0.5), rng.uniform(-0.3, 0.3), 0.0, -2.0, 0.0, 1.8, 0.78];
        let mut target = model.fk(&mut model.data(), &q0).unwrap();
        target.translation += rng.vector3(-0.15, 0.15);
        target.rotation = diffik::spatial::exp_so3(&rng.vector3(-0.3, 0.3)) * target.rotation;
        // the robot's capsules against a ball (no self pairs)
        let builtin = CollisionModel::builtin(&model).unwrap();
        let mut collision = CollisionModel::new(&model, builtin.geometries().to_vec(), Some(&[])).unwrap();
        // a ball 12 cm from the target, inside the influence distance of the tool on its way there
        let mid = target.translation + 0.12 * rng.vector3(-1.0, 1.0).normalize();
        collision.add_obstacle("ball", Shape::sphere(0.04).unwrap(), diffik::SE3::from_translation(mid)).unwrap();
        let options = |solver| MpcOptions {
            horizon: 15,
            limits: limits(&model, 30.0),
            // a clearance cost in half the cases with the ball
            clearance_cost: if case % 4 == 0 { 10.0 } else { 0.0 },
            collision: (case % 2 == 0).then(|| CollisionLimit {
                collision: collision.clone(),
                influence: 0.1,
                safety: 0.02,
                gain: 0.5,
            }),
            solver,
            ..MpcOptions::defaults(&model).unwrap()
        };
        let mut band = MpcController::new(model.clone(), options(MpcSolver::Banded)).unwrap();
        let mut dense = MpcController::new(model.clone(), options(MpcSolver::Dense)).unwrap();
        let mut q = q0.clone();
        for c in [&mut band, &mut dense] {
            c.set_target(target, nalgebra::Vector6::zeros());
        }
        for _ in 0..8 {
            // the same linearisation point for both (the band controller's shifted plan): the same QP
            dense.reset_from(&band);
            let rb = band.solve(&q, DT).unwrap().clone();
            let rd = dense.solve(&q, DT).unwrap().clone();
            if rd.status != ControlStatus::Ok {
                // the dense solver's elastic fallback answered (a ball on the arm): nothing to compare
                skipped += 1;
                break;
            }
            assert_eq!(band.last_solver(), MpcSolver::Banded, "case {case}: the band solver fell back");
            // both answers in the band QP's variables z = (q_1 .. q_N): the band one no worse by the
            // objective, and as close as strong convexity allows, |z - z*|^2 <= 2 (f(z) - f(z*)) / lambda_min
            let qp = band.last_qp().unwrap();
            let n = model.nv();
            let zd = nalgebra::DVector::from_column_slice(&dense.plan().unwrap().q[n..]);
            let zb = nalgebra::DVector::from_column_slice(&qp.solution);
            let f = |z: &nalgebra::DVector<f64>| 0.5 * z.dot(&(&qp.h * z)) + qp.g.dot(z);
            let (fb, fd) = (f(&zb), f(&zd));
            let df = fd - fb;
            assert!(df >= -1e-9 * (1.0 + fd.abs()), "case {case}: band objective {fb} above dense {fd}");
            // and the dense plan is as good for the band QP: the two formulations pose the same problem
            assert!(df <= 1e-9 * (1.0 + fd.abs()), "case {case}: dense objective {fd} above band {fb}");
            let lmin = qp.h.clone().symmetric_eigenvalues().min();
            let allowed = (2.0 * df.max(1e-12 * (1.0 + fd.abs())) / lmin).sqrt();
            let gap = (&zb - &zd).amax();
            worst = worst.max(gap);
            assert!(gap <= 1.5 * allowed, "case {case}: |z_band - z_dense| {gap:.2e} > {allowed:.2e}");
            for (qi, v) in q.iter_mut().zip(rb.q_dot.iter().zip(&rd.q_dot)) {
                *qi += DT * 0.5 * (v.0 + v.1);
            }
        }
    }
    println!("band vs dense plans: largest |z_band - z_dense| {worst:.1e} rad, {skipped} of {count} cases infeasible");
    assert!(skipped * 2 <= count, "{skipped} of {count} cases were infeasible: at least half should compare");
}
