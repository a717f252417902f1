//! FK -> IK round trips on every built-in robot, the three iterations,
//! determinism (seeds, thread counts) and the Modern Robotics IKinBody example.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{builtins, cases, random_q, se3_from_rows, Rng, SEED};
use diffik::ik::{pose_error, IkMethod, IkOptions, IkResult, IkStatus, POSITION_ONLY};
use diffik::spatial::angle_between;
use diffik::{robots, Model, Reference, ScrewAxis, SE3};

/// Targets per robot: `DIFFIK_PROPTEST_CASES` times ten (200 by default).
fn targets_per_robot() -> usize {
    10 * cases()
}

/// Deterministic options: no wall-time limit, so results depend on the seed alone.
fn options() -> IkOptions {
    IkOptions { max_time: None, ..IkOptions::default() }
}

/// Position and rotation error of `q` from an independent FK call.
fn errors(model: &Model, q: &[f64], target: &SE3) -> (f64, f64) {
    let mut data = model.data();
    let pose = model.fk(&mut data, q).unwrap();
    ((pose.translation - target.translation).norm(), angle_between(&pose.rotation, &target.rotation))
}

fn same(a: &IkResult, b: &IkResult) -> bool {
    a.q == b.q && a.status == b.status && a.iterations == b.iterations && a.restarts == b.restarts
}

/// From random guesses (a separate draw from the targets' configurations),
/// the seed set below solves every target of every built-in robot at the
/// default count (200 per robot, 1600 in all). Larger counts
/// (`DIFFIK_PROPTEST_CASES`) are held to 99.8 %: with PUMA 560's limits a
/// rare target defeats every restart (about 1 in 4000 here).
#[test]
fn fk_ik_round_trips_on_every_built_in_robot() {
    let n = targets_per_robot();
    let opts = options();
    for (robot_index, model) in builtins().iter().enumerate() {
        let mut rng = Rng::new(SEED ^ robot_index as u64);
        let mut data = model.data();
        let mut failures = Vec::new();
        for case in 0..n {
            let q_true = random_q(model, &mut rng);
            let q0 = random_q(model, &mut rng);
            let target = model.fk(&mut data, &q_true).unwrap();
            let r = model.ik(&target, Some(&q0), &opts).unwrap();
            assert!(model.within_limits(&r.q), "{}: case {case} left the limits: {:?}", model.name(), r.q);
            assert!(r.q.iter().all(|v| v.is_finite()));
            let (dp, dr) = errors(model, &r.q, &target);
            assert!((dp - r.position_error).abs() < 1e-9 && (dr - r.rotation_error).abs() < 1e-9);
            if r.success {
                assert!(
                    dp <= 1e-6 && dr <= 1e-6,
                    "{}: case {case} claims success at {dp:e} m, {dr:e} rad",
                    model.name()
                );
            } else {
                failures.push((case, r.status, dp, dr));
            }
        }
        let allowed = if n <= 200 { 0 } else { n / 500 };
        assert!(
            failures.len() <= allowed,
            "{}: {} of {n} round trips failed (allowed {allowed}): {failures:?}",
            model.name(),
            failures.len()
        );
    }
}

#[test]
fn success_implies_the_protocol_thresholds_with_margin() {
    // The default tolerances (1e-6) and the polishing steps put solutions far
    // inside the benchmark's 1e-5 m / 1e-4 rad.
    let model = robots::panda().unwrap();
    let mut rng = Rng::new(SEED);
    let mut data = model.data();
    let mut worst: (f64, f64) = (0.0, 0.0);
    for _ in 0..targets_per_robot() {
        let target = model.fk(&mut data, &random_q(&model, &mut rng)).unwrap();
        let r = model.ik(&target, Some(&random_q(&model, &mut rng)), &options()).unwrap();
        assert!(r.success);
        worst = (worst.0.max(r.position_error), worst.1.max(r.rotation_error));
    }
    assert!(worst.0 < 1e-6 && worst.1 < 1e-6, "worst errors {worst:?}");
}

