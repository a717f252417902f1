//! Orientation error: axis-angle and quaternion errors exact near 0 and pi
//! in both frames, Euler differences as a small-angle approximation and
//! where it fails.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::f64::consts::PI;

use common::{cases, Rng, SEED};
use diffik::spatial::{
    euler_rate_matrix, euler_to_matrix, matrix_to_euler, orientation_error, ErrorAxes, EulerConvention,
    OrientationErrorKind as Kind,
};
use diffik::Error;
use nalgebra::{Matrix3, Vector3};

/// Rodrigues' formula written out here, independent of the crate's.
fn rot(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let k = axis.normalize();
    let s = Matrix3::new(0.0, -k.z, k.y, k.z, 0.0, -k.x, -k.y, k.x, 0.0);
    Matrix3::identity() + s * angle.sin() + s * s * (1.0 - angle.cos())
}

fn random_rotation(rng: &mut Rng) -> Matrix3<f64> {
    rot(&rng.unit_vector3(), rng.uniform(0.0, PI))
}

fn err(rc: &Matrix3<f64>, rd: &Matrix3<f64>, kind: Kind, axes: ErrorAxes) -> Vector3<f64> {
    orientation_error(rc, rd, kind, axes).unwrap()
}

#[test]
fn axis_angle_is_the_rotation_vector_in_either_frame() {
    let mut rng = Rng::new(SEED);
    for _ in 0..cases() {
        let rc = random_rotation(&mut rng);
        let k = rng.unit_vector3();
        let theta = rng.uniform(0.0, PI);
        // R_d = R_c exp(theta k): k is in the current axes
        let rd = rc * rot(&k, theta);
        let current = err(&rc, &rd, Kind::AxisAngle, ErrorAxes::Current);
        let base = err(&rc, &rd, Kind::AxisAngle, ErrorAxes::Base);
        assert!((current - k * theta).norm() < 1e-12 * (1.0 + theta / (PI - theta)), "current axes: {current}");
        assert!((base - rc * k * theta).norm() < 1e-12 * (1.0 + theta / (PI - theta)), "base axes: {base}");
        // exp(e_base) R_c = R_d
        let back = rot(&base, base.norm()) * rc;
        assert!((back - rd).amax() < 1e-12);
    }
}

#[test]
fn axis_angle_and_quaternion_exact_near_zero_and_pi() {
    let mut rng = Rng::new(SEED ^ 1);
    let angles = [1e-12, 1e-9, 1e-6, 1e-3, PI - 1e-3, PI - 1e-6, PI - 1e-9];
    for _ in 0..cases() {
        let rc = random_rotation(&mut rng);
        let k = rng.unit_vector3();
        for &theta in &angles {
            let rd = rot(&k, theta) * rc; // base-axes error theta k
            let e = err(&rc, &rd, Kind::AxisAngle, ErrorAxes::Base);
            // the rounded entries of R fix the rotation only to ~eps, so the
            // error vector is compared absolutely: no loss near 0 or pi
            assert!((e - k * theta).norm() <= 16.0 * f64::EPSILON, "angle {theta}: e = {e}, want {}", k * theta);
            let v = err(&rc, &rd, Kind::Quaternion, ErrorAxes::Base);
            assert!(
                (v - k * (0.5 * theta).sin()).norm() <= 16.0 * f64::EPSILON,
                "angle {theta}: quaternion vector {v}"
            );
        }
    }
}

#[test]
fn at_exactly_pi_either_sign_is_the_same_rotation() {
    let k = Vector3::new(1.0, 2.0, -2.0) / 3.0;
    let rd = rot(&k, PI);
    let e = err(&Matrix3::identity(), &rd, Kind::AxisAngle, ErrorAxes::Base);
    assert!((e.norm() - PI).abs() < 1e-12);
    assert!((e / PI - k).norm() < 1e-8 || (e / PI + k).norm() < 1e-8, "{e}");
}

#[test]
fn quaternion_error_takes_the_short_way_round() {
    let mut rng = Rng::new(SEED ^ 2);
    for _ in 0..cases() {
        let rc = random_rotation(&mut rng);
        let k = rng.unit_vector3();
        // turning by more than pi about k is turning by 2 pi - theta about -k
        let theta = rng.uniform(PI + 1e-6, 2.0 * PI - 1e-6);
        let rd = rc * rot(&k, theta);
        let v = err(&rc, &rd, Kind::Quaternion, ErrorAxes::Current);
        let short = 2.0 * PI - theta;
        assert!((v + k * (0.5 * short).sin()).norm() < 1e-12, "{v} vs -{k} sin({short}/2)");
        let e = err(&rc, &rd, Kind::AxisAngle, ErrorAxes::Current);
        assert!((e + k * short).norm() < 1e-10);
        // and the quaternion vector points along the axis-angle error
        assert!(v.dot(&e) > 0.0);
    }
}

#[test]
fn quaternion_vector_is_about_half_the_axis_angle_for_small_errors() {
    let mut rng = Rng::new(SEED ^ 3);
    for _ in 0..cases() {
        let rc = random_rotation(&mut rng);
        let e = rng.unit_vector3() * 1e-3;
        let rd = rot(&e, e.norm()) * rc;
        let v = err(&rc, &rd, Kind::Quaternion, ErrorAxes::Base);
        // sin(t/2) = t/2 - t^3/48: relative gap 2e-8 at 1e-3 rad
        assert!((2.0 * v - e).norm() <= 1e-3f64.powi(3) / 24.0 * 1.01);
        assert!((2.0 * v - e).norm() > 0.0);
    }
}

