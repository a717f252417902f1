//! Spatial maths: SO(3) and SE(3) exp/log, Rodrigues, quaternions, twists,
//! wrenches and the adjoint.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::f64::consts::PI;

use diffik::spatial::{
    angle_between, axis_angle, exp_se3, exp_so3, hat, is_rotation, log_se3, log_so3, orthonormalize, quaternion_error,
    rodrigues, rot_x, rot_y, rot_z, rotation_error, vee, Quaternion, Twist, Wrench, SE3,
};
use diffik::Error;
use nalgebra::{Matrix3, Matrix4, Matrix6, Vector3, Vector6};

/// xorshift64*: deterministic test numbers without a dependency.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(seed.max(1))
    }

    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    fn vector(&mut self, scale: f64) -> Vector3<f64> {
        Vector3::new(self.range(-scale, scale), self.range(-scale, scale), self.range(-scale, scale))
    }

    fn unit_vector(&mut self) -> Vector3<f64> {
        loop {
            let v = self.vector(1.0);
            let n = v.norm();
            if n > 0.1 && n <= 1.0 {
                return v / n;
            }
        }
    }

    /// Rotation vector with angle uniform in [0, pi).
    fn rotation_vector(&mut self) -> Vector3<f64> {
        self.unit_vector() * self.range(0.0, PI)
    }

    fn rotation(&mut self) -> Matrix3<f64> {
        exp_so3(&self.rotation_vector())
    }

    fn pose(&mut self) -> SE3 {
        SE3::new(self.rotation(), self.vector(2.0))
    }

    fn twist(&mut self) -> Twist {
        Twist::new(self.vector(1.0), self.vector(1.0))
    }
}

/// Largest absolute entry difference.
fn max_diff<const R: usize, const C: usize>(a: &nalgebra::SMatrix<f64, R, C>, b: &nalgebra::SMatrix<f64, R, C>) -> f64 {
    (a - b).amax()
}

/// The angles the brief singles out: tiny, just below pi, pi exactly.
const SPECIAL_ANGLES: [f64; 6] = [1e-12, 1e-8, 1e-4, 1e-2, PI - 1e-9, PI];

fn special_axes() -> Vec<Vector3<f64>> {
    let mut axes = vec![Vector3::x(), Vector3::y(), Vector3::z(), -Vector3::z()];
    axes.push(Vector3::new(1.0, 2.0, 3.0).normalize());
    axes.push(Vector3::new(-0.3, 0.1, 0.9).normalize());
    axes.push(Vector3::new(1e-5, -1.0, 1e-7).normalize());
    axes
}

// ---------------------------------------------------------------- SO(3)

#[test]
fn hat_is_the_cross_product_and_vee_inverts_it() {
    let mut rng = Rng::new(1);
    for _ in 0..100 {
        let (w, p) = (rng.vector(3.0), rng.vector(3.0));
        assert!(max_diff(&(hat(&w) * p), &w.cross(&p)) < 1e-14);
        assert_eq!(vee(&hat(&w)), w);
        assert_eq!(hat(&w).transpose(), -hat(&w));
    }
}

#[test]
fn exp_so3_is_a_rotation_by_the_vector_length_about_its_direction() {
    let mut rng = Rng::new(2);
    for _ in 0..200 {
        let w = rng.rotation_vector() * 1.5; // angles up to 1.5 pi
        let r = exp_so3(&w);
        assert!(is_rotation(&r, 1e-14), "not a rotation: {r}");
        assert!(max_diff(&(r * w), &w) < 1e-14, "axis not fixed");
        // A vector normal to the axis turns by the angle.
        let k = w.normalize();
        let n = k.cross(&rng.unit_vector()).normalize();
        let turned = r * n;
        let angle = k.dot(&n.cross(&turned)).atan2(n.dot(&turned));
        let expected = (w.norm() + PI).rem_euclid(2.0 * PI) - PI;
        assert!((angle - expected).abs() < 1e-13, "{angle} vs {expected}");
    }
    assert_eq!(exp_so3(&Vector3::zeros()), Matrix3::identity());
    assert!(max_diff(&exp_so3(&(Vector3::z() * 0.7)), &rot_z(0.7)) < 1e-15);
    assert!(max_diff(&exp_so3(&(Vector3::x() * -2.0)), &rot_x(-2.0)) < 1e-15);
    assert!(max_diff(&exp_so3(&(Vector3::y() * 3.0)), &rot_y(3.0)) < 1e-15);
}