#[test]
fn the_three_iterations_converge_from_nearby_starts() {
    let model = robots::three_link(1.0, 1.0, 1.0).unwrap();
    let mut rng = Rng::new(SEED);
    let mut data = model.data();
    let mut slow_transpose = Vec::new();
    for method in [IkMethod::LevenbergMarquardt, IkMethod::Newton, IkMethod::Transpose] {
        let mut opts = IkOptions { weights: POSITION_ONLY, max_time: None, ..IkOptions::for_method(method) };
        opts.max_restarts = 20;
        if method == IkMethod::Transpose {
            // Linear convergence: a looser tolerance within its 2000 iterations.
            opts.position_tolerance = 1e-3;
        }
        for case in 0..cases() {
            let q_true = random_q(&model, &mut rng);
            let q0: Vec<f64> = q_true.iter().map(|v| v + rng.uniform(-0.3, 0.3)).collect();
            let q0: Vec<f64> = q0.iter().zip(model.joints()).map(|(v, j)| v.clamp(j.lower, j.upper)).collect();
            let target = model.fk(&mut data, &q_true).unwrap();
            let r = model.ik(&target, Some(&q0), &opts).unwrap();
            if method == IkMethod::Transpose && !r.success {
                // J^T e vanishes along the lost direction, so the transpose
                // iteration crawls near the stretched elbow (q3 = 0): seen in
                // 11 of 2000 cases, each stuck at |q3| < 0.1 about 1e-3 m away.
                assert!(r.q[2].abs() < 0.2, "case {case}: stuck away from the elbow singularity: {r:?}");
                slow_transpose.push((case, r));
                continue;
            }
            assert!(r.success, "{}: case {case}: {r:?}", method.name());
            assert!(r.position_error <= opts.position_tolerance);
        }
    }
    assert!(slow_transpose.len() <= cases() / 100, "{slow_transpose:?}");
}

#[test]
fn one_newton_iteration_is_the_pseudo_inverse_step_of_the_notes() {
    // dx = x "-" x0 with the SO(3) log, dq = J^+ dx, q = q0 + dq: compared
    // with an SVD pseudo-inverse, on the 6-joint UR5 and the 7-joint Panda.
    let mut rng = Rng::new(SEED);
    for model in [robots::ur5().unwrap(), robots::panda().unwrap()] {
        let mut data = model.data();
        for _ in 0..cases().min(10) {
            let q0 = random_q(&model, &mut rng);
            let q1: Vec<f64> = q0.iter().map(|v| v + rng.uniform(-0.05, 0.05)).collect();
            if !model.within_limits(&q1) {
                continue;
            }
            let target = model.fk(&mut data, &q1).unwrap();
            let x0 = model.fk(&mut data, &q0).unwrap();
            let dx = nalgebra::DVector::from_column_slice(pose_error(&x0, &target).as_slice());
            let j = model.jacobian(&mut data, &q0, Reference::World).unwrap();
            let j = nalgebra::DMatrix::from_column_slice(6, model.nq(), j.as_slice());
            let dq = j.pseudo_inverse(1e-12).unwrap() * dx;
            let opts = IkOptions {
                max_iterations: 1,
                max_restarts: 0,
                max_time: None,
                polish: false,
                stall_window: 0,
                limit_avoidance: 0.0,
                ..IkOptions::for_method(IkMethod::Newton)
            };
            let r = model.ik(&target, Some(&q0), &opts).unwrap();
            assert_eq!(r.iterations, 1);
            let expected: Vec<f64> = q0.iter().zip(dq.iter()).map(|(a, b)| a + b).collect();
            if model.within_limits(&expected) {
                for (got, want) in r.q.iter().zip(&expected) {
                    assert!((got - want).abs() < 1e-10, "{}: {:?} vs {expected:?}", model.name(), r.q);
                }
            }
        }
    }
}

#[test]
fn newton_stops_when_the_step_is_shorter_than_epsilon() {
    // The notes' stop ||dq|| < epsilon: planar3 cannot leave its plane, so a
    // target 0.1 m above it is never within tolerance; Newton-Raphson
    // converges quadratically in the plane until the step is below epsilon.
    let model = robots::planar3(1.0, 1.0, 1.0).unwrap();
    let mut data = model.data();
    let mut target = model.fk(&mut data, &[0.4, 0.7, -0.9]).unwrap();
    target.translation.z += 0.1;
    let opts = IkOptions {
        weights: POSITION_ONLY,
        max_restarts: 0,
        max_time: None,
        step_tolerance: 1e-12,
        stall_window: 0,
        ..IkOptions::for_method(IkMethod::Newton)
    };
    let r = model.ik(&target, Some(&[0.5, 0.6, -0.8]), &opts).unwrap();
    assert_eq!(r.status, IkStatus::Stalled, "{r:?}");
    assert!(r.iterations < 15, "{r:?}");
    // The in-plane error is gone; the 0.1 m out of the plane remains.
    assert!((r.position_error - 0.1).abs() < 1e-12, "{r:?}");
}

