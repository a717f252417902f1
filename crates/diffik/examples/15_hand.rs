//! 15 — A hand closing on a ball: four fingertips to position targets at
//! once (multi-target IK; Python twin: examples/15_hand.py).
//!
//! The Allegro right hand (example-robot-data's `allegro_right_hand.urdf`)
//! on its fixed palm: 16 joints, four per finger, poses in the palm's frame
//! (m). The ball is centred where the fingertips gather with every joint at
//! the middle of its range; each fingertip's target is the point of the
//! ball's surface nearest to it there. Only positions matter
//! ([`Mask::POSITION`]: three rows per fingertip, 12 for 16 joints). On a
//! ball of 4 cm radius every fingertip gets there; on one of 3 cm the
//! thumb's target is out of its reach: the solve ends "stalled" with the
//! other three met, reported per target, not as an error. The robot file
//! is looked for under `DIFFIK_ROBOT_DATA` (a path list), then Python's
//! site-packages; without it the example says so and stops.

use std::path::PathBuf;

use diffik::ik::targets::{Mask, MultiIkOptions, TargetSpec};
use diffik::{Error, Model, UrdfOptions, SE3};
use nalgebra::{Matrix3, Vector3};

const ERD: &str = "cmeel.prefix/share/example-robot-data/robots";

/// `relative` under example-robot-data in `DIFFIK_ROBOT_DATA` or Python's site-packages.
fn robot_file(relative: &str) -> Option<PathBuf> {
    let mut roots: Vec<PathBuf> =
        std::env::var_os("DIFFIK_ROBOT_DATA").map(|v| std::env::split_paths(&v).collect()).unwrap_or_default();
    let script = "import site; print('\\n'.join(site.getsitepackages() + [site.getusersitepackages()]))";
    if let Ok(out) = std::process::Command::new("python3").args(["-c", script]).output() {
        roots.extend(String::from_utf8_lossy(&out.stdout).lines().map(PathBuf::from));
    }
    roots.into_iter().map(|r| r.join(ERD).join(relative)).find(|p| p.is_file())
}

fn main() -> Result<(), Error> {
    let Some(path) = robot_file("allegro_hand_description/urdf/allegro_right_hand.urdf") else {
        println!(
            "example-robot-data is not installed (pip install example-robot-data, or set DIFFIK_ROBOT_DATA): \
             nothing to load; skipped"
        );
        return Ok(());
    };
    let hand = Model::from_urdf_file(&path, &UrdfOptions::default())?;
    let mut data = hand.data();
    let fingers =
        [("index", "link_3.0_tip"), ("middle", "link_7.0_tip"), ("ring", "link_11.0_tip"), ("thumb", "link_15.0_tip")];
    let tips = fingers.iter().map(|(_, f)| hand.frame_id(f)).collect::<Result<Vec<_>, _>>()?;

    // The ball's centre: the mean of the fingertips at the middle of the joints' ranges (palm frame, m).
    let q_mid: Vec<f64> = hand.lower().iter().zip(hand.upper()).map(|(lo, hi)| 0.5 * (lo + hi)).collect();
    let near = tips
        .iter()
        .map(|&t| hand.fk_frame(&mut data, &q_mid, t).map(|p| p.translation))
        .collect::<Result<Vec<_>, _>>()?;
    let centre = near.iter().sum::<Vector3<f64>>() / near.len() as f64;
    println!(
        "Allegro hand, {} joints; the ball's centre [{:.1}, {:.1}, {:.1}] mm in the palm frame",
        hand.nq(),
        1000.0 * centre.x,
        1000.0 * centre.y,
        1000.0 * centre.z
    );

    for radius in [0.04, 0.03] {
        // Every fingertip to the ball's surface nearest to it at q_mid; the
        // rotation of each target is unused (the mask drops its rows).
        let targets: Vec<TargetSpec> = tips
            .iter()
            .zip(&near)
            .map(|(&t, p)| {
                let point = centre + radius * (p - centre).normalize();
                TargetSpec::new(t, SE3::new(Matrix3::identity(), point)).with_mask(Mask::POSITION)
            })
            .collect();
        let options = MultiIkOptions { max_restarts: 100, ..MultiIkOptions::default() };
        let neutral = hand.neutral();
        let r = hand.ik_targets(&targets, &[], Some(&neutral), &options)?;
        println!(
            "ball of {:.0} cm: {} after {} iterations, {:.2} ms",
            100.0 * radius,
            r.status,
            r.iterations,
            1e3 * r.elapsed.as_secs_f64()
        );
        for ((name, _), (result, target)) in fingers.iter().zip(r.targets.iter().zip(&targets)) {
            // the error of the selected rows (positions), m; checked against forward kinematics
            let reached = hand.fk_frame(&mut data, &r.q, result.frame)?.translation;
            if ((reached - target.pose.translation).norm() - result.position_error).abs() > 1e-12 {
                return Err(Error::InvalidParameter {
                    name: "position_error".into(),
                    reason: "differs from forward kinematics".into(),
                });
            }
            let met = if result.met { "met" } else { "not met" };
            println!("  {name:<6} {:.1e} mm {met}", 1000.0 * result.position_error);
        }
    }
    Ok(())
}