#[test]
fn exp_so3_at_tiny_angles_matches_the_power_series() {
    for axis in special_axes() {
        for angle in [1e-12, 1e-8] {
            let k = hat(&(axis * angle));
            // The power series to K^4 is exact to rounding, entry by entry, at these angles.
            let series = Matrix3::identity() + k + k * k / 2.0 + k * k * k / 6.0 + k * k * k * k / 24.0;
            let r = exp_so3(&(axis * angle));
            assert!(max_diff(&r, &series) < 1e-16, "angle {angle}: {}", max_diff(&r, &series));
            // Off-diagonal entries, of size angle, keep full relative precision.
            for (i, j) in [(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)] {
                let err = (r[(i, j)] - series[(i, j)]).abs();
                assert!(err <= 4.0 * f64::EPSILON * series[(i, j)].abs(), "angle {angle} ({i}, {j}): {err:e}");
            }
        }
    }
}

#[test]
fn log_so3_inverts_exp_at_random_rotations() {
    let mut rng = Rng::new(3);
    for _ in 0..2000 {
        let w = rng.rotation_vector();
        let back = log_so3(&exp_so3(&w));
        assert!(max_diff(&back, &w) < 1e-14, "w = {w:?}, log = {back:?}");
    }
}

#[test]
fn log_so3_at_special_angles() {
    for axis in special_axes() {
        for angle in SPECIAL_ANGLES {
            let w = axis * angle;
            let r = exp_so3(&w);
            let back = log_so3(&r);
            if angle == PI {
                // w and -w are the same rotation here; either is right.
                let err = max_diff(&back, &w).min(max_diff(&back, &-w));
                assert!(err < 1e-14, "angle pi, axis {axis:?}: {back:?}");
            } else {
                // Relative: tiny angles must keep all their digits.
                let err = max_diff(&back, &w) / angle;
                assert!(err < 1e-14, "angle {angle:e}, axis {axis:?}: log = {back:?}, rel err {err:e}");
            }
            assert!(max_diff(&exp_so3(&back), &r) < 1e-15);
            assert!((back.norm() - angle).abs() <= 4e-16 * angle.max(1.0) + 1e-30);
        }
    }
}

#[test]
fn log_so3_is_exact_on_both_sides_of_its_small_angle_series() {
    // Below tan(theta) = 1/16 the angle comes from a series, above from atan2:
    // both keep every digit of small angles (relative error), and they meet.
    let mut rng = Rng::new(9);
    for i in 0..=400 {
        let angle = 1e-10 * (2e9_f64).powf(i as f64 / 400.0); // 1e-10 .. 0.2 rad
        let w = rng.unit_vector() * angle;
        let back = log_so3(&exp_so3(&w));
        let err = max_diff(&back, &w) / angle;
        assert!(err < 1e-15, "angle {angle:e}: rel err {err:e}");
    }
}

#[test]
fn log_so3_near_pi_keeps_the_sign_of_the_axis() {
    // Just below pi the antisymmetric part is tiny but still fixes the sign.
    let mut rng = Rng::new(4);
    for _ in 0..500 {
        let k = rng.unit_vector();
        for delta in [1e-3, 1e-6, 1e-9, 1e-12] {
            let w = k * (PI - delta);
            let back = log_so3(&exp_so3(&w));
            assert!(max_diff(&back, &w) < 1e-13, "delta {delta}: {w:?} -> {back:?}");
        }
    }
}

#[test]
fn log_so3_of_rotations_beyond_pi_takes_the_short_way() {
    let k = Vector3::new(2.0, -1.0, 0.5).normalize();
    let back = log_so3(&exp_so3(&(k * 1.5 * PI)));
    assert!(max_diff(&back, &(-k * 0.5 * PI)) < 1e-14);
    let back = log_so3(&exp_so3(&(k * 2.0 * PI)));
    assert!(back.norm() < 1e-14);
}

