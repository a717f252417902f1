//! Statics: joint torques from a tip wrench, `tau = J^T w`; the tip wrench
//! from joint torques through a pseudo-inverse or damped least squares,
//! flagged near a singularity; wrench and twist frame changes between the
//! frames of a model; the velocity and force ellipsoids.
//!
//! Wrenches are `[f; m]` (N, N m) and twists `[v; w]` (m/s, rad/s). A
//! Jacobian and the wrench it multiplies must agree on the reference point
//! and axes: for [`Reference::World`] (the default) the wrench acts at the
//! tip origin in base axes; for [`Reference::Body`] at the tip origin in tip
//! axes; for [`Reference::Space`] about the base origin in base axes. Then
//! virtual work holds: `tau . q_dot = w . (J q_dot)`.
//!
//! The twist and wrench transforms themselves are [`SE3::adjoint`],
//! [`SE3::adjoint_dual`], [`SE3::act_twist`], [`SE3::act_wrench`],
//! [`Twist::shift`] and [`Wrench::shift`]; this module applies them between
//! model frames.

use nalgebra::{DMatrix, DVector, Dim, Matrix, RawStorage};

use crate::dense::complete_orthonormal;
use crate::error::{check_vector, Error, Result};
use crate::linalg::{LinalgWorkspace, DEFAULT_RCOND};
use crate::model::FrameId;
use crate::spatial::{Twist, Wrench, SE3};
use crate::{Data, Model, Reference};

/// Below this ratio `sigma_min / sigma_max` a Jacobian counts as near a
/// singularity: a unit task velocity needs at least 100 times the joint
/// rate of the best-conditioned direction, and forces blow up as much.
pub const NEAR_SINGULAR_RCOND: f64 = 1e-2;

fn check_matrix<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(what: &str, j: &Matrix<f64, R, C, S>) -> Result<()> {
    let (m, n) = j.shape();
    for r in 0..m {
        for c in 0..n {
            let v = j[(r, c)];
            if !v.is_finite() {
                return Err(Error::NonFinite { what: format!("{what} entry ({r}, {c})"), index: r * n + c, value: v });
            }
        }
    }
    Ok(())
}

/// `tau = J^T w` into `tau` (n entries) for an `m x n` Jacobian and an
/// m-entry wrench (rows matching J's: `[f; m]` for a full `6 x n` J).
/// Allocation-free.
pub fn joint_torques<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
    wrench: &[f64],
    tau: &mut [f64],
) -> Result<()> {
    let (m, n) = j.shape();
    check_matrix("J", j)?;
    check_vector("wrench entries (rows of J)", wrench, m)?;
    if tau.len() != n {
        return Err(Error::SizeMismatch { what: "torque entries (columns of J)".into(), expected: n, got: tau.len() });
    }
    for (c, t) in tau.iter_mut().enumerate() {
        *t = (0..m).map(|r| j[(r, c)] * wrench[r]).sum();
        if !t.is_finite() {
            return Err(Error::invalid(
                "wrench",
                format!(
                    "the torque of joint {}, J^T w, overflows the double range (J and w too large together); \
                     scale them down",
                    c + 1
                ),
            ));
        }
    }
    Ok(())
}

/// How [`tip_wrench`] inverts `J^T`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WrenchSolver {
    /// `w = (J^+)^T tau`, singular values `<= rcond * sigma_max` dropped:
    /// the least-squares wrench of minimum norm. Unbounded near a singularity.
    Pinv {
        /// Relative singular-value cutoff, in `[0, 1)`.
        rcond: f64,
    },
    /// `w = J (J^T J + lambda^2 I)^-1 tau`: each singular direction gets the
    /// gain `sigma / (sigma^2 + lambda^2) <= 1 / (2 lambda)`.
    Dls {
        /// `lambda >= 0`, in J's units.
        damping: f64,
    },
}

impl Default for WrenchSolver {
    fn default() -> Self {
        Self::Pinv { rcond: DEFAULT_RCOND }
    }
}

/// The tip wrench that joint torques hold in balance, from [`tip_wrench`].
#[derive(Debug, Clone, PartialEq)]
pub struct TipWrench {
    /// The wrench (m entries, J's rows), N and N m.
    pub wrench: DVector<f64>,
    /// `tau - J^T w` (n entries): torque that no tip wrench balances (zero
    /// when tau is in the range of `J^T`, e.g. for a square non-singular J).
    pub residual: DVector<f64>,
    /// Singular values of J, descending, `min(m, n)` of them.
    pub singular_values: DVector<f64>,
    /// Largest `|w| / |tau|` the inverse can produce: `1 / sigma` of the
    /// smallest kept singular value (pinv) or `max sigma / (sigma^2 +
    /// lambda^2)` (DLS). Near a singularity it is huge for pinv.
    pub force_gain: f64,
    /// `sigma_min <= near_rcond * sigma_max`: small torques can mean very
    /// large tip forces along the lost directions.
    pub near_singular: bool,
}

