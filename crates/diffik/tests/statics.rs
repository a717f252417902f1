//! Statics: tau = J^T w against virtual work, the tip wrench from joint
//! torques (pinv and DLS, flagged near a singularity), twist and wrench frame
//! changes, the force ellipsoid, and the notes' load-cell example.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{cases, Rng, SEED};
use diffik::spatial::{Twist, Wrench};
use diffik::statics::{self, WrenchSolver, NEAR_SINGULAR_RCOND};
use diffik::{robots, Error, Reference, SE3};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Vector3, Vector6};

#[test]
fn joint_torques_satisfy_virtual_work() {
    // tau . q_dot = w . (J q_dot) for every reference, robot and pose
    let mut rng = Rng::new(SEED);
    for robot in [robots::panda().unwrap(), robots::puma560().unwrap(), robots::planar3(1.0, 0.8, 0.5).unwrap()] {
        let mut data = robot.data();
        let n = robot.nv();
        for _ in 0..cases() {
            let q = rng.vec(n, -2.0, 2.0);
            let q_dot = DVector::from_vec(rng.vec(n, -1.0, 1.0));
            let w = rng.vec(6, -10.0, 10.0);
            for reference in [Reference::World, Reference::Body, Reference::Space] {
                let j = robot.jacobian(&mut data, &q, reference).unwrap().clone();
                let mut tau = vec![0.0; n];
                statics::joint_torques(&j, &w, &mut tau).unwrap();
                let twist = &j * &q_dot;
                let joint_power: f64 = tau.iter().zip(q_dot.iter()).map(|(a, b)| a * b).sum();
                let tip_power: f64 = w.iter().zip(twist.iter()).map(|(a, b)| a * b).sum();
                assert!((joint_power - tip_power).abs() < 1e-9 * (1.0 + tip_power.abs()), "{reference:?}");
                let wrench = Wrench::from_slice(&w).unwrap();
                let tau2 = robot.joint_torques(&mut data, &q, robot.tip(), reference, &wrench).unwrap();
                for (a, b) in tau.iter().zip(tau2.iter()) {
                    assert!((a - b).abs() < 1e-12);
                }
            }
        }
    }
}

#[test]
fn tip_wrench_inverts_joint_torques_and_flags_singularities() {
    // planar 2-link, position rows: J^T is square; the notes' f_x -> inf near theta2 = 0
    let (l1, l2) = (1.0, 0.7);
    let robot = robots::planar2(l1, l2).unwrap();
    let mut data = robot.data();
    let tau = [0.3, -0.2];
    for theta2 in [1.0, 0.1, 1e-3] {
        let q = [0.4, theta2];
        let j6 = robot.jacobian(&mut data, &q, Reference::World).unwrap().clone();
        let j = j6.rows(0, 2).into_owned();
        let tw = statics::tip_wrench(&j, &tau, WrenchSolver::default(), NEAR_SINGULAR_RCOND).unwrap();
        // exact: J^T w = tau
        let back = j.transpose() * &tw.wrench;
        assert!((back[0] - tau[0]).abs() < 1e-9 && (back[1] - tau[1]).abs() < 1e-9);
        assert!(tw.residual.norm() < 1e-9);
        // the notes: f expressed along the arm grows like 1 / sin(theta2)
        let smin = tw.singular_values.iter().copied().fold(f64::INFINITY, f64::min);
        assert!((tw.force_gain - 1.0 / smin).abs() < 1e-9 * tw.force_gain);
        assert_eq!(tw.near_singular, theta2 < 0.05, "theta2 = {theta2}");
        // DLS stays bounded: |w| <= |tau| / (2 lambda)
        let lambda = 0.05;
        let dls = statics::tip_wrench(&j, &tau, WrenchSolver::Dls { damping: lambda }, NEAR_SINGULAR_RCOND).unwrap();
        let tn = (tau[0] * tau[0] + tau[1] * tau[1]).sqrt();
        assert!(dls.wrench.norm() <= tn / (2.0 * lambda) + 1e-12);
        assert!(dls.force_gain <= 1.0 / (2.0 * lambda) + 1e-12);
    }
    // at the singularity itself pinv drops the lost direction and leaves a residual torque
    let j6 = robot.jacobian(&mut data, &[0.4, 0.0], Reference::World).unwrap().clone();
    let j = j6.rows(0, 2).into_owned();
    let tw = statics::tip_wrench(&j, &[0.3, 0.5], WrenchSolver::default(), NEAR_SINGULAR_RCOND).unwrap();
    assert!(tw.near_singular);
    assert!(tw.residual.norm() > 1e-3);
    assert!(tw.wrench.iter().all(|x| x.is_finite()));
}

