//! Helpers shared by the integration tests: a seeded generator, random
//! configurations, finite differences of forward kinematics, comparisons.

#![allow(dead_code)]

pub mod whole;

use diffik::{robots, FrameId, Model, Reference, SE3};
use nalgebra::{DMatrix, Matrix3, Matrix6xX, Vector3, Vector6};

/// Fixed seed of every randomised test.
pub const SEED: u64 = 0x5EED_D1FF_1C0F_FEE5;

/// Number of random cases per randomised test: `DIFFIK_PROPTEST_CASES`, default 20.
pub fn cases() -> usize {
    std::env::var("DIFFIK_PROPTEST_CASES").ok().and_then(|s| s.trim().parse().ok()).filter(|&n| n > 0).unwrap_or(20)
}

/// xorshift64* generator.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(if seed == 0 { 0x9E37_79B9_7F4A_7C15 } else { seed })
    }

    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    pub fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(lo, hi)).collect()
    }

    pub fn vector3(&mut self, lo: f64, hi: f64) -> Vector3<f64> {
        Vector3::new(self.uniform(lo, hi), self.uniform(lo, hi), self.uniform(lo, hi))
    }

    /// A random unit vector.
    pub fn unit_vector3(&mut self) -> Vector3<f64> {
        loop {
            let v = self.vector3(-1.0, 1.0);
            let n = v.norm();
            if n > 0.1 && n <= 1.0 {
                return v / n;
            }
        }
    }
}

/// A random configuration within the joint limits; unlimited angular joints
/// in [-pi, pi], unlimited prismatic ones in [-1, 1].
pub fn random_q(model: &Model, rng: &mut Rng) -> Vec<f64> {
    model
        .joints()
        .iter()
        .map(|j| {
            let default = if j.kind.is_angular() { std::f64::consts::PI } else { 1.0 };
            let lo = if j.lower.is_finite() { j.lower } else { -default };
            let hi = if j.upper.is_finite() { j.upper } else { default };
            rng.uniform(lo, hi)
        })
        .collect()
}

/// Every built-in robot with its default parameters.
pub fn builtins() -> Vec<Model> {
    robots::NAMES.iter().map(|n| robots::by_name(n).expect("built-in robot")).collect()
}

