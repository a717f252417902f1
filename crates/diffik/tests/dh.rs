//! Denavit–Hartenberg tables: standard and modified describe the same
//! robots, prismatic rows, joint offsets, tool transforms.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::f64::consts::FRAC_PI_2;

use common::{assert_close, assert_pose_close, cases, exp_so3, fd_jacobian, random_q, Rng, SEED};
use diffik::{robots, DhConvention, DhRow, JointKind, Model, Reference, SE3};
use nalgebra::{Matrix3, Matrix6x3, Vector3};

fn rot_z(q: f64) -> SE3 {
    SE3::new(exp_so3(&(Vector3::z() * q)), Vector3::zeros())
}

fn trans_z(d: f64) -> SE3 {
    SE3::from_translation(Vector3::new(0.0, 0.0, d))
}

#[test]
fn planar_two_link_arm_both_ways() {
    let mut rng = Rng::new(SEED);
    for _ in 0..cases() {
        let (l1, l2) = (rng.uniform(0.2, 2.0), rng.uniform(0.2, 2.0));
        let standard = [DhRow::revolute(l1, 0.0, 0.0), DhRow::revolute(l2, 0.0, 0.0)];
        // Modified: row i holds a_{i-1}; the last link length becomes a tool.
        let modified = [DhRow::revolute(0.0, 0.0, 0.0), DhRow::revolute(l1, 0.0, 0.0)];
        let tool = SE3::from_translation(Vector3::new(l2, 0.0, 0.0));
        let s = Model::from_dh("s", &standard, DhConvention::Standard, None).unwrap();
        let m = Model::from_dh("m", &modified, DhConvention::Modified, Some(tool)).unwrap();
        let q = rng.vec(2, -3.0, 3.0);
        let (mut ds, mut dm) = (s.data(), m.data());
        let (s1, c1) = q[0].sin_cos();
        let (s12, c12) = (q[0] + q[1]).sin_cos();
        let tip = Vector3::new(l1 * c1 + l2 * c12, l1 * s1 + l2 * s12, 0.0);
        assert_close(&s.fk(&mut ds, &q).unwrap().translation, &tip, 1e-14, "standard tip");
        assert_pose_close(&m.fk(&mut dm, &q).unwrap(), &s.fk(&mut ds, &q).unwrap(), 1e-14, "modified tip");
        // Modified frame 2 sits on joint 2, at the elbow; standard frame 1 is there too.
        let elbow = Vector3::new(l1 * c1, l1 * s1, 0.0);
        let m2 = m.fk_frame(&mut dm, &q, m.frame_id("link2").unwrap()).unwrap();
        let s1_frame = s.fk_frame(&mut ds, &q, s.frame_id("link1").unwrap()).unwrap();
        assert_close(&m2.translation, &elbow, 1e-14, "modified link2");
        assert_close(&s1_frame.translation, &elbow, 1e-14, "standard link1");
        for reference in [Reference::World, Reference::Body, Reference::Space] {
            let js = s.jacobian(&mut ds, &q, reference).unwrap().clone();
            assert_close(m.jacobian(&mut dm, &q, reference).unwrap(), &js, 1e-14, "same Jacobian");
        }
    }
}

/// The PUMA 560 of the Robotics Toolbox rewritten as a modified table:
/// row i takes a_{i-1}, alpha_{i-1} from standard row i-1, and d_i, theta_i
/// from standard row i; the standard last (a_6, alpha_6) is the tool.
#[test]
fn puma560_in_modified_dh_is_the_same_robot() {
    let puma = robots::puma560().unwrap();
    let deg = std::f64::consts::PI / 180.0;
    let inch = 0.0254;
    let std_rows: [(f64, f64, f64); 6] = [
        (0.0, FRAC_PI_2, 26.45 * inch),
        (0.4318, 0.0, 0.0),
        (0.0203, -FRAC_PI_2, 0.15005),
        (0.0, FRAC_PI_2, 0.4318),
        (0.0, -FRAC_PI_2, 0.0),
        (0.0, 0.0, 0.0),
    ];
    let limits = [(-160.0, 160.0), (-45.0, 225.0), (-225.0, 45.0), (-110.0, 170.0), (-100.0, 100.0), (-266.0, 266.0)];
    let rows: Vec<DhRow> = (0..6)
        .map(|i| {
            let (a, alpha) = if i == 0 { (0.0, 0.0) } else { (std_rows[i - 1].0, std_rows[i - 1].1) };
            DhRow::revolute(a, alpha, std_rows[i].2).with_limits(limits[i].0 * deg, limits[i].1 * deg)
        })
        .collect();
    let modified = Model::from_dh("puma_mdh", &rows, DhConvention::Modified, None).unwrap();
    assert_eq!(modified.lower(), puma.lower());
    assert_eq!(modified.upper(), puma.upper());
    let (mut dp, mut dm) = (puma.data(), modified.data());
    let mut rng = Rng::new(SEED ^ 1);
    for _ in 0..cases() {
        let q = random_q(&puma, &mut rng);
        assert_pose_close(&modified.fk(&mut dm, &q).unwrap(), &puma.fk(&mut dp, &q).unwrap(), 1e-14, "tip");
        // Frames matched: modified frame i = standard frame i-1 * Rz(q_i) Tz(d_i).
        for i in 1..=6 {
            let prev = if i == 1 { puma.base() } else { puma.frame_id(&format!("link{}", i - 1)).unwrap() };
            let want = puma.fk_frame(&mut dp, &q, prev).unwrap().mul(&rot_z(q[i - 1])).mul(&trans_z(std_rows[i - 1].2));
            let got = modified.fk_frame(&mut dm, &q, modified.frame_id(&format!("link{i}")).unwrap()).unwrap();
            assert_pose_close(&got, &want, 1e-14, &format!("modified frame {i}"));
        }
        for reference in [Reference::World, Reference::Body, Reference::Space] {
            let jp = puma.jacobian(&mut dp, &q, reference).unwrap().clone();
            assert_close(modified.jacobian(&mut dm, &q, reference).unwrap(), &jp, 1e-14, "PUMA Jacobian");
        }
    }
}

