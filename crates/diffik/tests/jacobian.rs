//! Geometric and analytical Jacobians against finite differences of forward
//! kinematics.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::f64::consts::{FRAC_PI_2, PI};

use common::{assert_close, cases, fd_jacobian, fd_twist, random_q, Rng, SEED};
use diffik::spatial::EulerConvention;
use diffik::{robots, Error, JointKind, Limits, Model, ModelBuilder, Reference, ScrewAxis, SE3};
use nalgebra::{DVector, Matrix3, Matrix6, Vector3};

const REFERENCES: [Reference; 3] = [Reference::World, Reference::Body, Reference::Space];
/// Step of the central differences; truncation error ~h^2, rounding ~1e-16/h.
const H: f64 = 1e-6;
/// Agreement expected between an exact Jacobian and central differences.
const FD_TOL: f64 = 1e-8;

/// A chain with every joint kind, skewed and non-normalised axes, and rotated origins.
fn mixed_chain() -> Model {
    let mut b = ModelBuilder::new("mixed", "root");
    let origin = |xyz: [f64; 3], rpy: [f64; 3]| SE3::from_xyz_rpy(xyz, rpy);
    let lim = Limits::position(-2.0, 2.0);
    b.joint("r1", JointKind::Revolute, "root", "a", origin([0.1, -0.2, 0.3], [0.3, -0.2, 0.7]), [1.0, 2.0, 2.0], lim)
        .unwrap();
    b.joint("p2", JointKind::Prismatic, "a", "b", origin([0.0, 0.4, 0.0], [-0.5, 0.1, 0.2]), [0.0, 3.0, -4.0], lim)
        .unwrap();
    b.joint("c3", JointKind::Continuous, "b", "c", origin([0.3, 0.0, -0.1], [1.1, 0.0, -0.4]), [0.0, 0.0, -1.0], lim)
        .unwrap();
    b.frame("c_fixed", "c", origin([0.2, 0.1, 0.0], [0.0, 0.5, 0.0])).unwrap();
    b.joint(
        "r4",
        JointKind::Revolute,
        "c_fixed",
        "d",
        origin([0.0, 0.0, 0.25], [0.0, 0.0, 0.0]),
        [-1.0, 0.0, 0.0],
        lim,
    )
    .unwrap();
    b.frame("tool", "d", origin([0.05, 0.3, -0.2], [0.2, 0.3, 0.4])).unwrap();
    b.build("tool").unwrap()
}

/// A product-of-exponentials chain with revolute, helical and prismatic screws.
fn screw_chain() -> Model {
    let home = SE3::from_xyz_rpy([0.3, 0.2, 1.1], [0.4, -0.3, 0.9]);
    let screws = [
        ScrewAxis::from_array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]),
        ScrewAxis::from_array([0.0, 1.0, 0.0, -0.5, 0.0, 0.1]),
        ScrewAxis::from_array([0.0, 0.0, 0.0, 0.6, 0.0, 0.8]),
        ScrewAxis::from_array([1.0, 0.0, 0.0, 0.3, 0.9, -0.4]),
    ];
    Model::from_space_screws("screws", home, &screws).unwrap()
}

fn models() -> Vec<Model> {
    let mut all = common::builtins();
    all.push(mixed_chain());
    all.push(screw_chain());
    all
}

#[test]
fn every_reference_of_every_robot_matches_finite_differences() {
    let mut rng = Rng::new(SEED);
    for model in models() {
        let mut data = model.data();
        for _ in 0..cases() {
            let q = random_q(&model, &mut rng);
            for reference in REFERENCES {
                let j = model.jacobian(&mut data, &q, reference).unwrap().clone();
                let fd = fd_jacobian(&model, &q, model.tip(), reference, H);
                assert_close(&j, &fd, FD_TOL, &format!("{} {reference:?} Jacobian at q = {q:?}", model.name()));
            }
        }
    }
}

