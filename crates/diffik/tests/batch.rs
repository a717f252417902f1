//! Batched forward kinematics and Jacobians equal the single calls, on the
//! calling thread (small batches) and in parallel (large ones); batched
//! control steps equal single controllers stepped alike, call after call.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{random_q, Rng, SEED};
use diffik::{robots, FrameId, Model, Reference};

/// Batch sizes on both sides of the parallel threshold (256).
const SIZES: [usize; 6] = [1, 2, 17, 255, 256, 1031];

fn random_batch(model: &Model, n: usize, rng: &mut Rng) -> Vec<f64> {
    (0..n).flat_map(|_| random_q(model, rng)).collect()
}

/// The single-call pose of `frame` as a row-major 4x4.
fn single_pose(model: &Model, q: &[f64], frame: FrameId) -> [f64; 16] {
    let mut data = model.data();
    let t = model.fk_frame(&mut data, q, frame).unwrap();
    let mut out = [0.0; 16];
    for r in 0..3 {
        for c in 0..3 {
            out[4 * r + c] = t.rotation[(r, c)];
        }
        out[4 * r + 3] = t.translation[r];
    }
    out[15] = 1.0;
    out
}

/// The single-call Jacobian of `frame`, row-major 6 x nv.
fn single_jacobian(model: &Model, q: &[f64], frame: FrameId, reference: Reference) -> Vec<f64> {
    let mut data = model.data();
    let j = model.frame_jacobian(&mut data, q, frame, reference).unwrap();
    (0..6).flat_map(|r| (0..j.ncols()).map(move |c| (r, c))).map(|(r, c)| j[(r, c)]).collect()
}

fn frames_to_check(model: &Model) -> Vec<FrameId> {
    let mut frames = vec![model.tip(), model.base()];
    if model.frames().len() > 3 {
        frames.push(model.frame_id(&model.frames()[2].name).unwrap());
    }
    frames
}

#[test]
fn batches_equal_single_calls() {
    let mut rng = Rng::new(SEED);
    for model in [robots::panda().unwrap(), robots::ur5().unwrap(), robots::planar3(0.5, 0.4, 0.3).unwrap()] {
        let (nq, nv) = (model.nq(), model.nv());
        for n in SIZES {
            let qs = random_batch(&model, n, &mut rng);
            for frame in frames_to_check(&model) {
                let mut poses = vec![f64::NAN; n * 16];
                model.fk_batch(&qs, frame, &mut poses).unwrap();
                for reference in [Reference::World, Reference::Body, Reference::Space] {
                    let mut jacs = vec![f64::NAN; n * 6 * nv];
                    model.jacobian_batch(&qs, frame, reference, &mut jacs).unwrap();
                    let mut poses2 = vec![f64::NAN; n * 16];
                    let mut jacs2 = vec![f64::NAN; n * 6 * nv];
                    model.fk_jacobian_batch(&qs, frame, reference, &mut poses2, &mut jacs2).unwrap();
                    for (i, q) in qs.chunks(nq).enumerate() {
                        let what = format!("{} n = {n} item {i} frame {} {reference:?}", model.name(), frame.index());
                        let pose = single_pose(&model, q, frame);
                        let jac = single_jacobian(&model, q, frame, reference);
                        // Same arithmetic, so bit-for-bit equal.
                        assert_eq!(&poses[16 * i..16 * (i + 1)], &pose[..], "{what}: fk_batch");
                        assert_eq!(&poses2[16 * i..16 * (i + 1)], &pose[..], "{what}: fk_jacobian_batch pose");
                        assert_eq!(&jacs[6 * nv * i..6 * nv * (i + 1)], &jac[..], "{what}: jacobian_batch");
                        assert_eq!(&jacs2[6 * nv * i..6 * nv * (i + 1)], &jac[..], "{what}: fk_jacobian_batch");
                    }
                }
            }
        }
    }
}