/// Euler differences approximate `E(a_c)^-1 e` to second order in the error.
#[test]
fn euler_differences_are_a_first_order_approximation() {
    let mut rng = Rng::new(SEED ^ 4);
    for (kind, conv) in [(Kind::Zyz, EulerConvention::Zyz), (Kind::Rpy, EulerConvention::Rpy)] {
        for _ in 0..cases() {
            // away from gimbal lock: ZYZ theta and roll-pitch-yaw pitch well inside their ranges
            let a = match conv {
                EulerConvention::Zyz => {
                    Vector3::new(rng.uniform(-2.0, 2.0), rng.uniform(0.5, 2.5), rng.uniform(-2.0, 2.0))
                }
                EulerConvention::Rpy => {
                    Vector3::new(rng.uniform(-2.0, 2.0), rng.uniform(-1.0, 1.0), rng.uniform(-2.0, 2.0))
                }
            };
            let rc = euler_to_matrix(&a, conv);
            let dir = rng.unit_vector3();
            let mut previous = f64::INFINITY;
            for step in [1e-2, 1e-3] {
                let e = dir * step;
                let rd = rot(&e, step) * rc;
                let d = err(&rc, &rd, kind, ErrorAxes::Base);
                // E(a) d ~ e, with an O(step^2) remainder
                let gap = (euler_rate_matrix(&a, conv) * d - e).norm();
                assert!(gap < 50.0 * step * step, "{kind:?}: gap {gap:.2e} at step {step}");
                previous = previous.min(gap);
            }
            assert!(previous.is_finite());
        }
    }
}

#[test]
fn euler_differences_go_wrong_away_from_small_angles() {
    // 1. at a generic orientation the difference is not the rotation vector (E != I)
    let a = Vector3::new(0.3, 0.9, -0.4);
    let rc = euler_to_matrix(&a, EulerConvention::Rpy);
    let e = Vector3::new(1e-4, 0.0, 0.0);
    let rd = rot(&e, e.norm()) * rc;
    let d = err(&rc, &rd, Kind::Rpy, ErrorAxes::Base);
    let exact = err(&rc, &rd, Kind::AxisAngle, ErrorAxes::Base);
    assert!((d - exact).norm() > 0.3 * exact.norm(), "rpy diff {d} vs axis-angle {exact}");

    // 2. near ZYZ gimbal lock (theta small; the identity is on it) a tiny
    //    rotation changes the angles by order one
    let rc = euler_to_matrix(&Vector3::new(0.4, 1e-5, -0.2), EulerConvention::Zyz);
    let e = Vector3::new(1e-5, 0.0, 0.0);
    let rd = rot(&e, e.norm()) * rc;
    let d = err(&rc, &rd, Kind::Zyz, ErrorAxes::Base);
    assert!(d.norm() > 1e3 * e.norm(), "zyz diff {d} for an error of {}", e.norm());
    let exact = err(&rc, &rd, Kind::AxisAngle, ErrorAxes::Base);
    assert!((exact - e).norm() < 1e-15);

    // 3. a large error: even at the identity, where E = I for roll-pitch-yaw,
    //    the differences differ from the rotation vector
    let e = Vector3::new(1.0, 1.0, 0.0) * 0.8;
    let rd = rot(&e, e.norm());
    let d = err(&Matrix3::identity(), &rd, Kind::Rpy, ErrorAxes::Base);
    assert!((d - e).norm() > 0.1, "rpy diff {d} vs {e}");
    // while for a small error there it is close
    let e = Vector3::new(1.0, 1.0, 0.0) * 1e-4;
    let d = err(&Matrix3::identity(), &rot(&e, e.norm()), Kind::Rpy, ErrorAxes::Base);
    assert!((d - e).norm() < 1e-8, "small rpy diff {d} vs {e}");
}

#[test]
fn euler_differences_wrap_to_the_short_way() {
    let conv = EulerConvention::Rpy;
    let a_c = Vector3::new(0.1, 0.2, PI - 0.05);
    let a_d = Vector3::new(0.1, 0.2, -PI + 0.05);
    let d = err(&euler_to_matrix(&a_c, conv), &euler_to_matrix(&a_d, conv), Kind::Rpy, ErrorAxes::Base);
    assert!((d - Vector3::new(0.0, 0.0, 0.1)).norm() < 1e-12, "{d}");
    // sanity: the extraction round-trips
    assert!((matrix_to_euler(&euler_to_matrix(&a_c, conv), conv) - a_c).norm() < 1e-12);
}

#[test]
fn bad_inputs_are_errors() {
    let r = Matrix3::identity();
    let scaled = r * 1.1;
    match orientation_error(&scaled, &r, Kind::AxisAngle, ErrorAxes::Base) {
        Err(Error::InvalidParameter { name, reason }) => {
            assert_eq!(name, "R_current");
            assert!(reason.contains("rotation"), "{reason}");
        }
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
    let mut nan = r;
    nan[(1, 2)] = f64::NAN;
    match orientation_error(&r, &nan, Kind::Quaternion, ErrorAxes::Base) {
        Err(Error::NonFinite { what, index, .. }) => {
            assert_eq!(what, "R_desired");
            assert_eq!(index, 5);
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
    assert!(matches!(orientation_error(&r, &r, Kind::Zyz, ErrorAxes::Current), Err(Error::InvalidParameter { .. })));
    assert!(matches!(Kind::parse("euler"), Err(Error::UnknownName { .. })));
    assert_eq!(Kind::parse("axis_angle").unwrap(), Kind::AxisAngle);
    assert_eq!(ErrorAxes::parse("current").unwrap(), ErrorAxes::Current);
}