#[test]
fn rodrigues_matches_the_formula_and_exp() {
    let mut rng = Rng::new(5);
    for _ in 0..500 {
        let axis = rng.vector(2.0);
        let angle = rng.range(-4.0, 4.0);
        let r = rodrigues(&axis, angle).unwrap();
        let k = axis.normalize();
        let s = hat(&k);
        let formula = Matrix3::identity() + s * angle.sin() + s * s * (1.0 - angle.cos());
        assert!(max_diff(&r, &formula) < 1e-14);
        assert!(max_diff(&r, &exp_so3(&(k * angle))) < 1e-14);
    }
    for angle in SPECIAL_ANGLES {
        for k in special_axes() {
            assert!(max_diff(&rodrigues(&k, angle).unwrap(), &exp_so3(&(k * angle))) < 1e-14);
        }
    }
}

#[test]
fn axis_angle_inverts_rodrigues_and_agrees_with_the_notes_formula() {
    let mut rng = Rng::new(6);
    for _ in 0..500 {
        let k = rng.unit_vector();
        let theta = rng.range(0.01, PI - 0.01);
        let r = rodrigues(&k, theta).unwrap();
        let (axis, angle) = axis_angle(&r).unwrap();
        assert!(max_diff(&axis, &k) < 1e-13 && (angle - theta).abs() < 1e-13, "{k:?} {theta}");
        // The notes: theta = acos((tr R - 1)/2), k = off-diagonal differences / (2 sin theta).
        let notes_theta = ((r.trace() - 1.0) / 2.0).acos();
        let notes_k = Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)])
            / (2.0 * notes_theta.sin());
        assert!((notes_theta - angle).abs() < 1e-7);
        assert!(max_diff(&notes_k, &axis) < 1e-6);
    }
    for k in special_axes() {
        for theta in SPECIAL_ANGLES {
            let (axis, angle) = axis_angle(&rodrigues(&k, theta).unwrap()).unwrap();
            assert!((angle - theta).abs() <= 1e-15 * theta.max(1.0), "theta {theta}: {angle}");
            if theta == PI {
                assert!(max_diff(&axis, &k).min(max_diff(&axis, &-k)) < 1e-14);
            } else {
                assert!(max_diff(&axis, &k) < 1e-14, "theta {theta}: {axis:?} vs {k:?}");
            }
        }
    }
    let (axis, angle) = axis_angle(&Matrix3::identity()).unwrap();
    assert_eq!((axis, angle), (Vector3::z(), 0.0));
}

#[test]
fn rodrigues_and_axis_angle_reject_bad_input() {
    assert!(matches!(rodrigues(&Vector3::zeros(), 1.0), Err(Error::InvalidParameter { .. })));
    assert!(matches!(rodrigues(&Vector3::new(f64::NAN, 0.0, 1.0), 1.0), Err(Error::InvalidParameter { .. })));
    assert!(matches!(rodrigues(&Vector3::z(), f64::INFINITY), Err(Error::InvalidParameter { .. })));
    let sheared = Matrix3::new(1.0, 0.1, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
    let err = axis_angle(&sheared).unwrap_err();
    assert!(err.to_string().contains("orthonormalize"), "{err}");
    assert!(axis_angle(&-Matrix3::identity()).is_err(), "a reflection is not a rotation");
    assert!(axis_angle(&(Matrix3::identity() * f64::NAN)).is_err());
}

#[test]
fn is_rotation_and_orthonormalize() {
    let mut rng = Rng::new(7);
    for _ in 0..200 {
        let r = rng.rotation();
        assert!(is_rotation(&r, 1e-14));
        let noise = Matrix3::from_fn(|_, _| rng.range(-1e-4, 1e-4));
        let drifted = r + noise;
        assert!(!is_rotation(&drifted, 1e-8));
        let fixed = orthonormalize(&drifted).unwrap();
        assert!(is_rotation(&fixed, 1e-14), "{fixed}");
        assert!(max_diff(&fixed, &r) < 3e-4);
        // It is the nearest: no other rotation close by is nearer in Frobenius norm.
        let d = (fixed - drifted).norm();
        for _ in 0..20 {
            let other = exp_so3(&rng.vector(1e-4)) * fixed;
            assert!((other - drifted).norm() >= d - 1e-15);
        }
        assert!(max_diff(&orthonormalize(&r).unwrap(), &r) < 1e-14);
        // A uniformly scaled rotation comes back exactly.
        assert!(max_diff(&orthonormalize(&(r * 3.0)).unwrap(), &r) < 1e-14);
    }
    // A reflection maps to a proper rotation.
    let refl = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0)) * rot_z(0.3);
    let fixed = orthonormalize(&refl).unwrap();
    assert!(is_rotation(&fixed, 1e-14));
    assert!(!is_rotation(&Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0)), 0.1));
    assert!(!is_rotation(&(Matrix3::identity() * 1.01), 1e-3));
    let rank_one = Vector3::new(1.0, 2.0, 3.0) * Vector3::new(0.0, 1.0, 1.0).transpose();
    assert!(matches!(orthonormalize(&rank_one), Err(Error::InvalidParameter { .. })));
    assert!(matches!(orthonormalize(&Matrix3::zeros()), Err(Error::InvalidParameter { .. })));
    let mut nan = Matrix3::identity();
    nan[(1, 2)] = f64::NAN;
    assert!(matches!(orthonormalize(&nan), Err(Error::NonFinite { index: 7, .. })));
}