#[test]
fn batch_jacobians_are_row_major_six_by_nv() {
    let model = robots::planar2(1.0, 1.0).unwrap();
    let qs = [0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0];
    let mut jacs = [0.0; 2 * 12];
    model.jacobian_batch(&qs, model.tip(), Reference::World, &mut jacs).unwrap();
    // Stretched along x: v_y row is (l1 + l2, l2), w_z row is (1, 1).
    assert_eq!(&jacs[2..4], &[2.0, 1.0]);
    assert_eq!(&jacs[10..12], &[1.0, 1.0]);
    assert!(jacs[0..2].iter().all(|x| x.abs() < 1e-15));
    // Pointing along y: v_x row is (-2, -1).
    assert!((jacs[12] + 2.0).abs() < 1e-15 && (jacs[13] + 1.0).abs() < 1e-15);
    let mut poses = [0.0; 2 * 16];
    model.fk_batch(&qs, model.tip(), &mut poses).unwrap();
    assert_eq!(&poses[12..16], &[0.0, 0.0, 0.0, 1.0]);
    assert_eq!(poses[3], 2.0);
    assert!((poses[16 + 7] - 2.0).abs() < 1e-15, "second item's y translation");
}

#[test]
fn empty_batches_are_fine() {
    let model = robots::panda().unwrap();
    assert_eq!(model.check_batch(&[]).unwrap(), 0);
    model.fk_batch(&[], model.tip(), &mut []).unwrap();
    model.jacobian_batch(&[], model.tip(), Reference::World, &mut []).unwrap();
    model.fk_jacobian_batch(&[], model.tip(), Reference::Body, &mut [], &mut []).unwrap();
}

#[test]
fn batch_check_counts_configurations() {
    let model = robots::ur5().unwrap();
    let qs = model.random_configurations(300, 3).unwrap();
    assert_eq!(qs.len(), 300 * 6);
    assert_eq!(model.check_batch(&qs).unwrap(), 300);
    assert!(qs.chunks(6).all(|q| model.within_limits(q)));
    // Deterministic in the seed.
    assert_eq!(qs, model.random_configurations(300, 3).unwrap());
    assert_ne!(qs, model.random_configurations(300, 4).unwrap());
}

#[test]
fn a_model_is_shared_between_threads() {
    let model = robots::iiwa14().unwrap();
    let mut rng = Rng::new(SEED ^ 1);
    let qs = random_batch(&model, 64, &mut rng);
    let expected: Vec<[f64; 16]> = qs.chunks(7).map(|q| single_pose(&model, q, model.tip())).collect();
    std::thread::scope(|s| {
        for t in 0..4 {
            let (model, qs, expected) = (&model, &qs, &expected);
            s.spawn(move || {
                let mut data = model.data();
                for (i, q) in qs.chunks(7).enumerate().skip(t) {
                    let pose = model.fk(&mut data, q).unwrap();
                    assert_eq!(pose.translation[2], expected[i][11]);
                }
            });
        }
    });
}

// ---- batched control steps ----

use std::sync::Arc;

use diffik::collision::{CollisionModel, Shape};
use diffik::control::{
    step_batch, CartesianController, CollisionLimit, ControlOptions, Controller, FrameTask, Inverse, Law,
    MpcController, MpcOptions, PriorityController, QpController, QpLimit, QpOptions,
};
use diffik::SE3;
use nalgebra::Vector3;

const DT: f64 = 0.01;
/// Robots of a batch, and batched calls in a row.
const ROWS: usize = 5;
const CALLS: usize = 8;

fn ready(model: &Model, r: usize) -> Vec<f64> {
    let mut q = vec![0.1, -0.3, 0.0, -2.0, 0.0, 1.8, 0.78];
    q.truncate(model.nv());
    q[0] += 0.05 * r as f64;
    q[2] -= 0.03 * r as f64;
    q
}

/// Row `r`'s target at call `k`: 15 cm ahead of its start and moving on, with that twist.
fn row_target(start: &SE3, r: usize, k: usize) -> (SE3, [f64; 6]) {
    let speed = 0.05 * (1.0 + r as f64);
    let mut t = *start;
    t.translation += Vector3::new(0.15 + speed * DT * k as f64, 0.02 * r as f64, -0.05);
    (t, [speed, 0.0, 0.0, 0.0, 0.0, 0.0])
}