#[test]
fn j_times_q_dot_is_the_velocity_along_the_path() {
    let mut rng = Rng::new(SEED ^ 1);
    for model in models() {
        let mut data = model.data();
        for _ in 0..cases() {
            let q = random_q(&model, &mut rng);
            let q_dot = rng.vec(model.nv(), -1.5, 1.5);
            for reference in REFERENCES {
                let j = model.jacobian(&mut data, &q, reference).unwrap();
                let twist = j * DVector::from_column_slice(&q_dot);
                let fd = fd_twist(&model, &q, &q_dot, model.tip(), reference, H);
                assert_close(&twist, &fd, 2.0 * FD_TOL, model.name());
            }
        }
    }
}

#[test]
fn references_differ_by_the_frame_change_of_the_twist() {
    let mut rng = Rng::new(SEED ^ 2);
    for model in models() {
        let mut data = model.data();
        for _ in 0..cases() {
            let q = random_q(&model, &mut rng);
            let t = model.fk(&mut data, &q).unwrap();
            let world = model.jacobian(&mut data, &q, Reference::World).unwrap().clone();
            let body = model.jacobian(&mut data, &q, Reference::Body).unwrap().clone();
            let space = model.jacobian(&mut data, &q, Reference::Space).unwrap().clone();
            // Body: both parts rotated into tip axes.
            let mut rotate = Matrix6::zeros();
            rotate.fixed_view_mut::<3, 3>(0, 0).copy_from(&t.rotation.transpose());
            rotate.fixed_view_mut::<3, 3>(3, 3).copy_from(&t.rotation.transpose());
            assert_close(&body, &(rotate * &world), 1e-12, "body = diag(R^T, R^T) world");
            // Space: v_0 = v_p + p x w.
            let mut shift = Matrix6::identity();
            shift.fixed_view_mut::<3, 3>(0, 3).copy_from(&common::hat(&t.translation));
            assert_close(&space, &(shift * &world), 1e-12, "space = [I [p]x; 0 I] world");
        }
    }
}

#[test]
fn returned_jacobian_is_the_one_kept_in_data() {
    let model = robots::panda().unwrap();
    let mut data = model.data();
    let q = random_q(&model, &mut Rng::new(SEED ^ 3));
    let j = model.jacobian(&mut data, &q, Reference::Body).unwrap().clone();
    assert_eq!(data.jacobian(), &j);
    assert_eq!((j.nrows(), j.ncols()), (6, 7));
}

#[test]
fn frame_jacobians_of_every_frame_match_finite_differences_with_zero_columns_beyond() {
    let mut rng = Rng::new(SEED ^ 4);
    for model in models() {
        let mut data = model.data();
        for _ in 0..cases().div_ceil(4) {
            let q = random_q(&model, &mut rng);
            for (index, frame) in model.frames().iter().enumerate() {
                let id = model.frame_id(&frame.name).unwrap();
                assert_eq!(id.index(), index);
                let moving = frame.parent_joint.map_or(0, |j| j + 1);
                for reference in REFERENCES {
                    let j = model.frame_jacobian(&mut data, &q, id, reference).unwrap().clone();
                    let what = format!("{} frame '{}' {reference:?}", model.name(), frame.name);
                    for c in moving..model.nv() {
                        assert!(j.column(c).iter().all(|&x| x == 0.0), "{what}: column {c} should be zero");
                    }
                    let fd = fd_jacobian(&model, &q, id, reference, H);
                    assert_close(&j, &fd, FD_TOL, &what);
                }
            }
        }
    }
}