/// Craig's PUMA 560 table (Introduction to Robotics, table 3.4) and his
/// closed form for the wrist position (eq. 3.14):
/// p = (c1 r - d3 s1, s1 r + d3 c1, -a3 s23 - a2 s2 - d4 c23), r = a2 c2 + a3 c23 - d4 s23.
#[test]
fn craig_puma560_in_modified_dh() {
    let (a2, a3, d3, d4) = (0.4318, 0.0203, 0.15005, 0.4318);
    let h = FRAC_PI_2;
    let rows = [
        DhRow::revolute(0.0, 0.0, 0.0),
        DhRow::revolute(0.0, -h, 0.0),
        DhRow::revolute(a2, 0.0, d3),
        DhRow::revolute(a3, -h, d4),
        DhRow::revolute(0.0, h, 0.0),
        DhRow::revolute(0.0, -h, 0.0),
    ];
    let model = Model::from_dh("craig_puma", &rows, DhConvention::Modified, None).unwrap();
    let mut data = model.data();
    let mut rng = Rng::new(SEED ^ 2);
    for _ in 0..cases() {
        let q = rng.vec(6, -3.0, 3.0);
        let (s1, c1) = q[0].sin_cos();
        let (s2, c2) = q[1].sin_cos();
        let (s23, c23) = (q[1] + q[2]).sin_cos();
        let r = a2 * c2 + a3 * c23 - d4 * s23;
        let want = Vector3::new(c1 * r - d3 * s1, s1 * r + d3 * c1, -a3 * s23 - a2 * s2 - d4 * c23);
        assert_close(&model.fk(&mut data, &q).unwrap().translation, &want, 1e-14, "Craig PUMA wrist");
        let jac = model.jacobian(&mut data, &q, Reference::World).unwrap().clone();
        assert_close(&jac, &fd_jacobian(&model, &q, model.tip(), Reference::World, 1e-6), 1e-8, "Craig PUMA J");
    }
    // q = 0 by hand: forearm hanging down, R = diag(1, -1, -1).
    let t = model.fk(&mut data, &[0.0; 6]).unwrap();
    assert_close(&t.rotation, &Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0)), 1e-15, "Craig q = 0");
    assert_close(&t.translation, &Vector3::new(a2 + a3, d3, -d4), 1e-15, "Craig q = 0");
}

/// A cylindrical R-P-P arm: waist about z at height h, vertical lift q2,
/// radial reach q3. p = (-q3 s1, q3 c1, h + q2).
fn cylindrical(convention: DhConvention, h: f64) -> Model {
    let rows = match convention {
        DhConvention::Standard => {
            [DhRow::revolute(0.0, 0.0, h), DhRow::prismatic(0.0, -FRAC_PI_2, 0.0), DhRow::prismatic(0.0, 0.0, 0.0)]
        }
        DhConvention::Modified => {
            [DhRow::revolute(0.0, 0.0, h), DhRow::prismatic(0.0, 0.0, 0.0), DhRow::prismatic(0.0, -FRAC_PI_2, 0.0)]
        }
    };
    Model::from_dh("cylindrical", &rows, convention, None).unwrap()
}

#[test]
fn prismatic_rows() {
    let h = 0.8;
    let mut rng = Rng::new(SEED ^ 3);
    for convention in [DhConvention::Standard, DhConvention::Modified] {
        let model = cylindrical(convention, h);
        assert_eq!(model.joints()[1].kind, JointKind::Prismatic);
        assert_eq!((model.joints()[2].lower, model.joints()[2].upper), (0.0, 1.0));
        let mut data = model.data();
        for _ in 0..cases() {
            let q = random_q(&model, &mut rng);
            let (s1, c1) = q[0].sin_cos();
            let p = model.fk(&mut data, &q).unwrap().translation;
            assert_close(&p, &Vector3::new(-q[2] * s1, q[2] * c1, h + q[1]), 1e-15, "cylindrical tip");
            let j = model.jacobian(&mut data, &q, Reference::World).unwrap();
            #[rustfmt::skip]
            let want = Matrix6x3::new(
                -q[2] * c1, 0.0, -s1,
                -q[2] * s1, 0.0, c1,
                0.0, 1.0, 0.0,
                0.0, 0.0, 0.0,
                0.0, 0.0, 0.0,
                1.0, 0.0, 0.0,
            );
            let got: Matrix6x3<f64> = j.fixed_columns::<3>(0).into_owned();
            assert_close(&got, &want, 1e-15, &format!("{convention:?} cylindrical J"));
        }
    }
}