/// Steps `ROWS` clones of `controller` as a batch `CALLS` times in a row, and `ROWS` other clones one
/// by one alike, every robot following its own rates: the rates are bit for bit equal at every call.
/// Returns the rates of every call (`CALLS x ROWS x n`).
fn batch_equals_singles<C: Controller + Clone>(what: &str, controller: C) -> Vec<Vec<Vec<f64>>> {
    let model = controller.model().clone();
    let n = model.nv();
    let mut batch = vec![controller.clone(); ROWS];
    let mut singles = vec![controller; ROWS];
    let mut qs: Vec<Vec<f64>> = (0..ROWS).map(|r| ready(&model, r)).collect();
    let starts: Vec<SE3> = qs.iter().map(|q| model.fk(&mut model.data(), q).unwrap()).collect();
    let mut all = Vec::new();
    for k in 0..CALLS {
        let targets: Vec<(SE3, [f64; 6])> = (0..ROWS).map(|r| row_target(&starts[r], r, k)).collect();
        let flat: Vec<f64> = qs.concat();
        let twists: Vec<f64> = targets.iter().flat_map(|t| t.1).collect();
        let mut out = vec![f64::NAN; ROWS * n];
        step_batch(&mut batch, &flat, &|r| Ok(targets[r].0), &twists, DT, &mut out).unwrap();
        let mut rates = Vec::new();
        for (r, c) in singles.iter_mut().enumerate() {
            c.set_target(targets[r].0, nalgebra::Vector6::from_column_slice(&targets[r].1));
            let one = c.step(&qs[r], DT).unwrap().as_slice().to_vec();
            let got = &out[r * n..r * n + n];
            let same = one.iter().zip(got).all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "{what}: call {k}, row {r}: batch {got:?} against single {one:?}");
            for (q, v) in qs[r].iter_mut().zip(&one) {
                *q += DT * v;
            }
            rates.push(one);
        }
        all.push(rates);
    }
    all
}

fn panda() -> Arc<Model> {
    Arc::new(robots::panda().unwrap())
}

fn with_acceleration(model: &Model, a: f64) -> Vec<QpLimit> {
    let mut limits = QpLimit::defaults(model);
    limits.push(QpLimit::Acceleration { limits: vec![a; model.nv()] });
    limits
}

/// The largest joint acceleration over the calls, and the largest speed, of all rows.
fn acceleration_and_speed(rates: &[Vec<Vec<f64>>]) -> (f64, f64) {
    let (mut acc, mut speed) = (0.0f64, 0.0f64);
    for (k, call) in rates.iter().enumerate() {
        for (r, row) in call.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let before = if k == 0 { 0.0 } else { rates[k - 1][r][j] };
                acc = acc.max((v - before).abs() / DT);
                speed = speed.max(v.abs());
            }
        }
    }
    (acc, speed)
}

#[test]
fn a_batched_qp_keeps_each_robots_previous_rates() {
    let model = panda();
    let a = 5.0;
    let options = QpOptions { limits: with_acceleration(&model, a), ..QpOptions::defaults(&model).unwrap() };
    let rates = batch_equals_singles("QP + AccelerationLimit", QpController::new(model, options).unwrap());
    let (acc, speed) = acceleration_and_speed(&rates);
    println!("QP batch with a = {a} rad/s^2: largest acceleration {acc:.3} rad/s^2, largest speed {speed:.3} rad/s");
    assert!(acc <= a * (1.0 + 1e-9), "the acceleration limit is kept from call to call: {acc}");
    // a batch that forgot its rates at every call would stay within a dt = 0.05 rad/s of rest
    assert!(speed > 3.0 * a * DT, "the robots speed up over the calls: {speed}");
}

