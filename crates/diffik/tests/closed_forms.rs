//! Closed-form Jacobians and poses of the lecture notes' arms and the PUMA 560.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::f64::consts::{FRAC_PI_2, PI};

use common::{assert_close, cases, random_q, Rng, SEED};
use diffik::{robots, Reference};
use nalgebra::{Matrix2, Matrix2x3, Matrix3, Vector3};

#[test]
fn planar2_position_jacobian_and_its_determinant() {
    let mut rng = Rng::new(SEED);
    for _ in 0..cases() {
        let (l1, l2) = (rng.uniform(0.2, 2.5), rng.uniform(0.2, 2.5));
        let model = robots::planar2(l1, l2).unwrap();
        let mut data = model.data();
        let q = random_q(&model, &mut rng);
        let (s1, c1) = q[0].sin_cos();
        let (s12, c12) = (q[0] + q[1]).sin_cos();
        let j = model.jacobian(&mut data, &q, Reference::World).unwrap();
        let j_pos: Matrix2<f64> = j.fixed_view::<2, 2>(0, 0).into_owned();
        let want = Matrix2::new(-l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12);
        assert_close(&j_pos, &want, 1e-14, "planar2 J_pos");
        let det = j_pos.determinant();
        assert!((det - l1 * l2 * q[1].sin()).abs() < 1e-13, "det J = {det}, l1 l2 s2 = {}", l1 * l2 * q[1].sin());
        // The tip: (l1 c1 + l2 c12, l1 s1 + l2 s12).
        let p = model.fk(&mut data, &q).unwrap().translation;
        assert_close(&p, &Vector3::new(l1 * c1 + l2 * c12, l1 * s1 + l2 * s12, 0.0), 1e-14, "planar2 tip");
    }
}

#[test]
fn planar2_stretched_out_is_singular() {
    // The notes' boundary singularity: theta1 = theta2 = 0 gives J = [[0, 0], [l1 + l2, l2]].
    let (l1, l2) = (1.5, 0.75);
    let model = robots::planar2(l1, l2).unwrap();
    let mut data = model.data();
    for theta2 in [0.0, PI] {
        let j = model.jacobian(&mut data, &[0.0, theta2], Reference::World).unwrap();
        let j_pos: Matrix2<f64> = j.fixed_view::<2, 2>(0, 0).into_owned();
        let reach = if theta2 == 0.0 { l1 + l2 } else { l1 - l2 };
        let l2_signed = if theta2 == 0.0 { l2 } else { -l2 };
        assert_close(&j_pos, &Matrix2::new(0.0, 0.0, reach, l2_signed), 1e-15, "stretched / folded");
        assert!(j_pos.determinant().abs() < 1e-15);
    }
}

#[test]
fn planar3_position_jacobian() {
    let mut rng = Rng::new(SEED ^ 1);
    for _ in 0..cases() {
        let (l1, l2, l3) = (rng.uniform(0.2, 2.0), rng.uniform(0.2, 2.0), rng.uniform(0.2, 2.0));
        let model = robots::planar3(l1, l2, l3).unwrap();
        let mut data = model.data();
        let q = random_q(&model, &mut rng);
        let (s1, c1) = q[0].sin_cos();
        let (s12, c12) = (q[0] + q[1]).sin_cos();
        let (s123, c123) = (q[0] + q[1] + q[2]).sin_cos();
        let want = Matrix2x3::new(
            -l1 * s1 - l2 * s12 - l3 * s123,
            -l2 * s12 - l3 * s123,
            -l3 * s123,
            l1 * c1 + l2 * c12 + l3 * c123,
            l2 * c12 + l3 * c123,
            l3 * c123,
        );
        let j = model.jacobian(&mut data, &q, Reference::World).unwrap();
        let got: Matrix2x3<f64> = j.fixed_view::<2, 3>(0, 0).into_owned();
        assert_close(&got, &want, 1e-14, "planar3 J_pos");
    }
}

#[test]
fn three_link_spatial_arm_position_jacobian_is_the_notes_matrix() {
    let mut rng = Rng::new(SEED ^ 2);
    for _ in 0..cases() {
        let (l1, l2, l3) = (rng.uniform(0.2, 2.0), rng.uniform(0.2, 2.0), rng.uniform(0.2, 2.0));
        let model = robots::three_link(l1, l2, l3).unwrap();
        let mut data = model.data();
        let q = random_q(&model, &mut rng);
        let (s1, c1) = q[0].sin_cos();
        let (s2, c2) = q[1].sin_cos();
        let (s23, c23) = (q[1] + q[2]).sin_cos();
        let reach = l2 * c2 + l3 * c23;
        let height = l2 * s2 + l3 * s23;
        #[rustfmt::skip]
        let want = Matrix3::new(
            -s1 * reach, -c1 * height, -l3 * c1 * s23,
             c1 * reach, -s1 * height, -l3 * s1 * s23,
             0.0,         reach,        l3 * c23,
        );
        let j = model.jacobian(&mut data, &q, Reference::World).unwrap();
        let got: Matrix3<f64> = j.fixed_view::<3, 3>(0, 0).into_owned();
        assert_close(&got, &want, 1e-14, "three_link J_pos");
        // The waist turns about the vertical, shoulder and elbow about one horizontal axis.
        let p = model.fk(&mut data, &q).unwrap().translation;
        assert_close(&p, &Vector3::new(c1 * reach, s1 * reach, l1 + height), 1e-14, "three_link tip");
    }
}

