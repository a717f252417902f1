//! Products of exponentials against the published examples of Lynch & Park,
//! "Modern Robotics" (FKinSpace, FKinBody, JacobianBody, JacobianSpace), and
//! against a product of exponentials written out here.
//!
//! Modern Robotics orders screws and twists `(omega, v)`; diffik's Jacobians
//! are `[v; w]`, so the published matrices are compared row-swapped.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::f64::consts::PI;

use common::{assert_close, assert_pose_close, cases, exp_so3, hat, se3_from_rows, Rng, SEED};
use diffik::{Error, JointKind, Model, Reference, ScrewAxis, SE3};
use nalgebra::{Matrix3, Matrix6, Matrix6xX, Vector3, Vector6};

/// The published numbers have eight significant digits.
const PUBLISHED: f64 = 1e-8;
/// Up to seven chained products with entries of a few units, computed in
/// two different orders: rounding reaches ~1e-12.
const ROUNDING: f64 = 1e-11;

fn screws(list: &[[f64; 6]]) -> Vec<ScrewAxis> {
    list.iter().map(|s| ScrewAxis::from_array(*s)).collect()
}

/// A `6 x n` matrix given in Modern Robotics' row order (omega rows first),
/// reordered to diffik's `[v; w]`.
fn mr_to_diffik(rows: &[&[f64]; 6]) -> Matrix6xX<f64> {
    let n = rows[0].len();
    let mut m = Matrix6xX::zeros(n);
    for (r, row) in rows.iter().enumerate() {
        let target = (r + 3) % 6;
        for c in 0..n {
            m[(target, c)] = row[c];
        }
    }
    m
}

fn fk_example_home() -> SE3 {
    se3_from_rows([[-1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 6.0], [0.0, 0.0, -1.0, 2.0]])
}

fn fk_example_answer() -> SE3 {
    se3_from_rows([[0.0, 1.0, 0.0, -5.0], [1.0, 0.0, 0.0, 4.0], [0.0, 0.0, -1.0, 1.68584073]])
}

const FK_THETA: [f64; 3] = [PI / 2.0, 3.0, PI];

#[test]
fn fkin_space_example() {
    let slist =
        screws(&[[0.0, 0.0, 1.0, 4.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 1.0, 0.0], [0.0, 0.0, -1.0, -6.0, 0.0, -0.1]]);
    let model = Model::from_space_screws("mr_fk", fk_example_home(), &slist).unwrap();
    assert_eq!(model.joints()[1].kind, JointKind::Prismatic);
    assert!(matches!(model.joints()[2].kind, JointKind::Helical { pitch } if (pitch - 0.1).abs() < 1e-15));
    let mut data = model.data();
    let t = model.fk(&mut data, &FK_THETA).unwrap();
    assert_pose_close(&t, &fk_example_answer(), PUBLISHED, "FKinSpace");
    // At theta = 0 the tip is at the home pose.
    assert_pose_close(&model.fk(&mut data, &[0.0; 3]).unwrap(), &fk_example_home(), 1e-15, "home");
}

#[test]
fn fkin_body_example() {
    let blist =
        screws(&[[0.0, 0.0, -1.0, 2.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 1.0, 0.0, 0.0, 0.1]]);
    let model = Model::from_body_screws("mr_fk", fk_example_home(), &blist).unwrap();
    let mut data = model.data();
    let t = model.fk(&mut data, &FK_THETA).unwrap();
    assert_pose_close(&t, &fk_example_answer(), PUBLISHED, "FKinBody");
}

const J_SCREWS: [[f64; 6]; 4] = [
    [0.0, 0.0, 1.0, 0.0, 0.2, 0.2],
    [1.0, 0.0, 0.0, 2.0, 0.0, 3.0],
    [0.0, 1.0, 0.0, 0.0, 2.0, 1.0],
    [1.0, 0.0, 0.0, 0.2, 0.3, 0.4],
];
const J_THETA: [f64; 4] = [0.2, 1.1, 0.1, 1.2];

#[test]
fn jacobian_body_example() {
    let model = Model::from_body_screws("mr_jb", SE3::identity(), &screws(&J_SCREWS)).unwrap();
    let mut data = model.data();
    let jb = model.jacobian(&mut data, &J_THETA, Reference::Body).unwrap();
    let want = mr_to_diffik(&[
        &[-0.04528405, 0.99500417, 0.0, 1.0],
        &[0.74359313, 0.09304865, 0.36235775, 0.0],
        &[-0.66709716, 0.03617541, -0.93203909, 0.0],
        &[2.32586047, 1.66809, 0.56410831, 0.2],
        &[-1.44321167, 2.94561275, 1.43306521, 0.3],
        &[-2.06639565, 1.82881722, -1.58868628, 0.4],
    ]);
    assert_close(jb, &want, PUBLISHED, "JacobianBody");
}

#[test]
fn jacobian_space_example() {
    let model = Model::from_space_screws("mr_js", SE3::identity(), &screws(&J_SCREWS)).unwrap();
    let mut data = model.data();
    let js = model.jacobian(&mut data, &J_THETA, Reference::Space).unwrap();
    let want = mr_to_diffik(&[
        &[0.0, 0.98006658, -0.09011564, 0.95749426],
        &[0.0, 0.19866933, 0.4445544, 0.28487557],
        &[1.0, 0.0, 0.89120736, -0.04528405],
        &[0.0, 1.95218638, -2.21635216, -0.51161537],
        &[0.2, 0.43654132, -2.43712573, 2.77535713],
        &[0.2, 2.96026613, 3.23573065, 2.22512443],
    ]);
    assert_close(js, &want, PUBLISHED, "JacobianSpace");
}

