//! 09 — Collision-free IK and solve objectives on the Panda.
//!
//! Scenes: a configuration drawn uniformly within the limits whose built-in
//! capsules keep 1 cm apart, its flange pose as the target, and three balls
//! of 4-8 cm placed 12-25 cm from the flange (none within 3 cm of the arm
//! there). Each target is solved from the neutral configuration with and
//! without the collision model (`min_distance` 1 cm); the example prints
//! how often the plain solution collides, the collision-free success rate
//! and the time per solve. Then one target with each solve objective.
//!
//! `cargo run --release -p diffik --example 09_collision_free_ik [-- N]`

use std::time::Instant;

use diffik::collision::{CollisionModel, Shape};
use diffik::ik::{IkCollision, IkObjective, IkOptions, IkSolver};
use diffik::{robots, Model, SE3};
use nalgebra::Vector3;

const MIN_DISTANCE: f64 = 0.01;

/// The smallest pair distance of `cm` at `q` (m).
fn min_distance(robot: &Model, cm: &CollisionModel, q: &[f64]) -> Result<f64, diffik::Error> {
    let (mut data, mut cdata) = (robot.data(), cm.data(robot));
    robot.forward_kinematics(&mut data, q)?;
    cm.compute(robot, &data, &mut cdata, f64::INFINITY)?;
    Ok(cdata.min_distance())
}

/// Point `k` of a golden-angle spiral over the sphere, and two other
/// fractions of `k` (deterministic draws without a generator).
fn draw(k: usize) -> (Vector3<f64>, f64, f64) {
    let golden = 0.5 * (5f64.sqrt() - 1.0);
    let u = (k as f64 * golden).fract();
    let z = 1.0 - 2.0 * ((k as f64 + 0.5) * 0.382_683_432_365_089_8).fract();
    let r = (1.0 - z * z).sqrt();
    let phi = 2.0 * std::f64::consts::PI * u;
    (Vector3::new(r * phi.cos(), r * phi.sin(), z), (k as f64 * 2f64.sqrt()).fract(), (k as f64 * 3f64.sqrt()).fract())
}

/// A target and a collision model with three balls near it (see the top).
fn scene(robot: &Model, q: &[f64], draws: &mut usize) -> Result<Option<(SE3, CollisionModel)>, diffik::Error> {
    let base = CollisionModel::builtin(robot)?;
    if min_distance(robot, &base, q)? < MIN_DISTANCE + 1e-3 {
        return Ok(None);
    }
    let target = robot.fk(&mut robot.data(), q)?;
    let mut cm = base.clone();
    let mut placed = 0;
    for _ in 0..200 {
        let (direction, a, b) = draw(*draws);
        *draws += 1;
        let centre = target.translation + direction * (0.12 + 0.13 * a);
        let mut trial = cm.clone();
        trial.add_obstacle(&format!("ball{placed}"), Shape::sphere(0.04 + 0.04 * b)?, SE3::from_translation(centre))?;
        if min_distance(robot, &trial, q)? >= MIN_DISTANCE + 0.02 {
            cm = trial;
            placed += 1;
            if placed == 3 {
                return Ok(Some((target, cm)));
            }
        }
    }
    Ok(None)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), diffik::Error> {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(200).max(1);
    let robot = robots::panda()?;
    let configurations = robot.random_configurations(20 * n, 9)?;
    let mut draws = 0;
    let mut scenes = Vec::with_capacity(n);
    for q in configurations.chunks(robot.nq()) {
        if let Some(s) = scene(&robot, q, &mut draws)? {
            scenes.push(s);
            if scenes.len() == n {
                break;
            }
        }
    }
    let n = scenes.len();
    let mut plain = IkSolver::new(&robot, IkOptions::default())?;
    let (mut solved, mut plain_collides, mut statuses) = (0, 0, std::collections::BTreeMap::new());
    let (mut t_free, mut t_plain) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for (target, cm) in &scenes {
        let options = IkOptions { collision: Some(IkCollision::new(cm.clone(), MIN_DISTANCE)), ..IkOptions::default() };
        let mut solver = IkSolver::new(&robot, options)?;
        // (Its first solve allocates the collision workspace; a control loop reuses it.)
        solver.solve(target, None)?;
        let t0 = Instant::now();
        let r = solver.solve(target, None)?;
        t_free.push(t0.elapsed().as_secs_f64() * 1e6);
        *statuses.entry(r.status.name()).or_insert(0) += 1;
        if r.success {
            assert!(min_distance(&robot, cm, &r.q)? >= MIN_DISTANCE - 1e-9);
            solved += 1;
        }
        let t0 = Instant::now();
        let p = plain.solve(target, None)?;
        t_plain.push(t0.elapsed().as_secs_f64() * 1e6);
        if p.success && min_distance(&robot, cm, &p.q)? < MIN_DISTANCE {
            plain_collides += 1;
        }
    }
    println!("Panda, built-in capsules and 3 balls near each of {n} targets, min_distance {MIN_DISTANCE} m:");
    println!("  plain IK: solutions in collision {plain_collides}/{n}, median {:.1} us", median(&mut t_plain));
    println!(
        "  collision-free IK: {solved}/{n} solved ({:.1} %), median {:.1} us; statuses {statuses:?}",
        100.0 * solved as f64 / n as f64,
        median(&mut t_free)
    );

    // Objectives on one UR5 target: the first solution, and the best of 30 restarts by each criterion.
    let ur5 = robots::ur5()?;
    let target = ur5.fk(&mut ur5.data(), &[0.4, -1.1, 1.3, -0.6, 1.2, 0.3])?;
    let q0 = [0.0; 6];
    println!("UR5, one target from q0 = 0, 30 restarts:");
    for objective in IkObjective::ALL {
        let options = IkOptions { objective, max_restarts: 30, ..IkOptions::default() };
        let r = ur5.ik(&target, Some(&q0), &options)?;
        let distance = r.q.iter().map(|v| v * v).sum::<f64>().sqrt();
        println!(
            "  {:>14}: |q - q0| = {distance:.3} rad, {} other solutions, {:.0} us",
            objective.name(),
            r.alternatives.len(),
            r.elapsed.as_secs_f64() * 1e6
        );
    }
    Ok(())
}
