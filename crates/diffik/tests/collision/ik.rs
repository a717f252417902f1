//! Collision-free IK: every success is checked with parry's distances at
//! the returned configuration, independently of the solver's own query.

use super::*;
use diffik::ik::{IkCollision, IkOptions, IkStatus};

const MIN_DISTANCE: f64 = 0.01;

/// The smallest distance over the pairs of `cm` at `q`, from parry with the
/// model's own FK (checked against Pinocchio elsewhere).
fn parry_min_distance(robot: &Model, cm: &CollisionModel, q: &[f64]) -> f64 {
    let mut data = robot.data();
    robot.forward_kinematics(&mut data, q).unwrap();
    let place = |i: usize| {
        let g = &cm.geometries()[i];
        robot.frame_pose(&data, g.frame).unwrap().mul(&g.placement)
    };
    cm.pairs()
        .iter()
        .map(|pair| {
            let a = &cm.geometries()[pair.a];
            let (shape_b, pose_b) = match pair.b {
                Side::Robot(j) => (&cm.geometries()[j].shape, place(j)),
                Side::Obstacle(k) => (&cm.obstacles()[k].shape, cm.obstacles()[k].pose),
            };
            parry_contact(&a.shape, &place(pair.a), shape_b, &pose_b).distance
        })
        .fold(f64::INFINITY, f64::min)
}

/// A configuration within the limits whose geometry keeps `MIN_DISTANCE`
/// (self pairs only) and whose closest self pair is within `prone` of it
/// (`inf`: any).
fn free_configuration(robot: &Model, cm: &CollisionModel, rng: &mut Rng, prone: f64) -> Vec<f64> {
    loop {
        let q = common::random_q(robot, rng);
        let d = parry_min_distance(robot, cm, &q);
        if d >= MIN_DISTANCE + 1e-3 && d <= MIN_DISTANCE + prone {
            return q;
        }
    }
}

/// Three balls of 4-8 cm near the tool at `q` (12-25 cm from the flange),
/// none closer than 2 cm to the arm there; `None` when 200 draws do not
/// place them (the arm folded round the tool).
fn obstacles_near_the_tool(robot: &Model, base: &CollisionModel, q: &[f64], rng: &mut Rng) -> Option<CollisionModel> {
    let mut data = robot.data();
    let tip = robot.fk(&mut data, q).unwrap().translation;
    let mut cm = base.clone();
    let mut placed = 0;
    for _ in 0..200 {
        let centre = tip + rng.unit_vector3() * rng.uniform(0.12, 0.25);
        let ball = Shape::sphere(rng.uniform(0.04, 0.08)).unwrap();
        let mut trial = cm.clone();
        trial.add_obstacle(&format!("ball{placed}"), ball, SE3::from_translation(centre)).unwrap();
        if parry_min_distance(robot, &trial, q) >= MIN_DISTANCE + 0.02 {
            cm = trial;
            placed += 1;
            if placed == 3 {
                return Some(cm);
            }
        }
    }
    None
}

#[derive(Default)]
struct Tally {
    solved: usize,
    total: usize,
    plain_collides: usize,
    /// Plain first attempts that converged in collision, and how many of
    /// those the collision-free first attempt took out by its rows alone.
    first_in_collision: usize,
    repaired: usize,
}

/// Solves `target` with and without the collision model from the neutral
/// start; asserts that a success keeps `MIN_DISTANCE` by parry's measure.
fn solve_and_check(robot: &Model, cm: &CollisionModel, target: &SE3, seed: u64, tally: &mut Tally) {
    let options =
        IkOptions { collision: Some(IkCollision::new(cm.clone(), MIN_DISTANCE)), seed, ..IkOptions::default() };
    let r = robot.ik(target, None, &options).unwrap();
    tally.total += 1;
    assert!(r.q.iter().all(|v| v.is_finite()) && robot.within_limits(&r.q));
    if r.success {
        tally.solved += 1;
        let d = parry_min_distance(robot, cm, &r.q);
        assert!(d >= MIN_DISTANCE - 1e-9, "success at distance {d} < {MIN_DISTANCE}: q = {:?}", r.q);
        assert!(r.position_error <= 1e-6 && r.rotation_error <= 1e-6);
    } else {
        assert!(
            matches!(r.status, IkStatus::Collision | IkStatus::Stalled | IkStatus::MaxIterations),
            "{:?}",
            r.status
        );
    }
    let plain = robot.ik(target, None, &IkOptions { seed, ..IkOptions::default() }).unwrap();
    if plain.success && parry_min_distance(robot, cm, &plain.q) < MIN_DISTANCE {
        tally.plain_collides += 1;
        if plain.restarts == 0 {
            // The first attempt converged in collision: without restarts, only the
            // distance rows can take it out while it keeps the target.
            tally.first_in_collision += 1;
            let once = IkOptions { max_restarts: 0, ..options };
            let r = robot.ik(target, None, &once).unwrap();
            if r.success {
                assert!(parry_min_distance(robot, cm, &r.q) >= MIN_DISTANCE - 1e-9);
                tally.repaired += 1;
            }
        }
    }
}

