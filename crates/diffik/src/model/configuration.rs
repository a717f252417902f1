//! The configuration space: limits per entry of `q` and `v`, the neutral and
//! random configurations, and moving on it with `integrate`/`difference`
//! (Pinocchio's conventions), so that a quaternion stays a unit quaternion
//! and nothing adds a rate to one by hand.

use nalgebra::{Matrix3, Vector3};

use super::{Joint, JointKind, Model, Rng};
use crate::error::{check_vector, try_vec, Error, Result};
use crate::spatial::{exp_se3, log_se3, Quaternion, Twist, SE3};

/// How far a quaternion's norm may be from 1 in a configuration.
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-6;

impl Model {
    /// Lower position limits, `(nq,)`: each one-value joint's, the
    /// translation limits of a free-flyer or planar joint on its `x, y(, z)`,
    /// `-inf` on angles that wrap and quaternion entries.
    pub fn lower(&self) -> Vec<f64> {
        self.q_bounds(|j| j.lower, f64::NEG_INFINITY)
    }

    /// Upper position limits, `(nq,)` (see [`Model::lower`]).
    pub fn upper(&self) -> Vec<f64> {
        self.q_bounds(|j| j.upper, f64::INFINITY)
    }

    /// This model with `joint`'s position limits `[lower, upper]` (rad or m;
    /// `-inf`/`inf` for none). For a free-flyer or planar joint they bound
    /// each of its translations (m): a floating base is unbounded until it is
    /// given limits, and [`Model::random_configurations`] then draws the base
    /// within them (else within +-1 m).
    ///
    /// # Errors
    /// An unknown joint (the names listed), `lower >= upper` or NaN, a mimic
    /// joint (it follows its master's limits), a spherical joint (no position
    /// limits), finite limits on a continuous joint (it wraps: load it as
    /// revolute).
    pub fn with_joint_limits(&self, joint: &str, lower: f64, upper: f64) -> Result<Model> {
        let j = self.joint_id(joint)?;
        let (kind, name) = (self.joints[j].kind, &self.joints[j].name);
        let refuse = |why: String| Err(Error::invalid("joint limits", format!("joint '{name}': {why}")));
        if lower.is_nan() || upper.is_nan() || lower >= upper {
            return refuse(format!("lower = {lower}, upper = {upper}; give lower < upper (-inf or inf for none)"));
        }
        if let Some(m) = self.joints[j].mimic {
            return refuse(format!(
                "a mimic joint follows its master's limits; limit '{}' instead",
                self.joints[m.master].name
            ));
        }
        match kind {
            JointKind::Spherical => return refuse("a spherical joint has no position limits".into()),
            JointKind::Continuous if lower.is_finite() || upper.is_finite() => {
                return refuse("a continuous joint wraps around; to limit it, make it revolute".into())
            }
            _ => {}
        }
        let mut m = self.clone();
        m.joints[j].lower = lower;
        m.joints[j].upper = upper;
        Ok(m)
    }