#[test]
fn angle_between_rotations() {
    let mut rng = Rng::new(8);
    for _ in 0..200 {
        let a = rng.rotation();
        let w = rng.rotation_vector();
        let b = a * exp_so3(&w);
        assert!((angle_between(&a, &b) - w.norm()).abs() < 1e-13);
        assert!((angle_between(&b, &a) - w.norm()).abs() < 1e-13);
    }
    assert!((angle_between(&rot_z(0.2), &rot_z(-0.5)) - 0.7).abs() < 1e-15);
    assert!((angle_between(&rot_x(1e-10), &Matrix3::identity()) - 1e-10).abs() < 1e-25);
    assert!((angle_between(&rot_y(PI - 1e-9), &Matrix3::identity()) - (PI - 1e-9)).abs() < 1e-15);
}

#[test]
fn rotation_error_is_the_base_frame_rotation_vector_to_the_target() {
    let mut rng = Rng::new(9);
    for _ in 0..200 {
        let current = rng.rotation();
        let desired = rng.rotation();
        let e = rotation_error(&current, &desired);
        assert!(max_diff(&(exp_so3(&e) * current), &desired) < 1e-14);
        // The notes' form: axis-angle of R_cd = R_c^T R_d, rotated to base axes.
        assert!(max_diff(&e, &(current * log_so3(&(current.transpose() * desired)))) < 1e-13);
    }
}

// ---------------------------------------------------------------- quaternions

fn same_rotation(a: &Quaternion, b: &Quaternion) -> f64 {
    let d = |s: f64| {
        let diffs = [a.x - s * b.x, a.y - s * b.y, a.z - s * b.z, a.w - s * b.w];
        diffs.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    };
    d(1.0).min(d(-1.0))
}

#[test]
fn quaternion_components_are_x_y_z_w() {
    let q = Quaternion::from_matrix(&rot_z(PI / 2.0));
    let h = std::f64::consts::FRAC_1_SQRT_2;
    assert!(same_rotation(&q, &Quaternion::new(0.0, 0.0, h, h)) < 1e-15);
    assert_eq!(q.to_array()[3], q.w);
    assert_eq!(Quaternion::from_array([0.1, 0.2, 0.3, 0.4]), Quaternion::new(0.1, 0.2, 0.3, 0.4));
    assert_eq!(Quaternion::identity().to_matrix(), Matrix3::identity());
    let qx = Quaternion::from_axis_angle(&Vector3::x(), 0.4).unwrap();
    assert!((qx.x - 0.2f64.sin()).abs() < 1e-15 && (qx.w - 0.2f64.cos()).abs() < 1e-15);
    assert!(max_diff(&qx.to_matrix(), &rot_x(0.4)) < 1e-14);
}