#[test]
fn tip_wrench_rejects_bad_input() {
    let j = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1.0]);
    let e = statics::tip_wrench(&j, &[1.0], WrenchSolver::default(), 0.01).unwrap_err();
    assert!(matches!(e, Error::SizeMismatch { expected: 2, got: 1, .. }), "{e}");
    let e = statics::tip_wrench(&j, &[1.0, f64::NAN], WrenchSolver::default(), 0.01).unwrap_err();
    assert!(matches!(e, Error::NonFinite { .. }), "{e}");
    let e = statics::tip_wrench(&j, &[1.0, 1.0], WrenchSolver::Dls { damping: -1.0 }, 0.01).unwrap_err();
    assert!(e.to_string().contains("damping"), "{e}");
    let e = statics::tip_wrench(&j, &[1.0, 1.0], WrenchSolver::Pinv { rcond: 2.0 }, 0.01).unwrap_err();
    assert!(e.to_string().contains("rcond"), "{e}");
    let e = statics::tip_wrench(&j, &[1.0, 1.0], WrenchSolver::default(), 0.0).unwrap_err();
    assert!(e.to_string().contains("near"), "{e}");
    let mut tau = vec![0.0; 3];
    let e = statics::joint_torques(&j, &[1.0, 2.0], &mut tau).unwrap_err();
    assert!(matches!(e, Error::SizeMismatch { expected: 2, got: 3, .. }), "{e}");
}

#[test]
fn twist_and_wrench_frame_changes_preserve_power() {
    let mut rng = Rng::new(SEED ^ 7);
    for _ in 0..cases() {
        let r = common::exp_so3(&(rng.unit_vector3() * rng.uniform(0.0, 3.1)));
        let p = rng.vector3(-1.0, 1.0);
        let pose = SE3::new(r, p);
        let t = Twist::new(rng.vector3(-1.0, 1.0), rng.vector3(-1.0, 1.0));
        let w = Wrench::new(rng.vector3(-5.0, 5.0), rng.vector3(-5.0, 5.0));
        let t2 = pose.act_twist(&t);
        let w2 = pose.act_wrench(&w);
        // omega2 = omega1 (rotated), v2 = v1 + omega x r (the notes' rule)
        assert!((t2.angular - r * t.angular).norm() < 1e-12);
        assert!((t2.linear - (r * t.linear + p.cross(&(r * t.angular)))).norm() < 1e-12);
        assert!((w2.force - r * w.force).norm() < 1e-12);
        assert!((w.power(&t) - w2.power(&t2)).abs() < 1e-10);
        // adjoint and its dual as matrices
        let ad: Matrix6<f64> = pose.adjoint();
        let add: Matrix6<f64> = pose.adjoint_dual();
        assert!((ad * t.to_vector() - t2.to_vector()).norm() < 1e-12);
        assert!((add * w.to_vector() - w2.to_vector()).norm() < 1e-12);
        assert!((add - ad.try_inverse().unwrap().transpose()).norm() < 1e-10);
    }
}

#[test]
fn force_ellipsoid_is_dual_to_velocity_ellipsoid() {
    let robot = robots::panda().unwrap();
    let mut data = robot.data();
    let q = robot.neutral();
    let j = robot.jacobian(&mut data, &q, Reference::World).unwrap().clone();
    let v = statics::velocity_ellipsoid(&j).unwrap();
    let f = statics::force_ellipsoid(&j).unwrap();
    assert_eq!(v.axes, f.axes);
    for (a, b) in v.lengths.iter().zip(f.lengths.iter()) {
        assert!((a * b - 1.0).abs() < 1e-12);
    }
    // |J^T u_i| = sigma_i: a wrench along axis i of length 1/sigma_i needs unit torque
    for i in 0..6 {
        let u = v.axes.column(i);
        let tau = j.transpose() * u * f.lengths[i];
        assert!((tau.norm() - 1.0).abs() < 1e-9);
    }
    // orthonormal axes
    assert!((v.axes.transpose() * &v.axes - DMatrix::identity(6, 6)).norm() < 1e-10);
    // a rank-deficient J: the lost axis is completed and its force length is infinite
    let p = robots::planar2(1.0, 1.0).unwrap();
    let j6 = p.jacobian(&mut p.data(), &[0.3, 0.0], Reference::World).unwrap().clone();
    let j = j6.rows(0, 2).into_owned();
    let f = statics::force_ellipsoid(&j).unwrap();
    assert!(f.lengths[1] > 1e12);
    assert!((f.axes.column(1).norm() - 1.0).abs() < 1e-12);
}