    fn q_bounds(&self, bound: impl Fn(&Joint) -> f64, free: f64) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.nq());
        for j in self.joints.iter().filter(|j| j.mimic.is_none()) {
            match j.kind {
                JointKind::FreeFlyer => out.extend([bound(j), bound(j), bound(j), free, free, free, free]),
                JointKind::Planar => out.extend([bound(j), bound(j), free]),
                JointKind::Spherical => out.extend([free; 4]),
                _ => out.push(bound(j)),
            }
        }
        out
    }

    /// Velocity limits, `(nv,)` (`+inf` where none is given).
    pub fn velocity_limit(&self) -> Vec<f64> {
        self.v_values(|j| j.velocity)
    }

    /// Effort limits, `(nv,)` (`+inf` where none is given).
    pub fn effort_limit(&self) -> Vec<f64> {
        self.v_values(|j| j.effort)
    }

    fn v_values(&self, value: impl Fn(&Joint) -> f64) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.nv());
        for j in self.joints.iter().filter(|j| j.mimic.is_none()) {
            out.extend(std::iter::repeat_n(value(j), j.kind.nv()));
        }
        out
    }

    /// The neutral configuration: 0 for each one-value joint whose limits
    /// contain it (otherwise the middle of its limits), the identity pose
    /// for the base joints (position at the origin, quaternion
    /// `(0, 0, 0, 1)`), as Pinocchio's `neutral`.
    pub fn neutral(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.nq());
        for j in self.joints.iter().filter(|j| j.mimic.is_none()) {
            match j.kind {
                JointKind::FreeFlyer => out.extend([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
                JointKind::Planar => out.extend([0.0; 3]),
                JointKind::Spherical => out.extend([0.0, 0.0, 0.0, 1.0]),
                _ => out.push(if j.lower <= 0.0 && 0.0 <= j.upper { 0.0 } else { 0.5 * (j.lower + j.upper) }),
            }
        }
        out
    }

    /// `count` configurations drawn uniformly within the limits, row-major
    /// `(count, nq)`. Unlimited angles are drawn in `[-pi, pi]`, unlimited
    /// translations (prismatic joints, a free or planar base) in `[-1, 1]`
    /// m, rotations of a free-flyer or spherical joint uniformly over all
    /// rotations. Deterministic in `seed`.
    ///
    /// # Errors
    /// [`Error::OutOfMemory`] when `count x nq` values do not fit in memory.
    pub fn random_configurations(&self, count: usize, seed: u64) -> Result<Vec<f64>> {
        let mut out = try_vec("random configurations", count, self.nq())?;
        let mut draws = self.random_draws(seed);
        for _ in 0..count {
            out.extend_from_slice(draws.next_configuration());
        }
        Ok(out)
    }

    /// The configurations of [`Model::random_configurations`], one at a time.
    pub(crate) fn random_draws(&self, seed: u64) -> RandomDraws {
        let (mut bounds, mut quaternions) = (Vec::with_capacity(self.nq()), Vec::new());
        for j in self.joints.iter().filter(|j| j.mimic.is_none()) {
            let translation = sampling_bounds(j.lower, j.upper, false);
            let free_angle = sampling_bounds(f64::NEG_INFINITY, f64::INFINITY, true);
            match j.kind {
                JointKind::FreeFlyer => {
                    quaternions.push(bounds.len() + 3);
                    bounds.extend([
                        translation,
                        translation,
                        translation,
                        (0.0, 0.0),
                        (0.0, 0.0),
                        (0.0, 0.0),
                        (0.0, 1.0),
                    ]);
                }
                JointKind::Planar => bounds.extend([translation, translation, free_angle]),
                JointKind::Spherical => {
                    quaternions.push(bounds.len());
                    bounds.extend([(0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 1.0)]);
                }
                kind => bounds.push(sampling_bounds(j.lower, j.upper, kind.is_angular())),
            }
        }
        RandomDraws { rng: Rng::new(seed), bounds, quaternions, q: vec![0.0; self.nq()] }
    }

    /// True when every value is within its limits (see [`Model::lower`]).
    pub fn within_limits(&self, q: &[f64]) -> bool {
        q.len() == self.nq() && self.lower().iter().zip(self.upper()).zip(q).all(|((&lo, hi), &v)| lo <= v && v <= hi)
    }

    /// The configuration reached from `q` after the velocity `v` for one
    /// unit of time (pass `v * dt` for a step of `dt` s): `q + v` for the
    /// one-value joints; for a free-flyer the pose `M(q) exp(v)` (the body
    /// twist `[v; w]` held constant), for a planar joint its exponential on
    /// SE(2), for a spherical one `R(q) exp(w)`, quaternions unit.
    pub fn integrate(&self, q: &[f64], v: &[f64]) -> Result<Vec<f64>> {
        let mut out = vec![0.0; self.nq()];
        self.integrate_into(q, v, &mut out)?;
        Ok(out)
    }

    /// [`Model::integrate`] into `out` (`nq`).
    pub fn integrate_into(&self, q: &[f64], v: &[f64], out: &mut [f64]) -> Result<()> {
        self.check_configuration(q)?;
        check_vector("v", v, self.nv())?;
        if out.len() != self.nq() {
            return Err(Error::SizeMismatch { what: "out (nq)".into(), expected: self.nq(), got: out.len() });
        }
        for (j, (&a, &b)) in self.joints.iter().zip(self.layout.idx_q.iter().zip(&self.layout.idx_v)) {
            if j.mimic.is_some() {
                continue;
            }
            match j.kind {
                JointKind::FreeFlyer => {
                    let m = free_flyer_pose(&q[a..a + 7]).mul(&exp_se3(&Twist::new(
                        Vector3::new(v[b], v[b + 1], v[b + 2]),
                        Vector3::new(v[b + 3], v[b + 4], v[b + 5]),
                    )));
                    out[a..a + 3].copy_from_slice(m.translation.as_slice());
                    let r = unit(&q[a + 3..a + 7]).mul(&Quaternion::from_rotation_vector(&Vector3::new(
                        v[b + 3],
                        v[b + 4],
                        v[b + 5],
                    )));
                    write_unit(&r, &mut out[a + 3..a + 7]);
                }
                JointKind::Planar => {
                    let (x, y, t) = planar_exp(q[a], q[a + 1], q[a + 2], v[b], v[b + 1], v[b + 2]);
                    out[a..a + 3].copy_from_slice(&[x, y, t]);
                }
                JointKind::Spherical => {
                    let r = unit(&q[a..a + 4]).mul(&Quaternion::from_rotation_vector(&Vector3::new(
                        v[b],
                        v[b + 1],
                        v[b + 2],
                    )));
                    write_unit(&r, &mut out[a..a + 4]);
                }
                _ => out[a] = q[a] + v[b],
            }
        }
        if let Some(bad) = out.iter().position(|x| !x.is_finite()) {
            return Err(Error::invalid(
                "v",
                format!("integrating it gives a non-finite value at q[{bad}]; pass a finite, smaller velocity"),
            ));
        }
        Ok(())
    }

    /// The velocity `v` (`nv`) with `integrate(q0, v) = q1`: `q1 - q0` for
    /// the one-value joints (a continuous joint's the shorter way round, in
    /// `[-pi, pi]`, so up to whole turns), the logarithm of `M(q0)^-1 M(q1)` for a
    /// free-flyer (body twist, rotation angle in `[0, pi]`), on SE(2) for a
    /// planar joint, `log(R0^T R1)` for a spherical one.
    pub fn difference(&self, q0: &[f64], q1: &[f64]) -> Result<Vec<f64>> {
        self.check_configuration(q0)?;
        self.check_configuration(q1)?;
        let mut out = vec![0.0; self.nv()];
        for (j, (&a, &b)) in self.joints.iter().zip(self.layout.idx_q.iter().zip(&self.layout.idx_v)) {
            if j.mimic.is_some() {
                continue;
            }
            match j.kind {
                JointKind::FreeFlyer => {
                    let rel = free_flyer_pose(&q0[a..a + 7]).inverse().mul(&free_flyer_pose(&q1[a..a + 7]));
                    let xi = log_se3(&rel);
                    out[b..b + 3].copy_from_slice(xi.linear.as_slice());
                    out[b + 3..b + 6].copy_from_slice(xi.angular.as_slice());
                }
                JointKind::Planar => {
                    let (vx, vy, w) = planar_log(&q0[a..a + 3], &q1[a..a + 3]);
                    out[b..b + 3].copy_from_slice(&[vx, vy, w]);
                }
                JointKind::Spherical => {
                    let rel = unit(&q0[a..a + 4]).conjugate().mul(&unit(&q1[a..a + 4]));
                    out[b..b + 3].copy_from_slice(rel.to_rotation_vector().as_slice());
                }
                JointKind::Continuous => {
                    // the shorter way round, in [-pi, pi], as Pinocchio's
                    let d = q1[a] - q0[a];
                    out[b] = d - std::f64::consts::TAU * (d / std::f64::consts::TAU).round();
                }
                _ => out[b] = q1[a] - q0[a],
            }
        }
        if out.iter().any(|x| !x.is_finite()) {
            return Err(Error::invalid("q1", "the difference overflows; pass configurations of finite, moderate size"));
        }
        Ok(out)
    }

    /// The configuration a fraction `t` of the way from `q0` to `q1`:
    /// `integrate(q0, t difference(q0, q1))` (`t` in `[0, 1]`).
    pub fn interpolate(&self, q0: &[f64], q1: &[f64], t: f64) -> Result<Vec<f64>> {
        if !(0.0..=1.0).contains(&t) {
            return Err(Error::invalid("t", format!("t = {t}; pass a fraction in [0, 1]")));
        }
        let d: Vec<f64> = self.difference(q0, q1)?.iter().map(|x| x * t).collect();
        self.integrate(q0, &d)
    }

    /// `q` with every quaternion scaled to unit length (the rest as it is).
    /// A zero or non-finite quaternion is an error.
    pub fn normalize(&self, q: &[f64]) -> Result<Vec<f64>> {
        check_vector("q", q, self.nq())?;
        let mut out = q.to_vec();
        for (j, &a) in self.joints.iter().zip(&self.layout.idx_q) {
            let at = match (j.mimic, j.kind) {
                (None, JointKind::FreeFlyer) => a + 3,
                (None, JointKind::Spherical) => a,
                _ => continue,
            };
            let quat = Quaternion::from_array([q[at], q[at + 1], q[at + 2], q[at + 3]]);
            let n = quat.normalize().map_err(|_| {
                Error::invalid("q", format!("the quaternion of joint '{}' (q[{at}..{}]) is zero", j.name, at + 4))
            })?;
            out[at..at + 4].copy_from_slice(&n.to_array());
        }
        Ok(out)
    }

    /// Checks the quaternions of `q` (already of length `nq`, finite).
    pub(crate) fn check_quaternions(&self, q: &[f64]) -> Result<()> {
        if self.layout.simple {
            return Ok(());
        }
        for (j, &a) in self.joints.iter().zip(&self.layout.idx_q) {
            let at = match (j.mimic, j.kind) {
                (None, JointKind::FreeFlyer) => a + 3,
                (None, JointKind::Spherical) => a,
                _ => continue,
            };
            let norm = q[at..at + 4].iter().map(|x| x * x).sum::<f64>().sqrt();
            if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
                return Err(Error::invalid(
                    "q",
                    format!(
                        "the quaternion (x, y, z, w) of joint '{}' at q[{at}..{}] has norm {norm}; it must be a unit \
                         quaternion: pass model.normalize(q), and move q with model.integrate",
                        j.name,
                        at + 4
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The pose `(p, R)` of free-flyer values `x, y, z, qx, qy, qz, qw`.
pub(crate) fn free_flyer_pose(q: &[f64]) -> SE3 {
    SE3::new(unit(&q[3..7]).to_matrix(), Vector3::new(q[0], q[1], q[2]))
}

/// The unit quaternion of four values `(x, y, z, w)` (checked near unit).
pub(crate) fn unit(q: &[f64]) -> Quaternion {
    let quat = Quaternion::from_array([q[0], q[1], q[2], q[3]]);
    quat.normalize().unwrap_or_default()
}

fn write_unit(q: &Quaternion, out: &mut [f64]) {
    let n = q.normalize().unwrap_or_default();
    out.copy_from_slice(&n.to_array());
}

/// The planar pose `(x, y, yaw)` after the constant twist `(vx, vy, w)`
/// (in the moving frame) for one unit of time: SE(2)'s exponential.
pub(crate) fn planar_exp(x: f64, y: f64, yaw: f64, vx: f64, vy: f64, w: f64) -> (f64, f64, f64) {
    let (s, c) = w.sin_cos();
    // sin w / w and (1 - cos w) / w, by their series near 0
    let (a, b) = if w.abs() < 1e-4 { (1.0 - w * w / 6.0, 0.5 * w) } else { (s / w, (1.0 - c) / w) };
    let (dx, dy) = (a * vx - b * vy, b * vx + a * vy);
    let (sy, cy) = yaw.sin_cos();
    (x + cy * dx - sy * dy, y + sy * dx + cy * dy, yaw + w)
}

/// The twist `(vx, vy, w)` with `planar_exp(q0, twist) = q1` up to a turn of the yaw.
fn planar_log(q0: &[f64], q1: &[f64]) -> (f64, f64, f64) {
    let (sy, cy) = q0[2].sin_cos();
    let (dx, dy) = (q1[0] - q0[0], q1[1] - q0[1]);
    let (lx, ly) = (cy * dx + sy * dy, -sy * dx + cy * dy);
    let d = q1[2] - q0[2];
    let w = d.sin().atan2(d.cos());
    let (s, c) = w.sin_cos();
    let (a, b) = if w.abs() < 1e-4 { (1.0 - w * w / 6.0, 0.5 * w) } else { (s / w, (1.0 - c) / w) };
    // invert [[a, -b], [b, a]]
    let det = a * a + b * b;
    (((a * lx + b * ly) / det), ((-b * lx + a * ly) / det), w)
}

/// The rotation `Rz(yaw)` and translation `(x, y, 0)` of planar values.
pub(crate) fn planar_pose(q: &[f64]) -> SE3 {
    let (s, c) = q[2].sin_cos();
    SE3::new(Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0), Vector3::new(q[0], q[1], 0.0))
}

/// A stream of random configurations within the sampling bounds.
pub(crate) struct RandomDraws {
    rng: Rng,
    bounds: Vec<(f64, f64)>,
    /// Where a quaternion starts in `q`: drawn uniformly over rotations.
    quaternions: Vec<usize>,
    q: Vec<f64>,
}

impl RandomDraws {
    /// The next configuration (`nq` values).
    pub(crate) fn next_configuration(&mut self) -> &[f64] {
        for (v, &(lo, hi)) in self.q.iter_mut().zip(&self.bounds) {
            *v = sample_between(lo, hi, self.rng.next_f64());
        }
        for &at in &self.quaternions {
            // Shoemake's uniform rotation from three uniforms
            let (u1, u2, u3) = (self.rng.next_f64(), self.rng.next_f64(), self.rng.next_f64());
            let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
            let tau = std::f64::consts::TAU;
            let q = [a * (tau * u2).sin(), a * (tau * u2).cos(), b * (tau * u3).sin(), b * (tau * u3).cos()];
            self.q[at..at + 4].copy_from_slice(&q);
        }
        &self.q
    }
}

/// `lo + (hi - lo) u` for `u` in `[0, 1)`, inside `[lo, hi]` even when
/// `hi - lo` overflows (limits near +-1.8e308).
fn sample_between(lo: f64, hi: f64, u: f64) -> f64 {
    let width = hi - lo;
    let v = if width.is_finite() { lo + width * u } else { lo * (1.0 - u) + hi * u };
    v.clamp(lo, hi)
}

fn sampling_bounds(lower: f64, upper: f64, angle: bool) -> (f64, f64) {
    let default = if angle { std::f64::consts::PI } else { 1.0 };
    match (lower.is_finite(), upper.is_finite()) {
        (true, true) => (lower, upper),
        // one side given: a range of the default's width from it
        (true, false) => (lower, lower + 2.0 * default),
        (false, true) => (upper - 2.0 * default, upper),
        (false, false) => (-default, default),
    }
}