#[test]
fn quaternion_matrix_round_trips() {
    let mut rng = Rng::new(10);
    for _ in 0..2000 {
        let r = rng.rotation();
        let q = Quaternion::from_matrix(&r);
        assert!((q.norm() - 1.0).abs() < 1e-15 && q.w >= 0.0);
        assert!(max_diff(&q.to_matrix(), &r) < 1e-14);
        let q2 =
            Quaternion::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0))
                .normalize()
                .unwrap();
        assert!(same_rotation(&Quaternion::from_matrix(&q2.to_matrix()), &q2) < 5e-15);
    }
}

#[test]
fn quaternion_matrix_round_trips_near_180_degrees() {
    let mut rng = Rng::new(11);
    let mut axes = special_axes();
    axes.extend((0..200).map(|_| rng.unit_vector()));
    for k in axes {
        for angle in [PI - 1e-3, PI - 1e-6, PI - 1e-9, PI, PI + 1e-9] {
            let r = exp_so3(&(k * angle));
            let q = Quaternion::from_matrix(&r);
            assert!(max_diff(&q.to_matrix(), &r) < 1e-14, "angle {angle}");
            let expected = Quaternion::from_axis_angle(&k, angle).unwrap();
            assert!(same_rotation(&q, &expected) < 5e-15, "{q:?} vs {expected:?}");
            assert!(same_rotation(&Quaternion::from_matrix(&expected.to_matrix()), &expected) < 5e-15);
        }
    }
}

#[test]
fn quaternion_rotation_vector_matches_exp_and_log() {
    let mut rng = Rng::new(12);
    for _ in 0..500 {
        let w = rng.rotation_vector();
        let q = Quaternion::from_rotation_vector(&w);
        assert!(max_diff(&q.to_matrix(), &exp_so3(&w)) < 1e-14);
        assert!(max_diff(&q.to_rotation_vector(), &w) < 1e-14);
        assert!(max_diff(&q.negate().to_rotation_vector(), &w) < 1e-14);
    }
    for k in special_axes() {
        for angle in [1e-12, 1e-8, PI - 1e-9] {
            let w = k * angle;
            let back = Quaternion::from_rotation_vector(&w).to_rotation_vector();
            assert!(max_diff(&back, &w) < 1e-15 * angle.max(1e-1), "angle {angle}: {back:?}");
        }
    }
    assert_eq!(Quaternion::identity().to_rotation_vector(), Vector3::zeros());
}

#[test]
fn quaternion_product_composes_like_matrices() {
    let mut rng = Rng::new(13);
    for _ in 0..500 {
        let (a, b) = (rng.rotation(), rng.rotation());
        let (qa, qb) = (Quaternion::from_matrix(&a), Quaternion::from_matrix(&b));
        assert!(max_diff(&(qa * qb).to_matrix(), &(a * b)) < 1e-14);
        assert!(max_diff(&qa.conjugate().to_matrix(), &a.transpose()) < 1e-14);
        let id = qa * qa.conjugate();
        assert!(same_rotation(&id, &Quaternion::identity()) < 5e-15);
        assert!((qa.dot(&qb).abs() - (angle_between(&a, &b) / 2.0).cos()).abs() < 1e-14);
    }
}

#[test]
fn quaternion_normalize_rejects_zero_and_nan() {
    let q = Quaternion::new(0.0, 3.0, 0.0, 4.0).normalize().unwrap();
    assert!(same_rotation(&q, &Quaternion::new(0.0, 0.6, 0.0, 0.8)) < 1e-15 && q.w > 0.0);
    assert!(matches!(Quaternion::new(0.0, 0.0, 0.0, 0.0).normalize(), Err(Error::InvalidParameter { .. })));
    assert!(Quaternion::new(f64::NAN, 0.0, 0.0, 1.0).normalize().is_err());
    assert!(Quaternion::from_axis_angle(&Vector3::zeros(), 1.0).is_err());
}

