//! `IkSolver`: the same results as `Model::ik`, with its workspace kept between solves.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::sync::Arc;

use diffik::ik::{IkMethod, IkOptions, IkSolver, POSITION_ONLY, Q0_LIMIT_SLACK};
use diffik::{robots, Error};

#[test]
fn solves_equal_model_ik_for_every_method_and_start() {
    let robot = robots::panda().unwrap();
    let mut data = robot.data();
    let targets = robot.random_configurations(40, 3).unwrap();
    let starts = robot.random_configurations(40, 4).unwrap();
    for options in [
        IkOptions::default(),
        IkOptions { max_restarts: 3, ..IkOptions::for_method(IkMethod::Newton) },
        IkOptions { max_restarts: 1, max_iterations: 200, ..IkOptions::for_method(IkMethod::Transpose) },
        IkOptions { weights: POSITION_ONLY, prefer_nearest: true, max_restarts: 5, ..IkOptions::default() },
    ] {
        let mut solver = IkSolver::new(&robot, options.clone()).unwrap();
        for (qt, q0) in targets.chunks(7).zip(starts.chunks(7)) {
            let goal = robot.fk(&mut data, qt).unwrap();
            let mut a = solver.solve(&goal, Some(q0)).unwrap();
            let b = robot.ik(&goal, Some(q0), &options).unwrap();
            a.elapsed = b.elapsed;
            assert_eq!(a, b);
            let mut c = solver.solve(&goal, None).unwrap();
            let d = robot.ik(&goal, None, &options).unwrap();
            c.elapsed = d.elapsed;
            assert_eq!(c, d);
        }
    }
}

#[test]
fn owns_or_borrows_its_model_and_validates_options_once() {
    let robot = Arc::new(robots::ur5().unwrap());
    let err = IkSolver::new(robot.clone(), IkOptions { max_iterations: 0, ..IkOptions::default() }).unwrap_err();
    assert!(err.to_string().contains("max_iterations"), "{err}");
    let mut solver = IkSolver::new(robot.clone(), IkOptions::default()).unwrap();
    assert_eq!(solver.model().nq(), 6);
    let mut data = robot.data();
    let goal = robot.fk(&mut data, &[0.1, -1.0, 1.2, -0.4, 0.3, 0.2]).unwrap();
    assert!(solver.solve(&goal, None).unwrap().success);
    let batch = solver.solve_batch(&[goal, goal], None).unwrap();
    assert!(batch.iter().all(|r| r.success));
}

#[test]
fn a_start_slightly_outside_the_limits_is_clamped_beyond_it_refused() {
    let robot = robots::panda().unwrap();
    let mut data = robot.data();
    let goal = robot.fk(&mut data, &[0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.6]).unwrap();
    let mut solver = IkSolver::new(&robot, IkOptions::default()).unwrap();
    let mut q0 = robot.neutral();
    q0[3] = robot.joints()[3].upper + 0.5 * Q0_LIMIT_SLACK;
    let r = solver.solve(&goal, Some(&q0)).unwrap();
    assert!(r.success && robot.within_limits(&r.q));
    q0[3] = robot.joints()[3].upper + 0.25;
    let err = solver.solve(&goal, Some(&q0)).unwrap_err();
    assert!(matches!(err, Error::InvalidParameter { .. }), "{err}");
    let msg = err.to_string();
    assert!(
        msg.contains("panda_joint4") && msg.contains("by 0.25") && msg.contains("(up to 0.0001 outside is clamped)"),
        "{msg}"
    );
    // The solver is still usable after an error.
    assert!(solver.solve(&goal, None).unwrap().success);
}

#[test]
fn pose_libraries_kept_beside_the_model_change_no_result() {
    // The Model holds no memo: the starts' libraries live in what the caller keeps (an IkSolver, or a
    // PoseLibraries shared by several solvers and calls); built once or afresh, they give the same answers.
    let robot = robots::ur5().unwrap();
    let mut data = robot.data();
    let shared = Arc::new(diffik::ik::PoseLibraries::default());
    let options = IkOptions { max_restarts: 4, ..IkOptions::default() };
    let mut a = IkSolver::with_libraries(&robot, options.clone(), Arc::clone(&shared)).unwrap();
    let mut b = IkSolver::with_libraries(&robot, options.clone(), Arc::clone(&shared)).unwrap();
    let targets = robot.random_configurations(20, 11).unwrap();
    let goals: Vec<_> = targets.chunks(robot.nq()).map(|q| robot.fk(&mut data, q).unwrap()).collect();
    for goal in &goals {
        let mut fresh = robot.ik(goal, None, &options).unwrap();
        for mut r in [
            a.solve(goal, None).unwrap(),
            b.solve(goal, None).unwrap(),
            robot.ik_with(goal, None, &options, &shared).unwrap(),
        ] {
            r.elapsed = fresh.elapsed;
            assert_eq!(r, fresh);
        }
        fresh.elapsed = Default::default();
    }
    let batch = robot.ik_batch_with(&goals, None, &options, &shared).unwrap();
    let alone = robot.ik_batch(&goals, None, &options).unwrap();
    for (mut x, y) in batch.into_iter().zip(alone) {
        x.elapsed = y.elapsed;
        assert_eq!(x, y);
    }
}
