//! Strict task priority: a lower level never changes a higher level's task
//! velocity, whether it is dependent on the higher ones (a frame rigid on
//! the same link, copies of one task), nearly dependent (a frame 1e-9 m from
//! the first), or independent; against the textbook recursion in the scaled
//! coordinates of the weighted inverse, computed here with nalgebra's SVD.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::sync::Arc;

use diffik::control::{
    CartesianController, ControlOptions, Controller, FrameTask, Inverse, Law, PriorityController, TaskMask,
};
use diffik::{robots, FrameId, JointKind, Limits, Model, ModelBuilder, Reference, SE3};
use nalgebra::{DMatrix, DVector, Vector3, Vector6};

const Q: [f64; 7] = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8];
const DT: f64 = 0.01;

/// The Panda with a frame `near` 1e-9 m from `panda_link8` (rigid on the same link).
fn panda() -> Arc<Model> {
    let m = robots::panda().unwrap();
    let near = m.with_tool("near", SE3::from_xyz_rpy([1e-9, 0.0, 0.0], [0.0; 3])).unwrap();
    Arc::new(near.with_tip("panda_link8").unwrap())
}

fn inverses() -> Vec<Inverse> {
    vec![
        Inverse::Pinv { rcond: 1e-10 },
        Inverse::Dls { damping: 0.05 },
        Inverse::Adaptive { threshold: 0.05, lambda_max: 0.05 },
        Inverse::Selective { gamma_max: std::f64::consts::FRAC_PI_4 },
        Inverse::Weighted { joint_weights: vec![1.0, 2.0, 0.5, 4.0, 1.0, 3.0, 0.7] },
    ]
}

fn unlimited() -> Option<Vec<f64>> {
    Some(vec![f64::INFINITY; 7])
}

fn rows(model: &Model, q: &[f64], frame: FrameId, mask: &TaskMask) -> DMatrix<f64> {
    let mut data = model.data();
    let j = model.frame_jacobian(&mut data, q, frame, Reference::World).unwrap();
    let picked: Vec<usize> = (0..6).filter(|&i| mask.0[i]).collect();
    DMatrix::from_fn(picked.len(), j.ncols(), |r, c| j[(picked[r], c)])
}

fn task_velocity(model: &Model, q: &[f64], task: &FrameTask, q_dot: &DVector<f64>) -> DVector<f64> {
    rows(model, q, task.frame, &task.mask) * q_dot
}

fn solve(model: &Arc<Model>, tasks: &[FrameTask], inverse: &Inverse, limits: Option<Vec<f64>>) -> DVector<f64> {
    let mut c = PriorityController::new(model.clone(), tasks.to_vec(), inverse.clone(), limits).unwrap();
    let q_dot = c.solve(&Q, DT).unwrap().q_dot.clone();
    assert!(q_dot.iter().all(|v| v.is_finite()), "{}: {q_dot}", inverse.name());
    q_dot
}

fn frame_task(model: &Model, frame: &str, mask: &str, offset: [f64; 3]) -> FrameTask {
    let id = model.frame_id(frame).unwrap();
    let mut data = model.data();
    let mut target = model.fk_frame(&mut data, &Q, id).unwrap();
    target.translation += Vector3::from(offset);
    FrameTask { mask: TaskMask::parse(mask).unwrap(), ..FrameTask::new(id, target, 5.0) }
}

/// The top task's velocity with `lower` below it, against the top task alone.
fn top_deviation(model: &Arc<Model>, top: &FrameTask, lower: &[FrameTask], inverse: &Inverse) -> (f64, f64) {
    let alone = solve(model, std::slice::from_ref(top), inverse, unlimited());
    let mut tasks = vec![top.clone()];
    tasks.extend_from_slice(lower);
    let with = solve(model, &tasks, inverse, unlimited());
    let (a, b) = (task_velocity(model, &Q, top, &alone), task_velocity(model, &Q, top, &with));
    ((a - b).amax(), with.amax())
}