#[test]
fn offsets_add_to_the_joint_variable() {
    let mut rng = Rng::new(SEED ^ 4);
    let plain =
        [DhRow::revolute(0.3, FRAC_PI_2, 0.2), DhRow::prismatic(0.1, -FRAC_PI_2, 0.4), DhRow::revolute(0.5, 0.3, 0.0)];
    let offsets = [0.7, 0.25, -1.2];
    let shifted: Vec<DhRow> = plain.iter().zip(offsets).map(|(r, o)| r.with_offset(o)).collect();
    assert_eq!(shifted[0].theta, 0.7);
    assert_eq!(shifted[1].d, 0.25);
    assert_eq!(shifted[1].theta, 0.4);
    for convention in [DhConvention::Standard, DhConvention::Modified] {
        let a = Model::from_dh("plain", &plain, convention, None).unwrap();
        let b = Model::from_dh("offset", &shifted, convention, None).unwrap();
        let (mut da, mut db) = (a.data(), b.data());
        for _ in 0..cases() {
            let q = rng.vec(3, -1.0, 1.0);
            let q_shifted: Vec<f64> = q.iter().zip(offsets).map(|(x, o)| x + o).collect();
            let tb = b.fk(&mut db, &q).unwrap();
            assert_pose_close(&tb, &a.fk(&mut da, &q_shifted).unwrap(), 1e-14, &format!("{convention:?} offsets"));
            let ja = a.jacobian(&mut da, &q_shifted, Reference::Body).unwrap().clone();
            assert_close(b.jacobian(&mut db, &q, Reference::Body).unwrap(), &ja, 1e-14, "offset Jacobian");
        }
    }
}

#[test]
fn tool_transform_is_the_tip() {
    let rows = [DhRow::revolute(0.0, FRAC_PI_2, 0.4), DhRow::revolute(0.6, 0.0, 0.0), DhRow::revolute(0.5, 0.0, 0.1)];
    let tool = SE3::from_xyz_rpy([0.05, -0.02, 0.12], [0.3, -0.4, 1.0]);
    let mut rng = Rng::new(SEED ^ 5);
    for convention in [DhConvention::Standard, DhConvention::Modified] {
        let bare = Model::from_dh("bare", &rows, convention, None).unwrap();
        let tooled = Model::from_dh("tooled", &rows, convention, Some(tool)).unwrap();
        assert_eq!(bare.frame_names(), ["base", "link1", "link2", "link3"]);
        assert_eq!(tooled.frame_names(), ["base", "link1", "link2", "link3", "tool"]);
        assert_eq!(tooled.joint_names(), ["joint1", "joint2", "joint3"]);
        assert_eq!(bare.tip_frame().name, "link3");
        assert_eq!(tooled.tip_frame().name, "tool");
        let (mut d1, mut d2) = (bare.data(), tooled.data());
        for _ in 0..cases() {
            let q = random_q(&bare, &mut rng);
            let want = bare.fk(&mut d1, &q).unwrap().mul(&tool);
            assert_pose_close(&tooled.fk(&mut d2, &q).unwrap(), &want, 1e-15, "tool pose");
            let j = tooled.jacobian(&mut d2, &q, Reference::Body).unwrap().clone();
            assert_close(&j, &fd_jacobian(&tooled, &q, tooled.tip(), Reference::Body, 1e-6), 1e-8, "tool J");
        }
    }
}

#[test]
fn standard_frames_sit_at_the_end_of_each_link() {
    // Standard DH frame i is T_1 ... T_i with T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
    let rows = [DhRow::revolute(0.2, 0.5, 0.3), DhRow::revolute(0.4, -0.7, 0.1), DhRow::prismatic(0.3, 1.1, 0.2)];
    let model = Model::from_dh("chain", &rows, DhConvention::Standard, None).unwrap();
    let mut data = model.data();
    let mut rng = Rng::new(SEED ^ 6);
    for _ in 0..cases() {
        let q = random_q(&model, &mut rng);
        let mut t = SE3::identity();
        for (i, r) in rows.iter().enumerate() {
            let (theta, d) = if r.kind == JointKind::Prismatic { (r.theta, r.d + q[i]) } else { (r.theta + q[i], r.d) };
            let tx = SE3::from_translation(Vector3::new(r.a, 0.0, 0.0));
            let rx = SE3::new(exp_so3(&(Vector3::x() * r.alpha)), Vector3::zeros());
            t = t.mul(&rot_z(theta)).mul(&trans_z(d)).mul(&tx).mul(&rx);
            let got = model.fk_frame(&mut data, &q, model.frame_id(&format!("link{}", i + 1)).unwrap()).unwrap();
            assert_pose_close(&got, &t, 1e-15, &format!("frame {}", i + 1));
        }
    }
}