/// exp([S] theta) for a screw `(omega, v)` with unit or zero omega (Modern Robotics 3.88).
fn exp6(s: &ScrewAxis, theta: f64) -> SE3 {
    let w = Vector3::from(s.omega);
    let v = Vector3::from(s.v);
    if w.norm() < 1e-12 {
        return SE3::from_translation(v * theta);
    }
    let k = hat(&w);
    let g = Matrix3::identity() * theta + k * (1.0 - theta.cos()) + k * k * (theta - theta.sin());
    SE3::new(exp_so3(&(w * theta)), g * v)
}

/// Adjoint of `t` acting on `[v; w]` twists.
fn adjoint(t: &SE3) -> Matrix6<f64> {
    let mut ad = Matrix6::zeros();
    ad.fixed_view_mut::<3, 3>(0, 0).copy_from(&t.rotation);
    ad.fixed_view_mut::<3, 3>(3, 3).copy_from(&t.rotation);
    ad.fixed_view_mut::<3, 3>(0, 3).copy_from(&(hat(&t.translation) * t.rotation));
    ad
}

fn as_twist(s: &ScrewAxis) -> Vector6<f64> {
    Vector6::new(s.v[0], s.v[1], s.v[2], s.omega[0], s.omega[1], s.omega[2])
}

/// A random screw: revolute, helical or prismatic.
fn random_screw(rng: &mut Rng, kind: usize) -> ScrewAxis {
    match kind % 3 {
        2 => ScrewAxis { omega: [0.0; 3], v: rng.unit_vector3().into() },
        k => {
            let w = rng.unit_vector3();
            let point = rng.vector3(-1.0, 1.0);
            let pitch = if k == 0 { 0.0 } else { rng.uniform(-0.5, 0.5) };
            let v = -w.cross(&point) + w * pitch;
            ScrewAxis { omega: w.into(), v: v.into() }
        }
    }
}

fn random_pose(rng: &mut Rng) -> SE3 {
    SE3::new(exp_so3(&(rng.unit_vector3() * rng.uniform(0.0, 3.0))), rng.vector3(-1.0, 1.0))
}

#[test]
fn random_space_and_body_chains_are_products_of_exponentials() {
    let mut rng = Rng::new(SEED);
    for case in 0..cases() {
        let n = 1 + case % 7;
        let slist: Vec<ScrewAxis> = (0..n).map(|i| random_screw(&mut rng, i + case)).collect();
        let home = random_pose(&mut rng);
        let theta = rng.vec(n, -PI, PI);
        let space = Model::from_space_screws("space", home, &slist).unwrap();
        let mut data = space.data();

        // T = e^[S1 t1] ... e^[Sn tn] M, and J_s column i = Ad(e^[S1 t1] ... e^[S(i-1) t(i-1)]) S_i.
        let mut prefix = SE3::identity();
        let mut js = Matrix6xX::zeros(n);
        for (i, s) in slist.iter().enumerate() {
            js.set_column(i, &(adjoint(&prefix) * as_twist(s)));
            prefix = prefix.mul(&exp6(s, theta[i]));
        }
        let t = prefix.mul(&home);
        assert_pose_close(&space.fk(&mut data, &theta).unwrap(), &t, ROUNDING, "space PoE");
        assert_close(space.jacobian(&mut data, &theta, Reference::Space).unwrap(), &js, ROUNDING, "J_s");
        let jb = adjoint(&t.inverse()) * &js;
        assert_close(space.jacobian(&mut data, &theta, Reference::Body).unwrap(), &jb, ROUNDING, "J_b = Ad(T^-1) J_s");

        // The same robot from its body screws B_i = Ad(M^-1) S_i.
        let blist: Vec<ScrewAxis> = slist
            .iter()
            .map(|s| {
                let b = adjoint(&home.inverse()) * as_twist(s);
                ScrewAxis { omega: [b[3], b[4], b[5]], v: [b[0], b[1], b[2]] }
            })
            .collect();
        let body = Model::from_body_screws("body", home, &blist).unwrap();
        let mut data = body.data();
        assert_pose_close(&body.fk(&mut data, &theta).unwrap(), &t, ROUNDING, "body PoE");
        // T = M e^[B1 t1] ... e^[Bn tn].
        let t_body = blist.iter().zip(&theta).fold(home, |acc, (b, &th)| acc.mul(&exp6(b, th)));
        assert_pose_close(&t_body, &t, ROUNDING, "M e^[B t] = e^[S t] M");
        assert_close(
            body.jacobian(&mut data, &theta, Reference::Body).unwrap(),
            &jb,
            ROUNDING,
            "J_b of the body model",
        );
    }
}

#[test]
fn screws_must_have_unit_omega_or_unit_v() {
    let home = SE3::identity();
    let bad_omega = screws(&[[0.0, 0.0, 2.0, 0.0, 0.0, 0.0]]);
    let err = Model::from_space_screws("bad", home, &bad_omega).unwrap_err();
    assert!(matches!(&err, Error::InvalidParameter { .. }), "{err}");
    assert!(err.to_string().contains("|omega| = 2"), "{err}");
    let bad_v = screws(&[[0.0, 0.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.5, 0.0]]);
    let err = Model::from_space_screws("bad", home, &bad_v).unwrap_err();
    assert!(err.to_string().contains("axis 2") && err.to_string().contains("unit v"), "{err}");
    let nan = screws(&[[0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0]]);
    let err = Model::from_body_screws("bad", home, &nan).unwrap_err();
    assert!(matches!(&err, Error::NonFinite { .. }), "{err}");
}