#[test]
fn the_top_level_is_the_single_task_controller() {
    let model = panda();
    let top = frame_task(&model, "panda_link8", "pose", [0.05, 0.0, 0.0]);
    for inverse in inverses() {
        let options = ControlOptions { inverse: inverse.clone(), velocity_limits: unlimited(), ..Default::default() };
        let mut single =
            CartesianController::new(model.clone(), Law::Clik, ControlOptions { gain: [5.0; 6], ..options }).unwrap();
        single.set_target(top.target, Vector6::zeros());
        let want = single.solve(&Q, DT).unwrap().q_dot.clone();
        let got = solve(&model, std::slice::from_ref(&top), &inverse, unlimited());
        let (a, b) = (task_velocity(&model, &Q, &top, &want), task_velocity(&model, &Q, &top, &got));
        assert!((&a - &b).amax() < 1e-9, "{}: {a} vs {b}", inverse.name());
        assert!((want - got).amax() < 1e-8, "{}: rates differ", inverse.name());
    }
}

#[test]
fn a_dependent_lower_task_leaves_the_top_task_alone() {
    let model = panda();
    let top = frame_task(&model, "panda_link8", "pose", [0.05, 0.0, 0.0]);
    // the hand is rigid on link 8: its task is all in the top task's directions
    let hand = frame_task(&model, "panda_hand", "pose", [0.0, 0.0, -0.02]);
    let near = frame_task(&model, "near", "pose", [0.0, 0.0, -0.02]);
    for inverse in inverses() {
        for lower in [&hand, &near] {
            let (dev, rate) = top_deviation(&model, &top, std::slice::from_ref(lower), &inverse);
            println!("{:>9} dependent: top task off by {dev:.1e}, largest rate {rate:.3}", inverse.name());
            assert!(dev < 1e-9, "{}: {dev}", inverse.name());
            assert!(rate < 10.0, "{}: {rate}", inverse.name());
        }
    }
}

#[test]
fn copies_of_the_top_task_change_nothing() {
    let model = panda();
    let top = frame_task(&model, "panda_link8", "pose", [0.05, 0.0, 0.0]);
    for inverse in inverses() {
        for copies in [2usize, 3, 50] {
            let (dev, rate) = top_deviation(&model, &top, &vec![top.clone(); copies - 1], &inverse);
            println!("{:>9} x{copies}: top task off by {dev:.1e}, largest rate {rate:.3}", inverse.name());
            assert!(dev < 1e-9, "{} with {copies} copies: {dev}", inverse.name());
        }
    }
}

#[test]
fn a_nearly_dependent_lower_task_leaves_the_top_task_alone() {
    let model = panda();
    // position of link 8 first; the frame 1e-9 m away can differ from it only
    // by turning link 8 about it, with singular values of 1e-9
    let top = frame_task(&model, "panda_link8", "position", [0.05, 0.0, 0.0]);
    for mask in ["position", "pose"] {
        let near = frame_task(&model, "near", mask, [0.0, 0.0, -0.02]);
        for inverse in inverses() {
            let (dev, rate) = top_deviation(&model, &top, std::slice::from_ref(&near), &inverse);
            println!(
                "{:>9} nearly dependent {mask}: top task off by {dev:.1e}, largest rate {rate:.3e}",
                inverse.name()
            );
            // an undamped inverse solves the 1e-9 directions at rates of 1e7 and more:
            // the top task then holds to the rounding of those rates
            assert!(dev < 1e-9 + 1e-15 * rate, "{}: {dev} at rates {rate}", inverse.name());
        }
    }
}