fn wrist_j_rot(q: &[f64]) -> Matrix3<f64> {
    let model = robots::spherical_wrist().unwrap();
    let mut data = model.data();
    let j = model.jacobian(&mut data, q, Reference::World).unwrap();
    // The three axes meet at the tip: no linear velocity.
    assert_eq!(j.rows(0, 3).norm(), 0.0);
    j.fixed_view::<3, 3>(3, 0).into_owned()
}

#[test]
fn spherical_wrist_rotation_jacobian_is_the_notes_matrix() {
    let mut rng = Rng::new(SEED ^ 3);
    for _ in 0..cases() {
        let q = rng.vec(3, -PI, PI);
        let (s4, c4) = q[0].sin_cos();
        let (s5, c5) = q[1].sin_cos();
        #[rustfmt::skip]
        let want = Matrix3::new(
            0.0, s4, -c4 * s5,
            1.0, 0.0, c5,
            0.0, c4, s4 * s5,
        );
        let j_rot = wrist_j_rot(&q);
        assert_close(&j_rot, &want, 1e-15, "spherical wrist J_rot");
        let det = j_rot.determinant();
        assert!((det + q[1].sin()).abs() < 1e-14, "det J_rot = {det}, -sin(theta5) = {}", -q[1].sin());
    }
}

#[test]
fn spherical_wrist_at_its_singularity_has_aligned_roll_axes() {
    for (theta5, sign) in [(0.0, 1.0), (PI, -1.0)] {
        let j_rot = wrist_j_rot(&[0.6, theta5, -1.1]);
        // Columns 1 and 3 (the two roll axes) coincide, up to direction.
        assert_close(&j_rot.column(2).into_owned(), &(j_rot.column(0) * sign), 1e-15, "roll axes");
        assert!(j_rot.determinant().abs() < 1e-15);
        assert_eq!(j_rot.rank(1e-12), 2);
    }
}

const INCH: f64 = 0.0254;

/// PUMA 560 (Robotics Toolbox standard DH): d1 = 26.45 in, a2 = 0.4318,
/// a3 = 0.0203, d3 = 0.15005, d4 = 0.4318, alpha = (pi/2, 0, -pi/2, pi/2, -pi/2, 0).
///
/// q = qz: T1 = Tz(d1) Rx(pi/2), T2 = Tx(a2), T3 = Tz(d3) Tx(a3) Rx(-pi/2),
/// T4 = Tz(d4) Rx(pi/2), T5 = Rx(-pi/2), T6 = I. Frame 1 has z1 = -y0, so d3
/// goes along -y0; the twists cancel to R = I, and
/// p = (a2 + a3, -d3, d1 + d4) = (0.4521, -0.15005, 1.10363).
#[test]
fn puma560_zero_pose_by_hand() {
    let model = robots::puma560().unwrap();
    let mut data = model.data();
    let t = model.fk(&mut data, &[0.0; 6]).unwrap();
    let (d1, a2, a3, d3, d4) = (26.45 * INCH, 0.4318, 0.0203, 0.15005, 0.4318);
    assert_close(&t.rotation, &Matrix3::identity(), 1e-15, "qz rotation");
    assert_close(&t.translation, &Vector3::new(a2 + a3, -d3, d1 + d4), 1e-15, "qz position");
    assert_close(&t.translation, &Vector3::new(0.4521, -0.15005, 1.10363), 1e-12, "qz position (digits)");
}

/// q = qr = (0, pi/2, -pi/2, 0, 0, 0), the vertical READY pose: link 2
/// points up, joint 3 brings the frame back to base axes, so R = I and
/// p = (a3, -d3, d1 + a2 + d4) = (0.0203, -0.15005, 1.53543).
#[test]
fn puma560_ready_pose_by_hand() {
    let model = robots::puma560().unwrap();
    let mut data = model.data();
    let t = model.fk(&mut data, &[0.0, FRAC_PI_2, -FRAC_PI_2, 0.0, 0.0, 0.0]).unwrap();
    let (d1, a2, a3, d3, d4) = (26.45 * INCH, 0.4318, 0.0203, 0.15005, 0.4318);
    assert_close(&t.rotation, &Matrix3::identity(), 1e-15, "qr rotation");
    assert_close(&t.translation, &Vector3::new(a3, -d3, d1 + a2 + d4), 1e-15, "qr position");
}

#[test]
fn puma560_limits_are_the_robotics_toolbox_ones() {
    let model = robots::puma560().unwrap();
    let deg = PI / 180.0;
    let want = [(-160.0, 160.0), (-45.0, 225.0), (-225.0, 45.0), (-110.0, 170.0), (-100.0, 100.0), (-266.0, 266.0)];
    for (j, (lo, hi)) in model.joints().iter().zip(want) {
        assert!((j.lower - lo * deg).abs() < 1e-15 && (j.upper - hi * deg).abs() < 1e-15, "{}", j.name);
    }
}