#[test]
fn quaternion_error_goes_the_short_way() {
    let mut rng = Rng::new(14);
    for _ in 0..500 {
        let (rc, rd) = (rng.rotation(), rng.rotation());
        let (qc, qd) = (Quaternion::from_matrix(&rc), Quaternion::from_matrix(&rd));
        let expected = rotation_error(&rc, &rd);
        // Either sign of either input is the same orientation and gives the same error.
        for (c, d) in [(qc, qd), (qc.negate(), qd), (qc, qd.negate()), (qc.negate(), qd.negate())] {
            let dq = quaternion_error(&c, &d);
            assert!(dq.w >= 0.0, "long way round: {dq:?}");
            assert!(max_diff(&(dq * c).to_matrix(), &rd) < 1e-14);
            assert!(max_diff(&dq.to_rotation_vector(), &expected) < 1e-13);
            // The notes' n error: sin(theta/2) k.
            let theta = expected.norm();
            assert!(max_diff(&dq.vector(), &(expected.normalize() * (theta / 2.0).sin())) < 1e-14);
        }
    }
    // 170 degrees apart, with the desired quaternion on the far hemisphere.
    let qc = Quaternion::identity();
    let qd = Quaternion::from_axis_angle(&Vector3::y(), 170f64.to_radians()).unwrap().negate();
    assert!(qd.w < 0.0);
    let dq = quaternion_error(&qc, &qd);
    assert!((dq.to_rotation_vector() - Vector3::y() * 170f64.to_radians()).amax() < 1e-15);
    // Same orientation: no error, not a full turn.
    let q = Quaternion::from_axis_angle(&Vector3::x(), 0.3).unwrap();
    let dq = quaternion_error(&q, &q.negate());
    assert!(same_rotation(&dq, &Quaternion::identity()) < 1e-15 && dq.w > 0.0);
}

// ---------------------------------------------------------------- twists, wrenches, adjoint

#[test]
fn twist_and_wrench_vectors_are_linear_first() {
    let t = Twist::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(4.0, 5.0, 6.0));
    assert_eq!(t.to_vector(), Vector6::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0));
    assert_eq!(Twist::from_vector(&t.to_vector()), t);
    assert_eq!(Twist::from_slice(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap(), t);
    let w = Wrench::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(4.0, 5.0, 6.0));
    assert_eq!(w.to_vector(), Vector6::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0));
    assert_eq!(Wrench::from_vector(&w.to_vector()), w);
    assert_eq!(Wrench::from_slice(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap(), w);
    assert!(matches!(Twist::from_slice(&[1.0; 5]), Err(Error::SizeMismatch { expected: 6, got: 5, .. })));
    assert!(matches!(Wrench::from_slice(&[0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0]), Err(Error::NonFinite { index: 2, .. })));
    assert_eq!(w.power(&t), 1.0 + 4.0 + 9.0 + 16.0 + 25.0 + 36.0);
    assert_eq!(Twist::zero().to_vector(), Vector6::zeros());
    assert_eq!(Wrench::zero().to_vector(), Vector6::zeros());
}

#[test]
fn twist_shift_is_the_rigid_body_velocity_of_another_point() {
    // Spinning about z at 2 rad/s through the origin: the point (1, 0, 0) moves at (0, 2, 0).
    let spin = Twist::new(Vector3::zeros(), Vector3::new(0.0, 0.0, 2.0));
    let at_point = spin.shift(&Vector3::new(1.0, 0.0, 0.0));
    assert_eq!(at_point.linear, Vector3::new(0.0, 2.0, 0.0));
    assert_eq!(at_point.angular, spin.angular);
    let mut rng = Rng::new(15);
    for _ in 0..200 {
        let t = rng.twist();
        let (r1, r2) = (rng.vector(1.0), rng.vector(1.0));
        // Shifting composes and undoes.
        assert!(max_diff(&t.shift(&r1).shift(&r2).to_vector(), &t.shift(&(r1 + r2)).to_vector()) < 1e-15);
        assert!(max_diff(&t.shift(&r1).shift(&-r1).to_vector(), &t.to_vector()) < 1e-15);
        // Velocities of two body points differ by w x (p2 - p1): check with a finite rotation step.
        // Central difference of the point's path under the motion.
        let dt = 1e-5;
        let step = |h: f64| exp_se3(&Twist::from_vector(&(t.to_vector() * h))).transform_point(&r1);
        let moved = (step(dt) - step(-dt)) / (2.0 * dt);
        assert!(max_diff(&moved, &t.shift(&r1).linear) < 1e-9);
    }
}