/// The tip wrench balanced by joint torques `tau` (n entries), for an
/// `m x n` Jacobian: the least-squares solution of `J^T w = tau` through
/// a pseudo-inverse or DLS (see [`WrenchSolver`]). `near_rcond` (in
/// `(0, 1)`, default [`NEAR_SINGULAR_RCOND`]) sets the `near_singular` flag.
///
/// Near a singularity `J^T` loses rank and the pseudo-inverse force along
/// the lost direction grows like `1 / sigma_min` (the notes' `f_x -> inf`):
/// check `near_singular` or use DLS.
pub fn tip_wrench<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
    tau: &[f64],
    solver: WrenchSolver,
    near_rcond: f64,
) -> Result<TipWrench> {
    let (m, n) = j.shape();
    let mut ws = LinalgWorkspace::new(m, n);
    let mut out = TipWrench {
        wrench: DVector::zeros(m),
        residual: DVector::zeros(n),
        singular_values: DVector::zeros(m.min(n)),
        force_gain: 0.0,
        near_singular: false,
    };
    tip_wrench_into(&mut ws, j, tau, solver, near_rcond, &mut out)?;
    Ok(out)
}

/// [`tip_wrench`] without allocating: `ws` is a workspace for `m x n`
/// matrices and `out` a result whose vectors have `m`, `n` and `min(m, n)`
/// entries (e.g. from a previous call); both are overwritten.
pub fn tip_wrench_into<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    ws: &mut LinalgWorkspace,
    j: &Matrix<f64, R, C, S>,
    tau: &[f64],
    solver: WrenchSolver,
    near_rcond: f64,
    out: &mut TipWrench,
) -> Result<()> {
    let (m, n) = j.shape();
    check_matrix("J", j)?;
    check_vector("torque entries (columns of J)", tau, n)?;
    check_near(near_rcond)?;
    for (what, expected, got) in [
        ("wrench entries of the output (rows of J)", m, out.wrench.len()),
        ("residual entries of the output (columns of J)", n, out.residual.len()),
        ("singular values of the output (min(m, n))", m.min(n), out.singular_values.len()),
    ] {
        if expected != got {
            return Err(Error::SizeMismatch { what: what.into(), expected, got });
        }
    }
    // (cut, lambda^2): singular values <= cut are dropped; lambda^2 > 0 damps
    let (cut_rel, l2) = match solver {
        WrenchSolver::Pinv { rcond } => {
            if !(0.0..1.0).contains(&rcond) {
                return Err(Error::invalid(
                    "rcond",
                    format!(
                        "expected a relative singular-value cutoff in [0, 1) (default {}), got {}",
                        crate::error::py_float(DEFAULT_RCOND),
                        crate::error::py_float(rcond)
                    ),
                ));
            }
            (rcond, 0.0)
        }
        WrenchSolver::Dls { damping } => {
            if !(damping.is_finite() && damping >= 0.0) {
                return Err(Error::invalid(
                    "damping",
                    format!("expected a finite damping factor >= 0 (units of J's singular values), got {damping}"),
                ));
            }
            (DEFAULT_RCOND, damping * damping)
        }
    };
    ws.svd(j)?;
    let s = ws.singular_values();
    let (u, v) = (ws.left_singular_vectors(), ws.right_singular_vectors());
    let smax = s.iter().copied().fold(0.0, f64::max);
    let smin = s.iter().copied().fold(f64::INFINITY, f64::min);
    let cut = cut_rel * smax;
    let gain = |x: f64| {
        if l2 > 0.0 {
            x / (x * x + l2)
        } else if x > cut {
            1.0 / x
        } else {
            0.0
        }
    };
    out.wrench.fill(0.0);
    out.force_gain = 0.0;
    for i in 0..s.len() {
        let g = gain(s[i]);
        out.force_gain = out.force_gain.max(g);
        if g != 0.0 {
            let coef = g * v.column(i).iter().zip(tau).map(|(a, b)| a * b).sum::<f64>();
            out.wrench.axpy(coef, &u.column(i), 1.0);
        }
    }
    if out.wrench.iter().any(|x| !x.is_finite()) {
        return Err(Error::Singular(
            "the tip wrench overflowed: J is singular to working precision; use a damping > 0 or increase rcond".into(),
        ));
    }
    out.singular_values.copy_from(s);
    joint_torques(j, out.wrench.as_slice(), out.residual.as_mut_slice())?;
    for (r, t) in out.residual.iter_mut().zip(tau) {
        *r = t - *r;
    }
    out.near_singular = s.is_empty() || smin <= near_rcond * smax;
    Ok(())
}

fn check_near(near_rcond: f64) -> Result<()> {
    if near_rcond > 0.0 && near_rcond < 1.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            "near",
            format!(
                "expected a relative singular-value threshold in (0, 1) (default {NEAR_SINGULAR_RCOND}), got {near_rcond}"
            ),
        ))
    }
}