#[test]
fn a_shorter_frame_after_the_tip_leaves_no_stale_columns() {
    let model = robots::panda().unwrap();
    let mut data = model.data();
    let q = random_q(&model, &mut Rng::new(SEED ^ 5));
    let link3 = model.frame_id("panda_link3").unwrap();
    let full = model.jacobian(&mut data, &q, Reference::World).unwrap().clone();
    assert!(full.column(6).norm() > 0.5);
    let j = model.frame_jacobian(&mut data, &q, link3, Reference::World).unwrap().clone();
    for c in 3..7 {
        assert_eq!(j.column(c).norm(), 0.0, "column {c} of the panda_link3 Jacobian");
    }
    let base = model.frame_jacobian(&mut data, &q, model.base(), Reference::Space).unwrap();
    assert_eq!(base.norm(), 0.0, "nothing moves the base");
}

#[test]
fn position_rows_of_the_planar_arms() {
    let mut rng = Rng::new(SEED ^ 6);
    for model in [robots::planar2(0.7, 1.3).unwrap(), robots::planar3(0.4, 1.1, 0.6).unwrap()] {
        let mut data = model.data();
        for _ in 0..cases() {
            let q = random_q(&model, &mut rng);
            let j = model.jacobian(&mut data, &q, Reference::World).unwrap().clone();
            for c in 0..model.nv() {
                // The arm moves in the x-y plane and turns about z.
                assert_eq!([j[(2, c)], j[(3, c)], j[(4, c)]], [0.0, 0.0, 0.0], "{}", model.name());
                assert!((j[(5, c)] - 1.0).abs() < 1e-15);
            }
            // The position rows: d p / d q.
            let fd = fd_jacobian(&model, &q, model.tip(), Reference::World, H);
            assert_close(&j.rows(0, 3), &fd.rows(0, 3), FD_TOL, model.name());
        }
    }
}

/// Euler angles of `r`, written out here independently of the library.
fn euler(r: &Matrix3<f64>, convention: EulerConvention) -> Vector3<f64> {
    match convention {
        EulerConvention::Zyz => Vector3::new(
            r[(1, 2)].atan2(r[(0, 2)]),
            (r[(0, 2)].hypot(r[(1, 2)])).atan2(r[(2, 2)]),
            r[(2, 1)].atan2(-r[(2, 0)]),
        ),
        EulerConvention::Rpy => Vector3::new(
            r[(2, 1)].atan2(r[(2, 2)]),
            (-r[(2, 0)]).atan2(r[(0, 0)].hypot(r[(1, 0)])),
            r[(1, 0)].atan2(r[(0, 0)]),
        ),
    }
}

/// How far `r` is from gimbal lock: |sin(theta)| for ZYZ, |cos(pitch)| for roll-pitch-yaw.
fn lock_distance(r: &Matrix3<f64>, convention: EulerConvention) -> f64 {
    match convention {
        EulerConvention::Zyz => r[(0, 2)].hypot(r[(1, 2)]),
        EulerConvention::Rpy => r[(0, 0)].hypot(r[(1, 0)]),
    }
}

fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(2.0 * PI) - PI
}

#[test]
fn euler_helper_inverts_the_euler_products() {
    let mut rng = Rng::new(SEED ^ 7);
    let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
    for _ in 0..cases() {
        let a = Vector3::new(rng.uniform(-3.0, 3.0), rng.uniform(0.1, 3.0), rng.uniform(-3.0, 3.0));
        let r = common::exp_so3(&(z * a[0])) * common::exp_so3(&(y * a[1])) * common::exp_so3(&(z * a[2]));
        assert_close(&euler(&r, EulerConvention::Zyz), &a, 1e-12, "zyz");
        let a = Vector3::new(rng.uniform(-3.0, 3.0), rng.uniform(-1.5, 1.5), rng.uniform(-3.0, 3.0));
        let r = common::exp_so3(&(z * a[2])) * common::exp_so3(&(y * a[1])) * common::exp_so3(&(x * a[0]));
        assert_close(&euler(&r, EulerConvention::Rpy), &a, 1e-12, "rpy");
    }
}