#[test]
fn an_unreachable_target_returns_the_best_configuration_without_nan() {
    // 0.5 m beyond the reach of the planar 2-link arm: the damped iteration
    // stretches the arm towards the target, the best it can do.
    let arm = robots::planar2(1.0, 1.0).unwrap();
    let far = SE3::from_translation(nalgebra::Vector3::new(2.5, 0.0, 0.0));
    let opts = IkOptions { weights: POSITION_ONLY, max_restarts: 3, max_time: None, ..IkOptions::default() };
    let r = arm.ik(&far, Some(&[0.3, 0.4]), &opts).unwrap();
    assert!(!r.success && r.status != IkStatus::Converged);
    assert!(r.q.iter().all(|v| v.is_finite()) && r.position_error.is_finite());
    // Convergence to a boundary singularity is slow; stall detection stops
    // it close to the stretched arm.
    assert!((r.position_error - 0.5).abs() < 1e-3, "{r:?}");
    assert!(r.q[1].abs() < 0.05 && r.q[0].abs() < 0.05, "{r:?}");
    for method in [IkMethod::Newton, IkMethod::Transpose] {
        let o = IkOptions { weights: POSITION_ONLY, max_restarts: 2, max_time: None, ..IkOptions::for_method(method) };
        let r = arm.ik(&far, Some(&[0.3, 0.4]), &o).unwrap();
        assert!(!r.success && r.q.iter().all(|v| v.is_finite()) && r.position_error.is_finite(), "{r:?}");
        // The best configuration is never worse than the start (1.22 m away).
        assert!(r.position_error < 1.2, "{}: {r:?}", method.name());
    }
}

#[test]
fn results_depend_on_the_seed_alone() {
    let model = robots::panda().unwrap();
    let mut rng = Rng::new(SEED);
    let mut data = model.data();
    let opts = options();
    for _ in 0..cases() {
        let target = model.fk(&mut data, &random_q(&model, &mut rng)).unwrap();
        let q0 = random_q(&model, &mut rng);
        let a = model.ik(&target, Some(&q0), &opts).unwrap();
        let b = model.ik(&target, Some(&q0), &opts).unwrap();
        assert!(same(&a, &b));
    }
    // The first restarts start from the model's pose library, nearest the
    // target first, whatever the seed: with no more of them, another seed
    // gives the same answer.
    let other = IkOptions { seed: 7, ..opts.clone() };
    let mut restarted = 0;
    for _ in 0..cases().max(20) {
        let target = model.fk(&mut data, &random_q(&model, &mut rng)).unwrap();
        let q0 = random_q(&model, &mut rng);
        let a = model.ik(&target, Some(&q0), &opts).unwrap();
        if a.restarts > 0 && a.restarts <= 10 {
            restarted += 1;
            assert!(same(&a, &model.ik(&target, Some(&q0), &other).unwrap()), "{a:?}");
        }
    }
    assert!(restarted > 0);
    // After the library's restarts every restart is a draw from the seed:
    // on targets out of reach (all 16 attempts fail), somewhere the path differs.
    let long = IkOptions { max_restarts: 15, ..opts.clone() };
    let long_other = IkOptions { seed: 7, ..long.clone() };
    let differs = (0..cases().max(20)).any(|_| {
        let mut target = model.fk(&mut data, &random_q(&model, &mut rng)).unwrap();
        target.translation.x += 2.0;
        let q0 = random_q(&model, &mut rng);
        let a = model.ik(&target, Some(&q0), &long).unwrap();
        let b = model.ik(&target, Some(&q0), &long_other).unwrap();
        assert!(!a.success && a.restarts == 15, "{a:?}");
        !same(&a, &b)
    });
    assert!(differs);
}

