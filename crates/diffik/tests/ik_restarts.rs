//! Where IK's restarts start: the model's pose library (the entries whose
//! poses are nearest the target), then random draws from the seed.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use diffik::ik::{IkOptions, IkSolver};
use diffik::{robots, Model, SE3};

/// Mean restarts and success over `n` targets from FK of random
/// configurations, every solve from the middle of the ranges.
fn restarts_from_mid_limit(model: &Model, options: &IkOptions, n: usize) -> (f64, usize) {
    let nq = model.nq();
    let mut data = model.data();
    let mid: Vec<f64> = model.lower().iter().zip(model.upper()).map(|(l, u)| 0.5 * (l + u)).collect();
    let mut solver = IkSolver::new(model, options.clone()).unwrap();
    let (mut restarts, mut solved) = (0, 0);
    for q in model.random_configurations(n, 21).unwrap().chunks(nq) {
        let target = model.fk_frame(&mut data, q, options.frame.unwrap_or(model.tip())).unwrap();
        let r = solver.solve(&target, Some(&mid)).unwrap();
        restarts += r.restarts;
        solved += usize::from(r.success);
    }
    (restarts as f64 / n as f64, solved)
}

/// From the middle of the ranges a failed first attempt is followed, with
/// random draws alone, by 0.61 restarts per solve on the Panda (10,000
/// targets); with the library's entries first by 0.37. Held to 0.5 on a
/// fixed set of 1000 targets.
#[test]
fn library_restarts_need_fewer_attempts_than_draws() {
    let panda = robots::panda().unwrap();
    let (mean, solved) = restarts_from_mid_limit(&panda, &IkOptions::default(), 1000);
    assert_eq!(solved, 1000);
    assert!(mean < 0.5, "mean restarts {mean}");
}

/// The library is of the joint that carries the placed frame: a tool
/// offset from it, or a frame further up the chain, is solved through it.
#[test]
fn a_tool_and_an_inner_frame_use_the_library_of_their_joint() {
    let panda = robots::panda().unwrap();
    let tool = panda.with_tool("tool", SE3::from_xyz_rpy([0.0, 0.05, 0.2], [0.3, 0.0, 0.0])).unwrap();
    let (mean, solved) = restarts_from_mid_limit(&tool, &IkOptions::default(), 300);
    assert_eq!(solved, 300);
    assert!(mean < 0.8, "mean restarts {mean}");
    // A frame of the fifth joint, placed by the first five joints in position only.
    let inner = panda.frames().iter().position(|f| f.parent_joint == Some(4)).unwrap();
    let frame = panda.frame_id(&panda.frames()[inner].name).unwrap();
    let options = IkOptions { frame: Some(frame), weights: diffik::ik::POSITION_ONLY, ..IkOptions::default() };
    let (_, solved) = restarts_from_mid_limit(&panda, &options, 300);
    assert_eq!(solved, 300);
}

/// A clone of a model (another tip, say) builds its own library; solves on
/// the original and on the clone agree.
#[test]
fn a_cloned_model_solves_as_the_original() {
    let panda = robots::panda().unwrap();
    let clone = panda.clone();
    let mut data = panda.data();
    let mid: Vec<f64> = panda.lower().iter().zip(panda.upper()).map(|(l, u)| 0.5 * (l + u)).collect();
    for q in panda.random_configurations(50, 5).unwrap().chunks(7) {
        let target = panda.fk(&mut data, q).unwrap();
        let mut a = panda.ik(&target, Some(&mid), &IkOptions::default()).unwrap();
        let b = clone.ik(&target, Some(&mid), &IkOptions::default()).unwrap();
        a.elapsed = b.elapsed;
        assert_eq!(a, b);
    }
}

/// Without a `q0` the first attempt starts from the library's entry
/// nearest the target instead of the neutral configuration: on 10,000
/// Panda targets 8.80 iterations per solve against 12.19 (median 5 against
/// 9), the UR5 8.01 against 12.03, the iiwa14 5.82 against 8.37. Held here
/// on 500 targets per robot: fewer iterations in all, every solve
/// converging, and the objectives still measured from the neutral
/// configuration.
#[test]
fn without_q0_the_first_attempt_starts_from_the_library() {
    for model in [robots::panda().unwrap(), robots::ur5().unwrap(), robots::iiwa14().unwrap()] {
        let nq = model.nq();
        let mut data = model.data();
        let neutral = model.neutral();
        let mut solver = IkSolver::new(&model, IkOptions::default()).unwrap();
        let (mut unseeded, mut from_neutral) = (0, 0);
        for q in model.random_configurations(500, 31).unwrap().chunks(nq) {
            let target = model.fk(&mut data, q).unwrap();
            let a = solver.solve(&target, None).unwrap();
            let b = solver.solve(&target, Some(&neutral)).unwrap();
            assert!(a.success && b.success, "{}", model.name());
            unseeded += a.iterations;
            from_neutral += b.iterations;
        }
        assert!((unseeded as f64) < 0.9 * from_neutral as f64, "{}: {unseeded} vs {from_neutral}", model.name());
    }
    // "nearest" measures from q0, the neutral configuration when none is given: it starts there.
    let panda = robots::panda().unwrap();
    let target = panda.fk(&mut panda.data(), &[0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.6]).unwrap();
    let nearest = IkOptions { objective: diffik::ik::IkObjective::Nearest, max_restarts: 3, ..IkOptions::default() };
    let mut a = panda.ik(&target, None, &nearest).unwrap();
    let b = panda.ik(&target, Some(&panda.neutral()), &nearest).unwrap();
    a.elapsed = b.elapsed;
    assert_eq!(a, b);
}