#[test]
fn wrench_shift_moves_the_moment_reference_point() {
    // 10 N downward through the origin, taken about the point 0.5 m along x.
    let weight = Wrench::new(Vector3::new(0.0, 0.0, -10.0), Vector3::zeros());
    let about = weight.shift(&Vector3::new(0.5, 0.0, 0.0));
    // m = (p_force - p_new) x f = (-0.5, 0, 0) x (0, 0, -10) = (0, -5, 0).
    assert_eq!(about.torque, Vector3::new(0.0, -5.0, 0.0));
    assert_eq!(about.force, weight.force);
}

#[test]
fn power_is_the_same_at_every_reference_point_and_frame() {
    let mut rng = Rng::new(16);
    for _ in 0..500 {
        let t = rng.twist();
        let w = Wrench::new(rng.vector(10.0), rng.vector(10.0));
        let p = w.power(&t);
        let r = rng.vector(2.0);
        assert!((w.shift(&r).power(&t.shift(&r)) - p).abs() < 1e-12);
        let pose = rng.pose();
        assert!((pose.act_wrench(&w).power(&pose.act_twist(&t)) - p).abs() < 1e-12);
        let (ad, ad_dual) = (pose.adjoint(), pose.adjoint_dual());
        assert!(((ad_dual * w.to_vector()).dot(&(ad * t.to_vector())) - p).abs() < 1e-12);
    }
}

#[test]
fn adjoint_is_a_homomorphism_and_inverts_with_the_pose() {
    let mut rng = Rng::new(17);
    for _ in 0..300 {
        let (t1, t2) = (rng.pose(), rng.pose());
        assert!(max_diff(&(t1 * t2).adjoint(), &(t1.adjoint() * t2.adjoint())) < 1e-13);
        let inv = t1.adjoint().try_inverse().unwrap();
        assert!(max_diff(&t1.inverse().adjoint(), &inv) < 1e-13);
        assert!(max_diff(&t1.adjoint_dual(), &inv.transpose()) < 1e-13);
        assert!(max_diff(&(t1 * t2).adjoint_dual(), &(t1.adjoint_dual() * t2.adjoint_dual())) < 1e-13);
    }
    assert_eq!(SE3::identity().adjoint(), Matrix6::identity());
}

#[test]
fn act_twist_and_act_wrench_match_the_matrices_and_the_notes() {
    let mut rng = Rng::new(18);
    for _ in 0..300 {
        let pose = rng.pose();
        let t = rng.twist();
        let w = Wrench::new(rng.vector(5.0), rng.vector(5.0));
        assert!(max_diff(&pose.act_twist(&t).to_vector(), &(pose.adjoint() * t.to_vector())) < 1e-14);
        assert!(max_diff(&pose.act_wrench(&w).to_vector(), &(pose.adjoint_dual() * w.to_vector())) < 1e-13);
        // Notes: w2 = w1, v2 = v1 + w1 x r12 once both are in the same axes.
        let rotated = SE3::new(pose.rotation, Vector3::zeros()).act_twist(&t);
        let expected = rotated.shift(&-pose.translation);
        assert!(max_diff(&pose.act_twist(&t).to_vector(), &expected.to_vector()) < 1e-14);
        // A body twist mapped to the parent frame is the velocity of the pose itself: dT T^-1.
        let dt = 1e-5;
        let moved = |h: f64| pose * exp_se3(&Twist::from_vector(&(t.to_vector() * h)));
        let (ahead, behind) = (moved(dt), moved(-dt));
        let world = pose.act_twist(&t);
        let dp = (ahead.translation - behind.translation) / (2.0 * dt);
        // The parent-frame twist is given at the parent origin: the pose's origin moves with v + w x p.
        assert!(max_diff(&dp, &(world.linear + world.angular.cross(&pose.translation))) < 1e-9);
        let dr = (ahead.rotation - behind.rotation) * pose.rotation.transpose() / (2.0 * dt);
        assert!(max_diff(&vee(&dr), &world.angular) < 1e-9);
    }
}