/// Cases of the scene tests: `DIFFIK_PROPTEST_CASES`, at most 300 (each is
/// a scene built by rejection and two solves).
fn scene_cases() -> usize {
    cases().min(300)
}

#[test]
fn every_success_keeps_the_distance_with_balls_near_the_target() {
    let robot = robots::panda().unwrap();
    let base = CollisionModel::builtin(&robot).unwrap();
    let mut rng = Rng::new(SEED);
    let mut tally = Tally::default();
    for case in 0..scene_cases() {
        let (q_star, cm) = loop {
            let q = free_configuration(&robot, &base, &mut rng, f64::INFINITY);
            if let Some(cm) = obstacles_near_the_tool(&robot, &base, &q, &mut rng) {
                break (q, cm);
            }
        };
        let target = robot.fk(&mut robot.data(), &q_star).unwrap();
        solve_and_check(&robot, &cm, &target, case as u64, &mut tally);
    }
    let rate = tally.solved as f64 / tally.total as f64;
    println!(
        "balls near the target: {}/{} solved collision-free; plain IK collided in {}; first attempts \
         repaired by the rows alone: {}/{}",
        tally.solved, tally.total, tally.plain_collides, tally.repaired, tally.first_in_collision
    );
    assert!(rate >= 0.99, "solved {} of {}", tally.solved, tally.total);
    // The rows do part of the work, not only the restarts: a first attempt that
    // converged in collision is taken out while holding the target in about
    // two cases of five (the others are held in a local minimum of the error
    // on the constraint, and restart).
    assert!(
        tally.repaired * 4 >= tally.first_in_collision,
        "rows repaired {} of {}",
        tally.repaired,
        tally.first_in_collision
    );
    // The scenes are a test of the constraints: unconstrained IK runs into them.
    assert!(tally.plain_collides > 0, "no plain solution collided: the scenes test nothing");
}

#[test]
fn every_success_keeps_the_distance_on_self_collision_prone_targets() {
    let robot = robots::panda().unwrap();
    let cm = CollisionModel::builtin(&robot).unwrap();
    let mut rng = Rng::new(SEED ^ 0x5e1f);
    let mut tally = Tally::default();
    for case in 0..scene_cases() {
        // The hand or forearm within 3 cm of the margin of another link.
        let q_star = free_configuration(&robot, &cm, &mut rng, 0.03);
        let target = robot.fk(&mut robot.data(), &q_star).unwrap();
        solve_and_check(&robot, &cm, &target, case as u64, &mut tally);
    }
    let rate = tally.solved as f64 / tally.total as f64;
    println!(
        "self-collision prone: {}/{} solved collision-free; plain IK collided in {}",
        tally.solved, tally.total, tally.plain_collides
    );
    assert!(rate >= 0.99, "solved {} of {}", tally.solved, tally.total);
}

#[test]
fn a_target_inside_an_obstacle_ends_with_the_collision_status() {
    let robot = robots::panda().unwrap();
    let mut cm = CollisionModel::builtin(&robot).unwrap();
    let q = [0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.6];
    let target = robot.fk(&mut robot.data(), &q).unwrap();
    cm.add_obstacle("around", Shape::sphere(0.15).unwrap(), SE3::from_translation(target.translation)).unwrap();
    let options = IkOptions {
        collision: Some(IkCollision::new(cm.clone(), MIN_DISTANCE)),
        max_restarts: 10,
        ..IkOptions::default()
    };
    let r = robot.ik(&target, None, &options).unwrap();
    assert!(!r.success);
    assert_eq!(r.status, IkStatus::Collision);
    assert!(r.q.iter().all(|v| v.is_finite()) && robot.within_limits(&r.q));
    // In collision, or held against it by the constraint.
    assert!(parry_min_distance(&robot, &cm, &r.q) < MIN_DISTANCE + diffik::ik::BLOCKED_BAND);
}

#[test]
fn bad_collision_options_are_refused_with_the_fix() {
    let robot = robots::panda().unwrap();
    let cm = CollisionModel::builtin(&robot).unwrap();
    let target = robot.fk(&mut robot.data(), &robot.neutral()).unwrap();
    for bad in [-0.01, f64::NAN, f64::INFINITY] {
        let options = IkOptions { collision: Some(IkCollision::new(cm.clone(), bad)), ..IkOptions::default() };
        let message = robot.ik(&target, None, &options).unwrap_err().to_string();
        assert!(message.contains("min_distance") && message.contains(">= 0"), "{message}");
    }
    let ur5 = robots::ur5().unwrap();
    let options = IkOptions { collision: Some(IkCollision::new(cm, 0.0)), ..IkOptions::default() };
    let message = ur5.ik(&ur5.fk(&mut ur5.data(), &ur5.neutral()).unwrap(), None, &options).unwrap_err().to_string();
    assert!(message.contains("pass the model it was made from"), "{message}");
}
