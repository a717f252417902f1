//! 03 — A 6-axis load cell halfway along link 2 (Python twin: examples/03_load_cell.py).
//!
//! The notes' worked example: the reading of a load cell halfway along link 2
//! of a planar 3-link arm, in the cell's frame, as the wrench at the end
//! effector, then the joint torques that hold it, `tau = J^T w`.

use diffik::spatial::Wrench;
use diffik::statics::{self, WrenchSolver, NEAR_SINGULAR_RCOND};
use diffik::{robots, Reference, SE3};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

fn main() -> Result<(), diffik::Error> {
    let (l1, l2, l3) = (1.0, 0.8, 0.5);
    let arm = robots::planar3(l1, l2, l3)?;
    let cell = SE3::from_translation(Vector3::new(-l2 / 2.0, 0.0, 0.0));
    let model = arm.with_tip("link2")?.with_tool("load_cell", cell)?.with_tip("link3")?;
    let (sensor, eff) = (model.frame_id("load_cell")?, model.frame_id("link3")?);
    let mut data = model.data();

    let q = [0.3, 0.6, -0.4];
    let reading = Wrench::new(Vector3::new(2.0, -1.0, 0.0), Vector3::new(0.0, 0.0, 0.5));
    let w_eff = model.wrench_to_frame(&mut data, &q, &reading, sensor, eff)?;
    println!("load-cell reading [f; m] (cell frame):       {:.4?}", reading.to_vector().as_slice());
    println!("wrench at the end effector (effector frame): {:.4?}", w_eff.to_vector().as_slice());

    // the notes' matrix [[R, 0], [S(r) R, R]]
    let (s3, c3) = q[2].sin_cos();
    let r = Matrix3::new(c3, s3, 0.0, -s3, c3, 0.0, 0.0, 0.0, 1.0);
    let lower = Matrix3::new(0.0, 0.0, l2 / 2.0 * s3, 0.0, 0.0, l3 + l2 / 2.0 * c3, l3 * s3, -l3 * c3 - l2 / 2.0, 0.0);
    let mut notes = Matrix6::zeros();
    notes.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    notes.fixed_view_mut::<3, 3>(3, 0).copy_from(&lower);
    notes.fixed_view_mut::<3, 3>(3, 3).copy_from(&r);
    let expected: Vector6<f64> = notes * reading.to_vector();
    println!("notes' 6x6 matrix times the reading:         {:.4?}", expected.as_slice());
    assert!((expected - w_eff.to_vector()).norm() < 1e-12);

    // at the tip origin in base axes, then tau = J^T w
    let w_world = model.wrench_to_frame(&mut data, &q, &reading, sensor, model.base())?;
    let shift = model.fk(&mut data, &q)?.translation;
    let w_world = w_world.shift(&shift);
    let tau = model.joint_torques(&mut data, &q, model.tip(), Reference::World, &w_world)?;
    println!("wrench at the tip in base axes:              {:.4?}", w_world.to_vector().as_slice());
    println!("joint torques tau = J^T w (N m):             {:.4?}", tau.as_slice());

    // and back through the pseudo-inverse of the planar rows [vx, vy, wz]
    let j = model.jacobian(&mut data, &q, Reference::World)?.clone();
    let planar = j.select_rows(&[0, 1, 5]);
    let back = statics::tip_wrench(&planar, tau.as_slice(), WrenchSolver::default(), NEAR_SINGULAR_RCOND)?;
    println!(
        "tip wrench [fx, fy, mz] from tau:            {:.4?} (near singular: {})",
        back.wrench.as_slice(),
        back.near_singular
    );
    let wv = w_world.to_vector();
    assert!((back.wrench[0] - wv[0]).abs() < 1e-9 && (back.wrench[2] - wv[5]).abs() < 1e-9);
    Ok(())
}
