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