#[test]
fn speed_limits_scale_every_level_alike() {
    let model = panda();
    let top = frame_task(&model, "panda_link8", "pose", [0.05, 0.0, 0.0]);
    let elbow = frame_task(&model, "panda_link4", "position", [0.0, 0.0, 0.3]);
    let tasks = [top.clone(), elbow.clone()];
    for inverse in inverses() {
        let free = solve(&model, &tasks, &inverse, unlimited());
        let mut c =
            PriorityController::new(model.clone(), tasks.to_vec(), inverse.clone(), Some(vec![0.1; 7])).unwrap();
        let r = c.solve(&Q, DT).unwrap();
        assert!(r.scale < 1.0 && r.q_dot.amax() <= 0.1 + 1e-15, "{}: {}", inverse.name(), r.scale);
        // each task's velocity is the unlimited one times the same factor
        for t in &tasks {
            let (a, b) = (task_velocity(&model, &Q, t, &free), task_velocity(&model, &Q, t, &r.q_dot));
            assert!((a * r.scale - b).amax() < 1e-9, "{}", inverse.name());
        }
    }
}

/// The textbook recursion in the coordinates `x = W^(1/2) q_dot`:
/// `x += A^+ (v - Jt x)`, `P -= A^+ A` with `Jt = J W^(-1/2)`, `A = Jt P`,
/// and `A^+ = V L^-1 V^T A^T` from nalgebra's symmetric eigen-decomposition
/// `A^T A = V L V^T`, eigenvalues below `(1e-7 sigma_max(Jt))^2` cut (nalgebra's
/// SVD of these rank-deficient matrices is off by 1e-5). `None` when a kept
/// singular value is below `1e-4 sigma_max(Jt)`, where this route loses digits.
fn reference(jacobians: &[DMatrix<f64>], velocities: &[DVector<f64>], w: &[f64]) -> Option<DVector<f64>> {
    let n = w.len();
    let s = DVector::from_iterator(n, w.iter().map(|w| 1.0 / w.sqrt()));
    let (mut p, mut x) = (DMatrix::<f64>::identity(n, n), DVector::<f64>::zeros(n));
    for (j, v) in jacobians.iter().zip(velocities) {
        let jt = j * DMatrix::from_diagonal(&s);
        let top = (jt.transpose() * &jt).symmetric_eigen().eigenvalues.max().max(0.0);
        let a = &jt * &p;
        let eig = (a.transpose() * &a).symmetric_eigen();
        let mut inv = DMatrix::<f64>::zeros(n, n);
        for (i, &l) in eig.eigenvalues.iter().enumerate() {
            if l > 1e-14 * top {
                if l < 1e-8 * top {
                    return None;
                }
                let vi = eig.eigenvectors.column(i);
                inv += vi * vi.transpose() / l;
            }
        }
        let a_pinv = inv * a.transpose();
        x += &a_pinv * (v - &jt * &x);
        p -= &a_pinv * &a;
    }
    Some(x.component_mul(&s))
}

