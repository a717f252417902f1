//! 01 — Forward kinematics and Jacobians of the Panda (Python twin: examples/01_fk_jacobian.py).

use diffik::{robots, Reference};

fn main() -> Result<(), diffik::Error> {
    let robot = robots::panda()?;
    let mut data = robot.data();
    let q = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

    let pose = robot.fk(&mut data, &q)?;
    println!("flange position (m): {:.4?}", pose.translation.as_slice());

    let j = robot.jacobian(&mut data, &q, Reference::World)?.clone();
    println!("J (world), rows vx vy vz wx wy wz:{j:.3}");

    // J q_dot predicts the flange motion over a small step dt.
    let q_dot = [0.1, -0.2, 0.05, 0.3, 0.0, -0.1, 0.2];
    let dt = 1e-6;
    let stepped: Vec<f64> = q.iter().zip(&q_dot).map(|(a, b)| a + b * dt).collect();
    let moved = (robot.fk(&mut data, &stepped)?.translation - pose.translation) / dt;
    let predicted = j.fixed_rows::<3>(0) * nalgebra::DVector::from_row_slice(&q_dot);
    println!("predicted v (m/s): {:.6?}", predicted.as_slice());
    println!("measured  v (m/s): {:.6?}", moved.as_slice());
    let gap = (predicted - nalgebra::DVector::from_row_slice(moved.as_slice())).norm();
    if gap > 1e-5 {
        return Err(diffik::Error::InvalidParameter { name: "check".into(), reason: format!("J q_dot off by {gap}") });
    }

    // Batches: row-major (N, 7) in, (N, 4, 4) and (N, 6, 7) out, on all cores.
    let n = 10_000;
    let qs = robot.random_configurations(n, 0)?;
    let mut poses = vec![0.0; n * 16];
    let mut jacobians = vec![0.0; n * 6 * robot.nv()];
    robot.fk_jacobian_batch(&qs, robot.tip(), Reference::World, &mut poses, &mut jacobians)?;
    println!("batch: {n} poses and Jacobians");
    Ok(())
}