#[test]
fn analytical_jacobian_matches_finite_differences_of_euler_angles() {
    let mut rng = Rng::new(SEED ^ 8);
    let names = ["puma560", "panda", "ur5", "iiwa14", "spherical_wrist", "three_link"];
    for convention in [EulerConvention::Zyz, EulerConvention::Rpy] {
        for name in names {
            let model = robots::by_name(name).unwrap();
            let mut model_list = vec![model];
            if name == "panda" {
                model_list.push(mixed_chain());
            }
            for model in model_list {
                let mut data = model.data();
                let mut checked = 0;
                let mut tries = 0;
                while checked < cases() && tries < 100 * cases() {
                    tries += 1;
                    let q = random_q(&model, &mut rng);
                    let frame = model.tip();
                    let pose = model.fk(&mut data, &q).unwrap();
                    if lock_distance(&pose.rotation, convention) < 0.2 {
                        continue;
                    }
                    let geometric = model.jacobian(&mut data, &q, Reference::World).unwrap().clone();
                    let ja = model.analytical_jacobian(&mut data, &q, frame, convention).unwrap().clone();
                    let mut fd = geometric.clone();
                    for i in 0..model.nv() {
                        let (mut qp, mut qm) = (q.clone(), q.clone());
                        qp[i] += H;
                        qm[i] -= H;
                        let ap = euler(&common::pose(&model, &qp, frame).rotation, convention);
                        let am = euler(&common::pose(&model, &qm, frame).rotation, convention);
                        for k in 0..3 {
                            fd[(3 + k, i)] = wrap(ap[k] - am[k]) / (2.0 * H);
                        }
                    }
                    let what = format!("{} {convention:?} analytical Jacobian at q = {q:?}", model.name());
                    // Position rows are the geometric ones; rates grow like 1/lock_distance.
                    assert_close(&ja.rows(0, 3), &geometric.rows(0, 3), 0.0, &what);
                    assert_close(&ja, &fd, 20.0 * FD_TOL, &what);
                    checked += 1;
                }
                assert_eq!(checked, cases(), "{}: too few configurations away from gimbal lock", model.name());
            }
        }
    }
}

#[test]
fn analytical_jacobian_of_a_planar_arm_in_roll_pitch_yaw() {
    let model = robots::planar2(1.0, 0.5).unwrap();
    let mut data = model.data();
    let q = [0.3, -1.2];
    let ja = model.analytical_jacobian(&mut data, &q, model.tip(), EulerConvention::Rpy).unwrap();
    // roll = pitch = 0 and yaw = q1 + q2.
    for c in 0..2 {
        assert_eq!([ja[(3, c)], ja[(4, c)]], [0.0, 0.0]);
        assert!((ja[(5, c)] - 1.0).abs() < 1e-15);
    }
}

#[test]
fn analytical_jacobian_fails_at_gimbal_lock() {
    // A planar arm never tilts its z axis: ZYZ theta = 0 everywhere.
    let planar = robots::planar2(1.0, 1.0).unwrap();
    let mut data = planar.data();
    let err = planar.analytical_jacobian(&mut data, &[0.4, 0.9], planar.tip(), EulerConvention::Zyz).unwrap_err();
    assert!(matches!(&err, Error::Singular(m) if m.contains("gimbal lock")), "{err}");

    let wrist = robots::spherical_wrist().unwrap();
    let mut data = wrist.data();
    // q4 = q6 = 0: the tip turns about the base z axis only (ZYZ lock).
    let err = wrist.analytical_jacobian(&mut data, &[0.0, 0.7, 0.0], wrist.tip(), EulerConvention::Zyz).unwrap_err();
    assert!(matches!(&err, Error::Singular(m) if m.contains("gimbal lock")), "{err}");
    // q4 = pi/2: the tip x axis points down the base z axis (pitch = pi/2).
    let err =
        wrist.analytical_jacobian(&mut data, &[FRAC_PI_2, 0.0, 0.0], wrist.tip(), EulerConvention::Rpy).unwrap_err();
    assert!(matches!(&err, Error::Singular(m) if m.contains("gimbal lock")), "{err}");
    // Away from the lock the same configurations work, with rates growing like 1/sin(theta).
    for eps in [1e-1, 1e-2, 1e-3] {
        let q = [eps, 0.7, 0.0];
        let ja = wrist.analytical_jacobian(&mut data, &q, wrist.tip(), EulerConvention::Zyz).unwrap();
        let largest = ja.rows(3, 3).amax();
        assert!(largest > 0.5 / eps && largest < 2.0 / eps, "eps = {eps}: largest rate {largest}");
    }
}