#[test]
fn a_batched_qp_with_a_collision_limit_equals_single_controllers() {
    let model = panda();
    let mut collision = CollisionModel::builtin(&model).unwrap();
    let start = model.fk(&mut model.data(), &ready(&model, 2)).unwrap();
    let ball = start.translation + Vector3::new(0.09, 0.0, -0.03);
    collision.add_obstacle("ball", Shape::sphere(0.03).unwrap(), SE3::from_translation(ball)).unwrap();
    let limit = CollisionLimit { collision, influence: 0.1, safety: 0.02, gain: 0.5 };
    let options = QpOptions {
        limits: with_acceleration(&model, 20.0),
        collision: Some(limit),
        ..QpOptions::defaults(&model).unwrap()
    };
    batch_equals_singles("QP + CollisionLimit", QpController::new(model, options).unwrap());
}

#[test]
fn batched_clik_and_task_priority_equal_single_controllers() {
    let model = panda();
    let clik = CartesianController::new(model.clone(), Law::Clik, ControlOptions::default()).unwrap();
    batch_equals_singles("CLIK", clik);
    let q = ready(&model, 0);
    let tip = FrameTask::new(model.tip(), model.fk(&mut model.data(), &q).unwrap(), 5.0);
    let elbow_id = model.frame_id("panda_link4").unwrap();
    let mut elbow_target = model.fk_frame(&mut model.data(), &q, elbow_id).unwrap();
    elbow_target.translation.z += 0.05;
    let elbow = FrameTask::new(elbow_id, elbow_target, 5.0);
    let priority =
        PriorityController::new(model.clone(), vec![tip, elbow], Inverse::default(), Some(vec![0.5; 7])).unwrap();
    batch_equals_singles("TaskPriority", priority);
}

#[test]
fn a_batched_mpc_keeps_each_robots_plan_and_warm_start() {
    let model = panda();
    for (horizon, what) in [(12, "MPC (band solver)"), (5, "MPC (dense solver)")] {
        let options = MpcOptions {
            horizon,
            dt: DT,
            limits: with_acceleration(&model, 10.0),
            ..MpcOptions::defaults(&model).unwrap()
        };
        let rates = batch_equals_singles(what, MpcController::new(model.clone(), options).unwrap());
        let (acc, speed) = acceleration_and_speed(&rates);
        println!("{what}: largest acceleration {acc:.3} rad/s^2, largest speed {speed:.3} rad/s");
        assert!(acc <= 10.0 * (1.0 + 1e-9) && speed > 3.0 * 10.0 * DT, "{what}: {acc} {speed}");
    }
}

#[test]
fn a_batch_needs_one_controller_per_row() {
    let model = panda();
    let mut cs = vec![CartesianController::new(model.clone(), Law::Clik, ControlOptions::default()).unwrap(); 2];
    let q = [ready(&model, 0), ready(&model, 1), ready(&model, 2)].concat();
    let target = model.fk(&mut model.data(), &ready(&model, 0)).unwrap();
    let mut out = vec![0.0; 3 * 7];
    let err = step_batch(&mut cs, &q, &|_| Ok(target), &[], DT, &mut out).unwrap_err();
    assert!(err.to_string().contains("one row per controller"), "{err}");
    step_batch(&mut [] as &mut [CartesianController], &[], &|_| Ok(target), &[], DT, &mut []).unwrap();
}

#[test]
fn an_mpc_refuses_a_period_other_than_its_own() {
    let model = panda();
    let mut mpc = MpcController::with_defaults(model.clone()).unwrap();
    let built = mpc.dt();
    let q = ready(&model, 0);
    mpc.set_target(model.fk(&mut model.data(), &q).unwrap(), nalgebra::Vector6::zeros());
    for dt in [built / 10.0, 2.0 * built, built * (1.0 + 1e-7)] {
        let err = mpc.step(&q, dt).unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, diffik::Error::InvalidParameter { .. }), "{text}");
        assert!(text.contains("built with dt=0.01 s") && text.contains("control period"), "{text}");
    }
    // its own period, to rounding
    mpc.step(&q, built * (1.0 + 1e-12)).unwrap();
    mpc.step(&q, built).unwrap();
}