/// The notes' worked example: a 6-axis load cell halfway along link 2 of
/// the planar 3-link arm; its reading, in its own frame (x along link 2),
/// as the wrench at the end effector (the tip of link 3, in its frame):
/// `f_eff = R f_s`, `m_eff = R m_s + r x (R f_s)` with
/// `R = [[c3, s3, 0], [-s3, c3, 0], [0, 0, 1]]` and
/// `r = [-l3 - (l2/2) c3, (l2/2) s3, 0]`, i.e. the 6x6 matrix of the notes
/// `[[R, 0], [S(r) R, R]]`, whose lower-left block is
/// `[[0, 0, (l2/2) s3], [0, 0, l3 + (l2/2) c3], [l3 s3, -l3 c3 - l2/2, 0]]`.
#[test]
fn load_cell_on_link_two_gives_the_end_effector_wrench() {
    let (l1, l2, l3) = (1.0, 0.8, 0.5);
    let arm = robots::planar3(l1, l2, l3).unwrap();
    let sensor_offset = SE3::from_translation(Vector3::new(-l2 / 2.0, 0.0, 0.0));
    let model =
        arm.with_tip("link2").unwrap().with_tool("load_cell", sensor_offset).unwrap().with_tip("link3").unwrap();
    let sensor = model.frame_id("load_cell").unwrap();
    let eff = model.frame_id("link3").unwrap();
    let mut data = model.data();
    let mut rng = Rng::new(SEED ^ 3);
    for _ in 0..cases() {
        let q = rng.vec(3, -3.0, 3.0);
        let (s3, c3) = q[2].sin_cos();
        let reading = Wrench::new(rng.vector3(-10.0, 10.0), rng.vector3(-2.0, 2.0));
        let at_eff = model.wrench_to_frame(&mut data, &q, &reading, sensor, eff).unwrap();
        let r = Matrix3::new(c3, s3, 0.0, -s3, c3, 0.0, 0.0, 0.0, 1.0);
        let lower =
            Matrix3::new(0.0, 0.0, l2 / 2.0 * s3, 0.0, 0.0, l3 + l2 / 2.0 * c3, l3 * s3, -l3 * c3 - l2 / 2.0, 0.0);
        let mut notes = Matrix6::zeros();
        notes.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
        notes.fixed_view_mut::<3, 3>(3, 0).copy_from(&lower);
        notes.fixed_view_mut::<3, 3>(3, 3).copy_from(&r);
        let expected: Vector6<f64> = notes * reading.to_vector();
        assert!((at_eff.to_vector() - expected).norm() < 1e-12, "q = {q:?}");
        // and back: the end-effector wrench seen at the sensor is the reading
        let back = model.wrench_to_frame(&mut data, &q, &at_eff, eff, sensor).unwrap();
        assert!((back.to_vector() - reading.to_vector()).norm() < 1e-12);
        // the same load seen in the base frame from either reading agrees
        let base = model.base();
        let a = model.wrench_to_frame(&mut data, &q, &reading, sensor, base).unwrap();
        let b = model.wrench_to_frame(&mut data, &q, &at_eff, eff, base).unwrap();
        assert!((a.to_vector() - b.to_vector()).norm() < 1e-12);
        // a twist of the end-effector body at the sensor point: omega equal, v shifted
        let t = Twist::new(rng.vector3(-1.0, 1.0), Vector3::new(0.0, 0.0, rng.uniform(-1.0, 1.0)));
        let t_eff = model.twist_to_frame(&mut data, &q, &t, sensor, eff).unwrap();
        assert!((t_eff.angular - r * t.angular).norm() < 1e-12);
        assert!(
            (a.power(&model.twist_to_frame(&mut data, &q, &t, sensor, base).unwrap()) - reading.power(&t)).abs() < 1e-9
        );
    }
}

#[test]
fn tip_wrench_into_reuses_buffers_and_matches() {
    let robot = robots::panda().unwrap();
    let mut data = robot.data();
    let mut ws = diffik::linalg::LinalgWorkspace::new(6, 7);
    let mut out =
        statics::tip_wrench(&DMatrix::<f64>::identity(6, 7), &[0.0; 7], WrenchSolver::default(), 0.01).unwrap();
    let mut rng = Rng::new(SEED ^ 9);
    for _ in 0..cases() {
        let q = rng.vec(7, -2.0, 2.0);
        let j = robot.jacobian(&mut data, &q, Reference::World).unwrap().clone();
        let tau = rng.vec(7, -5.0, 5.0);
        for solver in [WrenchSolver::default(), WrenchSolver::Dls { damping: 0.1 }] {
            statics::tip_wrench_into(&mut ws, &j, &tau, solver, NEAR_SINGULAR_RCOND, &mut out).unwrap();
            let fresh = statics::tip_wrench(&j, &tau, solver, NEAR_SINGULAR_RCOND).unwrap();
            assert_eq!(out, fresh);
            // least squares: the residual is orthogonal to the range of J^T
            if solver == WrenchSolver::default() {
                assert!((&j * &out.residual).norm() < 1e-9 * (1.0 + out.wrench.norm()));
            }
        }
    }
    let mut small =
        statics::tip_wrench(&DMatrix::<f64>::identity(2, 2), &[0.0; 2], WrenchSolver::default(), 0.01).unwrap();
    let j = robot.jacobian(&mut data, &robot.neutral(), Reference::World).unwrap().clone();
    let e = statics::tip_wrench_into(&mut ws, &j, &[0.0; 7], WrenchSolver::default(), 0.01, &mut small).unwrap_err();
    assert!(matches!(e, Error::SizeMismatch { expected: 6, got: 2, .. }), "{e}");
}