#[test]
fn analytical_jacobian_of_an_intermediate_frame_has_zero_columns_beyond() {
    let model = robots::puma560().unwrap();
    let mut data = model.data();
    let link3 = model.frame_id("link3").unwrap();
    let mut rng = Rng::new(SEED ^ 9);
    let mut checked = 0;
    while checked < cases() {
        let q = random_q(&model, &mut rng);
        let Ok(ja) = model.analytical_jacobian(&mut data, &q, link3, EulerConvention::Rpy) else {
            continue;
        };
        for c in 3..6 {
            assert_eq!(ja.column(c).norm(), 0.0);
        }
        checked += 1;
    }
}

/// A point fixed on a link (an offset from the frame, in its axes) moves
/// with `J_p q_dot`: central differences of its base coordinates.
#[test]
fn point_jacobians_of_offset_points_match_finite_differences() {
    let mut rng = Rng::new(SEED ^ 9);
    for model in models() {
        let mut data = model.data();
        let mut jp = nalgebra::Matrix3xX::zeros(model.nv());
        for _ in 0..cases().div_ceil(4) {
            let q = random_q(&model, &mut rng);
            for frame in model.frames() {
                let id = model.frame_id(&frame.name).unwrap();
                let local = Vector3::new(rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2));
                let at = |q: &[f64]| {
                    let mut d = model.data();
                    model.fk_frame(&mut d, q, id).unwrap().transform_point(&local)
                };
                model.forward_kinematics(&mut data, &q).unwrap();
                model.point_jacobian(&data, id, &at(&q), &mut jp).unwrap();
                for c in 0..model.nv() {
                    let (mut qp, mut qm) = (q.clone(), q.clone());
                    qp[c] += H;
                    qm[c] -= H;
                    let fd = (at(&qp) - at(&qm)) / (2.0 * H);
                    let err = (jp.column(c) - fd).norm();
                    assert!(err < FD_TOL, "{} '{}' column {c}: {err:e}", model.name(), frame.name);
                }
            }
        }
    }
    let model = robots::panda().unwrap();
    let data = model.data();
    let mut wrong = nalgebra::Matrix3xX::zeros(3);
    let err = model.point_jacobian(&data, model.tip(), &Vector3::zeros(), &mut wrong).unwrap_err();
    assert!(err.to_string().contains("expected 7"), "{err}");
}

/// `dJ/dq_k` from `J` alone against central differences of the world
/// Jacobian, on every joint kind.
#[test]
fn world_jacobian_derivative_matches_finite_differences() {
    let mut rng = Rng::new(SEED ^ 10);
    for model in models() {
        let n = model.nv();
        let mut data = model.data();
        let mut d = nalgebra::Matrix6xX::zeros(n);
        for _ in 0..cases().div_ceil(4) {
            let q = random_q(&model, &mut rng);
            let j = model.jacobian(&mut data, &q, Reference::World).unwrap().clone();
            for k in 0..n {
                diffik::jacobian::world_jacobian_derivative(&j, k, &mut d).unwrap();
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[k] += H;
                qm[k] -= H;
                let jp = model.jacobian(&mut data, &qp, Reference::World).unwrap().clone();
                let jm = model.jacobian(&mut data, &qm, Reference::World).unwrap().clone();
                let fd = (jp - jm) / (2.0 * H);
                assert_close(&d, &fd, 1e-7, &format!("{} dJ/dq_{k}", model.name()));
            }
        }
    }
}
