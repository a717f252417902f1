//! 05 — Position IK on the Panda, UR5 and iiwa14 under TRAC-IK's protocol.
//!
//! For each robot: 10,000 targets from forward kinematics of configurations
//! drawn uniformly within the limits, initial guesses from a separate
//! uniform draw (and a second run without them, from the pose library). A solve
//! counts as a success when an independent forward kinematics puts the tip
//! within 1e-5 m and 1e-4 rad of the target and every joint is within its
//! limits. Prints the solve rate, the time per single solve (median, mean,
//! p95, max; failures included) and the batch throughput on all cores.
//!
//! `cargo run --release -p diffik --example 05_ik [-- N]`

use std::time::Instant;

use diffik::ik::{IkOptions, IkStatus};
use diffik::spatial::angle_between;
use diffik::{robots, Model, SE3};

/// Success thresholds of the protocol (m, rad).
const POSITION_OK: f64 = 1e-5;
const ROTATION_OK: f64 = 1e-4;

fn verified(robot: &Model, data: &mut diffik::Data, q: &[f64], target: &SE3) -> Result<bool, diffik::Error> {
    let pose = robot.fk(data, q)?;
    let dp = (pose.translation - target.translation).norm();
    let dr = angle_between(&pose.rotation, &target.rotation);
    Ok(dp < POSITION_OK && dr < ROTATION_OK && robot.within_limits(q))
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

fn run(name: &str, robot: &Model, n: usize, guesses: Option<&[f64]>) -> Result<(), diffik::Error> {
    let nq = robot.nq();
    let mut data = robot.data();
    let configurations = robot.random_configurations(n, 1)?;
    let targets: Vec<SE3> = configurations.chunks(nq).map(|q| robot.fk(&mut data, q)).collect::<Result<_, _>>()?;
    let options = IkOptions::default();
    let mut times = Vec::with_capacity(n);
    let mut solved = 0;
    let mut iterations = 0;
    let mut restarts = 0;
    let mut timeouts = 0;
    for (i, target) in targets.iter().enumerate() {
        let q0 = guesses.map(|g| &g[i * nq..(i + 1) * nq]);
        let t0 = Instant::now();
        let r = robot.ik(target, q0, &options)?;
        times.push(t0.elapsed().as_secs_f64() * 1e6);
        iterations += r.iterations;
        restarts += r.restarts;
        timeouts += usize::from(r.status == IkStatus::Timeout);
        if verified(robot, &mut data, &r.q, target)? {
            solved += 1;
        } else if r.success {
            println!("  claimed success that fails the check: {:?}", r);
        }
    }
    let mean = times.iter().sum::<f64>() / n as f64;
    times.sort_by(f64::total_cmp);
    let start = if guesses.is_some() { "random q0" } else { "no q0" };
    println!(
        "{name:7} {start:10}: solved {solved}/{n} ({:.2} %), us per solve: median {:.2}, mean {:.2}, p95 {:.2}, max \
         {:.0}; {:.1} iterations, {:.3} restarts per solve; {timeouts} timeouts",
        100.0 * solved as f64 / n as f64,
        percentile(&times, 0.5),
        mean,
        percentile(&times, 0.95),
        percentile(&times, 1.0),
        iterations as f64 / n as f64,
        restarts as f64 / n as f64,
    );
    if guesses.is_some() {
        let t0 = Instant::now();
        let results = robot.ik_batch(&targets, guesses, &options)?;
        let dt = t0.elapsed().as_secs_f64();
        let mut ok = 0;
        for (r, t) in results.iter().zip(&targets) {
            if verified(robot, &mut data, &r.q, t)? {
                ok += 1;
            }
        }
        println!(
            "{name:7} batch     : {:.0} solves/s on {} threads ({ok}/{n} solved)",
            n as f64 / dt,
            rayon::current_num_threads()
        );
    }
    Ok(())
}

fn main() -> Result<(), diffik::Error> {
    let n = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(10_000);
    for (name, robot) in [("panda", robots::panda()?), ("ur5", robots::ur5()?), ("iiwa14", robots::iiwa14()?)] {
        let guesses = robot.random_configurations(n, 2)?;
        run(name, &robot, n, Some(&guesses))?;
        run(name, &robot, n, None)?;
    }
    Ok(())
}