#[test]
fn batches_equal_single_solves_whatever_the_thread_count() {
    let model = robots::panda().unwrap();
    let n = 64.max(cases());
    let configurations = model.random_configurations(n, 11).unwrap();
    let guesses = model.random_configurations(n, 12).unwrap();
    let mut data = model.data();
    let targets: Vec<SE3> = configurations.chunks(7).map(|q| model.fk(&mut data, q).unwrap()).collect();
    let opts = IkOptions { seed: 40, ..options() };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| model.ik_batch(&targets, Some(&guesses), &opts).unwrap())
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one.len(), n);
    let mut failures = Vec::new();
    for (i, (a, b)) in one.iter().zip(&two).enumerate() {
        assert!(same(a, b), "item {i} differs between 1 and 2 threads");
        // Item i is the single solve with seed + i.
        let single = model
            .ik(&targets[i], Some(&guesses[7 * i..7 * i + 7]), &IkOptions { seed: 40 + i as u64, ..opts.clone() })
            .unwrap();
        assert!(same(a, &single), "item {i} differs from its single solve");
        if !a.success {
            failures.push(i);
        }
    }
    // The solve rate of this set: all of the default 64; seen 1 failure in 2000.
    assert!(failures.len() <= n / 1000, "failed items {failures:?}");
    // A shared start and no start at all.
    let shared = model.ik_batch(&targets[..3], Some(&guesses[..7]), &opts).unwrap();
    let neutral = model.ik_batch(&targets[..3], None, &opts).unwrap();
    for i in 0..3 {
        let s = model.ik(&targets[i], Some(&guesses[..7]), &IkOptions { seed: 40 + i as u64, ..opts.clone() }).unwrap();
        assert!(same(&shared[i], &s));
        let z = model.ik(&targets[i], None, &IkOptions { seed: 40 + i as u64, ..opts.clone() }).unwrap();
        assert!(same(&neutral[i], &z));
    }
    assert!(model.ik_batch(&[], None, &opts).unwrap().is_empty());
}

#[test]
fn alternating_models_on_one_thread_give_the_results_of_a_fresh_thread() {
    // Single solves reuse the thread's workspace across models of the same size.
    let panda = robots::panda().unwrap();
    let iiwa = robots::iiwa14().unwrap();
    let mut rng = Rng::new(SEED);
    let mut problems = Vec::new();
    for model in [&panda, &iiwa, &panda, &iiwa] {
        let mut data = model.data();
        let target = model.fk(&mut data, &random_q(model, &mut rng)).unwrap();
        problems.push((target, random_q(model, &mut rng)));
    }
    let models = [&panda, &iiwa, &panda, &iiwa];
    let here: Vec<IkResult> =
        models.iter().zip(&problems).map(|(m, (t, q0))| m.ik(t, Some(q0), &options()).unwrap()).collect();
    for (i, (m, (t, q0))) in models.iter().zip(&problems).enumerate() {
        let fresh = std::thread::scope(|s| s.spawn(|| m.ik(t, Some(q0), &options()).unwrap()).join().unwrap());
        assert!(same(&here[i], &fresh), "problem {i}");
        assert!(fresh.success);
    }
}

#[test]
fn prefer_nearest_returns_the_converged_solution_closest_to_q0() {
    // UR5: isolated solutions (up to eight, and whole-turn shifts of the
    // joints with +-2 pi ranges), so the nearest one is well defined.
    let model = robots::ur5().unwrap();
    let mut rng = Rng::new(SEED);
    let mut data = model.data();
    let d = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>();
    for case in 0..cases().min(10) {
        let q_true = random_q(&model, &mut rng);
        let target = model.fk(&mut data, &q_true).unwrap();
        let q0: Vec<f64> = q_true
            .iter()
            .zip(model.joints())
            .map(|(v, j)| (v + rng.uniform(-0.05, 0.05)).clamp(j.lower, j.upper))
            .collect();
        let opts = IkOptions { prefer_nearest: true, max_restarts: 20, ..options() };
        let r = model.ik(&target, Some(&q0), &opts).unwrap();
        assert!(r.success);
        assert_eq!(r.restarts, 20, "prefer_nearest searches the whole budget");
        assert!(d(&r.q, &q0) <= d(&q_true, &q0) + 1e-9, "case {case}: {} > {}", d(&r.q, &q0), d(&q_true, &q0));
        // Without it, the first solution found is returned, here from q0 as well.
        let first = model.ik(&target, Some(&q0), &options()).unwrap();
        assert_eq!(first.restarts, 0);
    }
    // From a start far from every solution, the nearest of many differs
    // from the first found for some target.
    let improved = (0..cases().max(10)).any(|_| {
        let target = model.fk(&mut data, &random_q(&model, &mut rng)).unwrap();
        let q0 = random_q(&model, &mut rng);
        let near =
            model.ik(&target, Some(&q0), &IkOptions { prefer_nearest: true, max_restarts: 30, ..options() }).unwrap();
        let first = model.ik(&target, Some(&q0), &IkOptions { max_restarts: 30, ..options() }).unwrap();
        assert!(d(&near.q, &q0) <= d(&first.q, &q0) + 1e-12);
        d(&near.q, &q0) < d(&first.q, &q0) - 1e-6
    });
    assert!(improved);
}