#[test]
fn random_chains_match_the_textbook_recursion_and_keep_every_level() {
    let model = panda();
    // no `near`: with it, chains hold 1e-9 singular values (the test above), ill-conditioned to compare
    let frames = ["panda_link8", "panda_link4", "panda_link6", "panda_hand", "panda_link3"];
    let masks = ["pose", "position", "orientation"];
    let mut rng = common::Rng::new(common::SEED ^ 0x9A10);
    let (mut worst, mut compared) = ((0.0f64, 0.0f64), 0);
    for case in 0..common::cases() {
        let q = common::random_q(&model, &mut rng);
        let count = 2 + (rng.next_u64() % 4) as usize;
        let mut tasks = Vec::new();
        for _ in 0..count {
            let frame = model.frame_id(frames[(rng.next_u64() % frames.len() as u64) as usize]).unwrap();
            let mask = TaskMask::parse(masks[(rng.next_u64() % 3) as usize]).unwrap();
            // open loop: the task velocity is the target twist
            let twist = Vector6::from_iterator((0..6).map(|_| rng.uniform(-1.0, 1.0)));
            tasks.push(FrameTask { mask, target_twist: twist, ..FrameTask::new(frame, SE3::identity(), 0.0) });
        }
        let jacobians: Vec<_> = tasks.iter().map(|t| rows(&model, &q, t.frame, &t.mask)).collect();
        let velocities: Vec<DVector<f64>> = tasks
            .iter()
            .map(|t| DVector::from_iterator(t.mask.rows(), (0..6).filter(|&i| t.mask.0[i]).map(|i| t.target_twist[i])))
            .collect();
        let weights = if case % 2 == 0 { vec![1.0; 7] } else { rng.vec(7, 0.2, 5.0) };
        let inverse = if case % 2 == 0 {
            Inverse::Pinv { rcond: 1e-10 }
        } else {
            Inverse::Weighted { joint_weights: weights.clone() }
        };
        // every prefix of the chain: a level's velocity does not change as levels are added below it
        let mut before: Vec<DVector<f64>> = Vec::new();
        for levels in 1..=count {
            let mut c =
                PriorityController::new(model.clone(), tasks[..levels].to_vec(), inverse.clone(), unlimited()).unwrap();
            let got = c.solve(&q, DT).unwrap().q_dot.clone();
            assert!(got.iter().all(|v| v.is_finite()));
            let velocity = &jacobians[levels - 1] * &got;
            // the levels above were solved alone; they keep their velocities
            let size = 1.0 + got.amax();
            for (k, v) in before.iter().enumerate() {
                let dev = (&jacobians[k] * &got - v).amax();
                worst.1 = worst.1.max(dev / size);
                assert!(dev < 1e-9 * size, "case {case}: level {k} moved by {dev} when level {levels} was added");
            }
            if let Some(want) = reference(&jacobians[..levels], &velocities[..levels], &weights) {
                let err = (&got - &want).amax() / (1.0 + want.amax());
                worst.0 = worst.0.max(err);
                compared += 1;
                assert!(err < 1e-6, "case {case}, {levels} levels: {got} vs {want}");
            }
            before.push(velocity);
        }
    }
    println!("{compared} chains against the reference: rates within {:.1e}, levels kept to {:.1e}", worst.0, worst.1);
    assert!(compared >= common::cases(), "too few well-conditioned chains: {compared}");
}

/// Three prismatic joints whose world x and y rows are `[1, 1, 0] / sqrt 2`
/// and `[1, 0, 0] / sqrt 2`.
fn three_sliders() -> Arc<Model> {
    let mut b = ModelBuilder::new("sliders", "base");
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let axes = [[h, h, 0.0], [h, 0.0, h], [0.0, 0.0, 1.0]];
    let mut parent = "base".to_string();
    for (i, axis) in axes.iter().enumerate() {
        let child = format!("l{i}");
        b.joint(
            &format!("j{i}"),
            JointKind::Prismatic,
            &parent,
            &child,
            SE3::identity(),
            *axis,
            Limits::position(-1.0, 1.0),
        )
        .unwrap();
        parent = child;
    }
    Arc::new(b.build(&parent).unwrap())
}

#[test]
fn the_weighted_inverse_projects_in_its_own_metric() {
    // J1 = [1, 1, 0] / sqrt 2 held still, J2 = [1, 0, 0] / sqrt 2 at 1 / sqrt 2, w = [1, 4, 1]:
    // in x = W^(1/2) q_dot, P1 J2 gives q_dot = [1, -1, 0] (an unweighted P1 gave [1.6, -0.4, 0])
    let model = three_sliders();
    let tip = model.tip();
    let mask = |i: usize| TaskMask::new(std::array::from_fn(|k| k == i)).unwrap();
    let level1 = FrameTask { mask: mask(0), ..FrameTask::new(tip, SE3::identity(), 0.0) };
    let mut twist = Vector6::zeros();
    twist[1] = std::f64::consts::FRAC_1_SQRT_2;
    let level2 = FrameTask { mask: mask(1), target_twist: twist, ..FrameTask::new(tip, SE3::identity(), 0.0) };
    let inverse = Inverse::Weighted { joint_weights: vec![1.0, 4.0, 1.0] };
    let mut c = PriorityController::new(model, vec![level1, level2], inverse, Some(vec![f64::INFINITY; 3])).unwrap();
    let q_dot = c.solve(&[0.0; 3], DT).unwrap().q_dot.clone();
    assert!((&q_dot - DVector::from_vec(vec![1.0, -1.0, 0.0])).amax() < 1e-12, "{q_dot}");
}