/// An ellipsoid in task space: unit principal `axes` (columns, `m x k`) and
/// their semi-axis `lengths` (k entries), `k = min(m, n)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Ellipsoid {
    /// Unit principal axes as columns (the left singular vectors of J).
    pub axes: DMatrix<f64>,
    /// Semi-axis lengths, in the order of `axes`.
    pub lengths: DVector<f64>,
}

/// The velocity manipulability ellipsoid `{J q_dot : |q_dot| <= 1}` of an
/// `m x n` Jacobian: axes the left singular vectors `u_i`, lengths the
/// singular values `sigma_i` (task units per unit joint rate).
///
/// For `m > n` the `m - n` directions not listed have length 0.
pub fn velocity_ellipsoid<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(j: &Matrix<f64, R, C, S>) -> Result<Ellipsoid> {
    let (axes, s) = left_svd(j)?;
    Ok(Ellipsoid { axes, lengths: s })
}

/// The force manipulability ellipsoid `{w : |J^T w| <= 1}` of an `m x n`
/// Jacobian, the wrenches that unit joint torques can balance: the same
/// axes as the velocity ellipsoid, lengths `1 / sigma_i` (infinite where
/// `sigma_i = 0`: along a lost direction the structure bears any force).
/// Long where the velocity ellipsoid is short: the duality of `x_dot = J
/// q_dot` and `tau = J^T w`.
///
/// For `m > n` the `m - n` directions not listed are borne by the
/// structure (infinite length).
pub fn force_ellipsoid<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(j: &Matrix<f64, R, C, S>) -> Result<Ellipsoid> {
    let (axes, s) = left_svd(j)?;
    let lengths = s.map(|x| if x > 0.0 { 1.0 / x } else { f64::INFINITY });
    Ok(Ellipsoid { axes, lengths })
}

/// Left singular vectors (`m x k`, every column unit, completed where the
/// SVD leaves zero columns) and singular values.
fn left_svd<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
) -> Result<(DMatrix<f64>, DVector<f64>)> {
    let (m, n) = j.shape();
    check_matrix("J", j)?;
    let mut ws = LinalgWorkspace::new(m, n);
    ws.svd(j)?;
    let mut u = ws.left_singular_vectors().clone();
    complete_orthonormal(&mut u);
    Ok((u, ws.singular_values().clone()))
}

impl Model {
    /// `tau = J^T w` (nv entries, N m or N) for the wrench `w` applied at
    /// `frame`, expressed as `reference` says (for `World`: at the frame's
    /// origin in base axes; see the module docs).
    pub fn joint_torques(
        &self,
        data: &mut Data,
        q: &[f64],
        frame: FrameId,
        reference: Reference,
        wrench: &Wrench,
    ) -> Result<DVector<f64>> {
        let w = wrench.to_vector();
        let j = self.frame_jacobian(data, q, frame, reference)?;
        let mut tau = DVector::zeros(j.ncols());
        joint_torques(j, w.as_slice(), tau.as_mut_slice())?;
        Ok(tau)
    }

    /// The pose of `frame` in `relative_to` at `q`: `T_rel^-1 T_frame`, so a
    /// point in `frame` maps to `relative_to` coordinates.
    pub fn relative_pose(&self, data: &mut Data, q: &[f64], frame: FrameId, relative_to: FrameId) -> Result<SE3> {
        self.check_frame(relative_to)?;
        self.forward_kinematics(data, q)?;
        let a = self.frame_pose(data, frame)?;
        let b = self.frame_pose(data, relative_to)?;
        Ok(b.inverse().mul(&a))
    }

    /// A wrench measured in frame `from` (about its origin, in its axes, e.g.
    /// a load-cell reading) as the equivalent wrench about the origin of
    /// frame `to`, in `to`'s axes: `f_to = R f`, `m_to = R m + p x (R f)`
    /// with `(R, p)` the pose of `from` in `to` (the dual adjoint).
    pub fn wrench_to_frame(
        &self,
        data: &mut Data,
        q: &[f64],
        wrench: &Wrench,
        from: FrameId,
        to: FrameId,
    ) -> Result<Wrench> {
        Ok(self.relative_pose(data, q, from, to)?.act_wrench(wrench))
    }

    /// A twist of a body given at frame `from` (its origin, its axes) as the
    /// same motion at the origin of `to`, in `to`'s axes: `w_to = R w`,
    /// `v_to = R v + p x (R w)` (the adjoint). `from` and `to` are taken as
    /// points of the same rigid body for this change of reference.
    pub fn twist_to_frame(
        &self,
        data: &mut Data,
        q: &[f64],
        twist: &Twist,
        from: FrameId,
        to: FrameId,
    ) -> Result<Twist> {
        Ok(self.relative_pose(data, q, from, to)?.act_twist(twist))
    }
}