#[test]
fn prefer_nearest_pulls_a_redundant_arm_towards_q0() {
    // Panda: a continuum of solutions; with prefer_nearest the null space
    // pulls towards q0, so the answer is nearer q0 than the first found
    // without it and about as near as the configuration the target came from.
    let model = robots::panda().unwrap();
    let mut rng = Rng::new(SEED);
    let mut data = model.data();
    let d = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>();
    for case in 0..cases().min(10) {
        let q_true = random_q(&model, &mut rng);
        let target = model.fk(&mut data, &q_true).unwrap();
        let q0: Vec<f64> = q_true
            .iter()
            .zip(model.joints())
            .map(|(v, j)| (v + rng.uniform(-0.2, 0.2)).clamp(j.lower, j.upper))
            .collect();
        let near =
            model.ik(&target, Some(&q0), &IkOptions { prefer_nearest: true, max_restarts: 5, ..options() }).unwrap();
        let first = model.ik(&target, Some(&q0), &options()).unwrap();
        assert!(near.success && first.success);
        assert!(d(&near.q, &q0) <= d(&first.q, &q0) + 1e-12, "case {case}");
        // The pull fades with the error, so the end is not exactly the
        // nearest point of the self-motion manifold: within 10 % of q_true's.
        assert!(d(&near.q, &q0) <= 1.1 * d(&q_true, &q0), "case {case}: {} > {}", d(&near.q, &q0), d(&q_true, &q0));
    }
}

/// Lynch & Park, "Modern Robotics" (2017), Example 6.1 / the IKinBody
/// docstring of the modern_robotics Python package: M, Blist, T and
/// theta0 = (1.5, 2.5, 3) with eomg = 0.01, ev = 0.001 give
/// (1.57073819, 2.999667, 3.14153913).
#[test]
fn modern_robotics_ikinbody_example() {
    let home = se3_from_rows([[-1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 6.0], [0.0, 0.0, -1.0, 2.0]]);
    let blist = [[0.0, 0.0, -1.0, 2.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 1.0, 0.0, 0.0, 0.1]];
    let screws: Vec<ScrewAxis> = blist.iter().map(|s| ScrewAxis::from_array(*s)).collect();
    let model = Model::from_body_screws("mr_ik", home, &screws).unwrap();
    let target = se3_from_rows([[0.0, 1.0, 0.0, -5.0], [1.0, 0.0, 0.0, 4.0], [0.0, 0.0, -1.0, 1.6858]]);
    let opts = IkOptions {
        position_tolerance: 0.001,
        rotation_tolerance: 0.01,
        max_restarts: 0,
        max_time: None,
        polish: false,
        ..IkOptions::for_method(IkMethod::Newton)
    };
    let r = model.ik(&target, Some(&[1.5, 2.5, 3.0]), &opts).unwrap();
    assert!(r.success, "{r:?}");
    assert!(r.iterations <= 5, "{} iterations", r.iterations);
    let published = [1.57073819, 2.999667, 3.14153913];
    for (got, want) in r.q.iter().zip(published) {
        assert!((got - want).abs() < 1e-3, "{:?} vs {published:?}", r.q);
    }
    assert!(r.position_error <= 0.001 && r.rotation_error <= 0.01);
    // The target's 1.6858 rounds 1.68584073, so to the default tolerances the
    // six-component target is out of reach of the three joints by 4e-5 m:
    // not a success, and the best q found is the exact (pi/2, 3, pi) within 1e-5.
    let tight = IkOptions { max_restarts: 0, max_time: None, ..IkOptions::for_method(IkMethod::Newton) };
    let r = model.ik(&target, Some(&[1.5, 2.5, 3.0]), &tight).unwrap();
    assert!(!r.success && r.position_error < 5e-5 && r.rotation_error < 1e-5, "{r:?}");
    let exact = [std::f64::consts::FRAC_PI_2, 3.0, std::f64::consts::PI];
    for (got, want) in r.q.iter().zip(exact) {
        assert!((got - want).abs() < 1e-5, "{:?}", r.q);
    }
    // The exact target converges.
    let exact_target = se3_from_rows([[0.0, 1.0, 0.0, -5.0], [1.0, 0.0, 0.0, 4.0], [0.0, 0.0, -1.0, 1.68584073]]);
    let r = model.ik(&exact_target, Some(&[1.5, 2.5, 3.0]), &tight).unwrap();
    assert!(r.success && r.position_error < 1e-6, "{r:?}");
}