/// so(3) hat.
pub fn hat(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// Rotation vector of `r` (axis times angle), for angles below pi.
pub fn log_so3(r: &Matrix3<f64>) -> Vector3<f64> {
    let vee = Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]) * 0.5;
    let cos = ((r.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let sin = vee.norm();
    let angle = sin.atan2(cos);
    if sin < 1e-300 {
        return Vector3::zeros();
    }
    vee * (angle / sin)
}

/// Rodrigues' formula.
pub fn exp_so3(w: &Vector3<f64>) -> Matrix3<f64> {
    let theta = w.norm();
    if theta < 1e-300 {
        return Matrix3::identity();
    }
    let k = hat(&(w / theta));
    Matrix3::identity() + k * theta.sin() + k * k * (1.0 - theta.cos())
}

/// Pose of `frame` at `q`.
pub fn pose(model: &Model, q: &[f64], frame: FrameId) -> SE3 {
    let mut data = model.data();
    model.fk_frame(&mut data, q, frame).expect("fk")
}

/// The twist `[v; w]` of `frame` in `reference` from the poses at `t-` and
/// `t+` a time `2 dt` apart, with `mid` the pose at the middle.
fn twist_from_poses(minus: &SE3, plus: &SE3, mid: &SE3, dt2: f64, reference: Reference) -> Vector6<f64> {
    let p_dot = (plus.translation - minus.translation) / dt2;
    let (v, w) = match reference {
        Reference::World => (p_dot, log_so3(&(plus.rotation * minus.rotation.transpose())) / dt2),
        Reference::Body => {
            (mid.rotation.transpose() * p_dot, log_so3(&(minus.rotation.transpose() * plus.rotation)) / dt2)
        }
        Reference::Space => {
            // Velocity of the body point at the base origin: v_tip + w x (0 - p) = v_tip + p x w.
            let w = log_so3(&(plus.rotation * minus.rotation.transpose())) / dt2;
            (p_dot + mid.translation.cross(&w), w)
        }
    };
    Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
}

/// The Jacobian of `frame` by central differences of forward kinematics,
/// moving along each velocity entry with `Model::integrate` (`q +- h e_i`
/// for one-value joints).
pub fn fd_jacobian(model: &Model, q: &[f64], frame: FrameId, reference: Reference, h: f64) -> Matrix6xX<f64> {
    let mid = pose(model, q, frame);
    let mut jac = Matrix6xX::zeros(model.nv());
    for i in 0..model.nv() {
        let mut e = vec![0.0; model.nv()];
        e[i] = h;
        let qp = model.integrate(q, &e).expect("integrate");
        e[i] = -h;
        let qm = model.integrate(q, &e).expect("integrate");
        let col = twist_from_poses(&pose(model, &qm, frame), &pose(model, &qp, frame), &mid, 2.0 * h, reference);
        jac.set_column(i, &col);
    }
    jac
}

/// The twist of `frame` moving with joint rates `q_dot` at `q`, by central
/// differences along the path `q + t q_dot`.
pub fn fd_twist(model: &Model, q: &[f64], q_dot: &[f64], frame: FrameId, reference: Reference, h: f64) -> Vector6<f64> {
    let qp: Vec<f64> = q.iter().zip(q_dot).map(|(a, b)| a + h * b).collect();
    let qm: Vec<f64> = q.iter().zip(q_dot).map(|(a, b)| a - h * b).collect();
    let mid = pose(model, q, frame);
    twist_from_poses(&pose(model, &qm, frame), &pose(model, &qp, frame), &mid, 2.0 * h, reference)
}

/// Largest absolute entry-wise difference of two equally sized matrices.
pub fn max_abs_diff<R: nalgebra::Dim, C: nalgebra::Dim, S1, S2>(
    a: &nalgebra::Matrix<f64, R, C, S1>,
    b: &nalgebra::Matrix<f64, R, C, S2>,
) -> f64
where
    S1: nalgebra::RawStorage<f64, R, C>,
    S2: nalgebra::RawStorage<f64, R, C>,
{
    assert_eq!(a.shape(), b.shape(), "shapes differ");
    a.iter().zip(b.iter()).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// Asserts that `got` and `want` agree entry-wise within `tol`.
#[track_caller]
pub fn assert_close<R: nalgebra::Dim, C: nalgebra::Dim, S1, S2>(
    got: &nalgebra::Matrix<f64, R, C, S1>,
    want: &nalgebra::Matrix<f64, R, C, S2>,
    tol: f64,
    what: &str,
) where
    S1: nalgebra::RawStorage<f64, R, C>,
    S2: nalgebra::RawStorage<f64, R, C>,
{
    let err = max_abs_diff(got, want);
    assert!(
        err <= tol,
        "{what}: max |difference| = {err:.3e} > {tol:.1e}\ngot  = {}\nwant = {}",
        to_dmatrix(got),
        to_dmatrix(want)
    );
}

fn to_dmatrix<R: nalgebra::Dim, C: nalgebra::Dim, S: nalgebra::RawStorage<f64, R, C>>(
    m: &nalgebra::Matrix<f64, R, C, S>,
) -> DMatrix<f64> {
    DMatrix::from_iterator(m.nrows(), m.ncols(), m.iter().copied())
}

/// Asserts that two poses agree within `tol` (rotation and translation entries).
#[track_caller]
pub fn assert_pose_close(got: &SE3, want: &SE3, tol: f64, what: &str) {
    assert_close(&got.rotation, &want.rotation, tol, &format!("{what} (rotation)"));
    assert_close(&got.translation, &want.translation, tol, &format!("{what} (translation)"));
}

/// Builds a 4x4-style pose from a row-major 3x4 block.
pub fn se3_from_rows(m: [[f64; 4]; 3]) -> SE3 {
    SE3::new(
        Matrix3::new(m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2]),
        Vector3::new(m[0][3], m[1][3], m[2][3]),
    )
}