// ---------------------------------------------------------------- SE(3) exp/log

#[test]
fn exp_se3_of_pure_translation_and_of_a_rotation_about_a_line() {
    let v = Vector3::new(0.3, -1.0, 2.0);
    let t = exp_se3(&Twist::new(v, Vector3::zeros()));
    assert_eq!(t.rotation, Matrix3::identity());
    assert_eq!(t.translation, v);
    // Rotation by 1.2 rad about the z-parallel line through q leaves q fixed.
    let q = Vector3::new(1.0, 2.0, 0.5);
    let w = Vector3::z() * 1.2;
    let t = exp_se3(&Twist::new(-w.cross(&q), w));
    assert!(max_diff(&t.transform_point(&q), &q) < 1e-15);
    assert!(max_diff(&t.rotation, &rot_z(1.2)) < 1e-15);
    // Screw motion: pitch h adds h * angle along the axis.
    let t = exp_se3(&Twist::new(-w.cross(&q) + w * 0.1, w));
    assert!(max_diff(&t.transform_point(&q), &(q + Vector3::z() * 0.12)) < 1e-15);
}

/// RK4 integration of dT/dt = T * hat(xi) over one second.
fn integrate(xi: &Twist, steps: usize) -> Matrix4<f64> {
    let a = xi.hat();
    let h = 1.0 / steps as f64;
    let mut t = Matrix4::identity();
    for _ in 0..steps {
        let k1 = t * a;
        let k2 = (t + k1 * (h / 2.0)) * a;
        let k3 = (t + k2 * (h / 2.0)) * a;
        let k4 = (t + k3 * h) * a;
        t += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    }
    t
}

#[test]
fn exp_se3_matches_integrating_the_twist() {
    let mut rng = Rng::new(19);
    for _ in 0..50 {
        let xi = Twist::new(rng.vector(2.0), rng.rotation_vector());
        let integrated = integrate(&xi, 2000);
        assert!(max_diff(&exp_se3(&xi).to_matrix(), &integrated) < 1e-12, "{xi:?}");
    }
    for k in special_axes() {
        for angle in SPECIAL_ANGLES {
            let xi = Twist::new(Vector3::new(0.4, -0.2, 1.0), k * angle);
            assert!(max_diff(&exp_se3(&xi).to_matrix(), &integrate(&xi, 2000)) < 1e-12);
        }
    }
}

#[test]
fn log_se3_inverts_exp_at_random_twists() {
    let mut rng = Rng::new(20);
    for _ in 0..2000 {
        let xi = Twist::new(rng.vector(3.0), rng.rotation_vector());
        let back = log_se3(&exp_se3(&xi));
        assert!(max_diff(&back.to_vector(), &xi.to_vector()) < 1e-13, "{xi:?} -> {back:?}");
    }
    for _ in 0..200 {
        let pose = rng.pose();
        let again = exp_se3(&log_se3(&pose));
        assert!(max_diff(&again.to_matrix(), &pose.to_matrix()) < 1e-14);
    }
    assert_eq!(log_se3(&SE3::identity()).to_vector(), Vector6::zeros());
}

#[test]
fn log_se3_at_special_angles() {
    for k in special_axes() {
        for angle in SPECIAL_ANGLES {
            let v = Vector3::new(0.7, -0.4, 0.25);
            let xi = Twist::new(v, k * angle);
            let pose = exp_se3(&xi);
            let back = log_se3(&pose);
            assert!(max_diff(&exp_se3(&back).to_matrix(), &pose.to_matrix()) < 1e-15, "angle {angle}");
            if angle == PI {
                // The rotation may come back as -w; the motion must still be the same.
                let flipped = max_diff(&back.angular, &-xi.angular) < 1e-14;
                assert!(flipped || max_diff(&back.to_vector(), &xi.to_vector()) < 1e-14, "{back:?}");
            } else {
                assert!(max_diff(&back.linear, &v) < 1e-14, "angle {angle:e}: {back:?}");
                assert!(max_diff(&back.angular, &xi.angular) < 1e-14 * angle, "angle {angle:e}: {back:?}");
            }
        }
    }
}
