//! The map from a commanded task velocity `v` to joint rates, `q_dot = J# v`:
//! which generalised inverse `J#` a controller uses, on the allocation-free
//! [`LinalgWorkspace`] of [`crate::linalg`] (no second copy of its kernels).

use nalgebra::{DMatrix, DVector};

use crate::error::{check_finite, readable, Error, Result};
use crate::linalg::{LinalgWorkspace, DEFAULT_RCOND, DEFAULT_SDLS_GAMMA_MAX};

/// Default damping `lambda` of [`Inverse::Dls`] (units of `J`: m/rad for
/// the position rows): near a singularity a joint rate is at most
/// `|v| / (2 lambda)`, and far from one the task error it leaves is
/// `(lambda / sigma)^2` relative.
pub const DEFAULT_DAMPING: f64 = 0.05;
/// Default `sigma_min` below which [`Inverse::Adaptive`] starts to damp.
pub const DEFAULT_THRESHOLD: f64 = 0.05;
/// Largest damping (and adaptive threshold) accepted: a million times a
/// Jacobian entry of a metre-sized arm. Far below it the rates are already
/// nil (`|v| / lambda`); far above, `lambda^2` overflows.
pub const MAX_DAMPING: f64 = 1e6;

/// A generalised inverse `J#` for `q_dot = J# v`.
#[derive(Debug, Clone, PartialEq)]
pub enum Inverse {
    /// Moore-Penrose `J^+` by the SVD, singular values below `rcond *
    /// sigma_max` cut: exact away from singularities, unbounded rates near one.
    Pinv {
        /// Relative cutoff.
        rcond: f64,
    },
    /// Damped least squares `J^T (J J^T + lambda^2 I)^-1`.
    Dls {
        /// `lambda >= 0`.
        damping: f64,
    },
    /// Damping that is zero while `sigma_min >= threshold` and grows to
    /// `lambda_max` at a singularity (see [`crate::linalg::adaptive_damping`]).
    Adaptive {
        /// `sigma_min` where damping starts (> 0).
        threshold: f64,
        /// Damping at `sigma_min = 0`.
        lambda_max: f64,
    },
    /// Selectively damped least squares (Buss & Kim) applied to the step
    /// `v dt`: no joint moves more than `gamma_max` (rad) in one step.
    Selective {
        /// Largest joint step per control period (rad or m).
        gamma_max: f64,
    },
    /// The weighted pseudo-inverse with joint weights `w_q` (n, each > 0):
    /// joints with a larger weight move less.
    Weighted {
        /// One weight per joint.
        joint_weights: Vec<f64>,
    },
}

impl Default for Inverse {
    fn default() -> Self {
        Self::Dls { damping: DEFAULT_DAMPING }
    }
}

impl Inverse {
    /// The names [`Inverse::from_name`] takes.
    pub const NAMES: [&'static str; 5] = ["pinv", "dls", "adaptive", "selective", "weighted"];

    /// The inverse called `name` with its parameters: `damping` (dls;
    /// [`DEFAULT_DAMPING`] when `None`; the largest damping for adaptive),
    /// `threshold` (adaptive), `gamma_max` (selective), `joint_weights`
    /// (weighted, `n` entries), `rcond` (pinv).
    pub fn from_name(
        name: &str,
        damping: Option<f64>,
        threshold: Option<f64>,
        joint_weights: Option<Vec<f64>>,
        nv: usize,
    ) -> Result<Self> {
        let inverse = match name.to_ascii_lowercase().as_str() {
            "pinv" | "pseudo_inverse" => Self::Pinv { rcond: DEFAULT_RCOND },
            "dls" | "damped" => Self::Dls { damping: damping.unwrap_or(DEFAULT_DAMPING) },
            "adaptive" | "dls_adaptive" => Self::Adaptive {
                threshold: threshold.unwrap_or(DEFAULT_THRESHOLD),
                lambda_max: damping.unwrap_or(DEFAULT_DAMPING),
            },
            "selective" | "sdls" => Self::Selective { gamma_max: DEFAULT_SDLS_GAMMA_MAX },
            "weighted" | "weighted_pinv" => Self::Weighted { joint_weights: joint_weights.unwrap_or(vec![1.0; nv]) },
            _ => {
                return Err(Error::UnknownName {
                    kind: "inverse",
                    name: name.to_string(),
                    available: Self::NAMES.iter().map(|s| s.to_string()).collect(),
                })
            }
        };
        inverse.check(nv)?;
        Ok(inverse)
    }

    /// Short name, one of [`Inverse::NAMES`].
    pub fn name(&self) -> &'static str {
        match self {
            Self::Pinv { .. } => "pinv",
            Self::Dls { .. } => "dls",
            Self::Adaptive { .. } => "adaptive",
            Self::Selective { .. } => "selective",
            Self::Weighted { .. } => "weighted",
        }
    }

    /// Checks the parameters for a robot with `nv` joints.
    pub fn check(&self, nv: usize) -> Result<()> {
        let positive = |name: &str, x: f64, zero_ok: bool| {
            if !x.is_finite() || x < 0.0 || (!zero_ok && x == 0.0) {
                let bound = if zero_ok { ">= 0" } else { "> 0" };
                return Err(Error::invalid(name, format!("must be finite and {bound}, got {}", readable(x))));
            }
            Ok(())
        };
        let bounded = |name: &str, x: f64, zero_ok: bool| {
            positive(name, x, zero_ok)?;
            if x > MAX_DAMPING {
                return Err(Error::invalid(
                    name,
                    format!(
                        "must be at most {} (units of J: m/rad for the position rows), got {}",
                        readable(MAX_DAMPING),
                        readable(x)
                    ),
                ));
            }
            Ok(())
        };
        match self {
            Self::Pinv { rcond } => positive("rcond", *rcond, true),
            Self::Dls { damping } => bounded("damping", *damping, true),
            Self::Adaptive { threshold, lambda_max } => {
                bounded("threshold", *threshold, false)?;
                bounded("damping", *lambda_max, true)
            }
            Self::Selective { gamma_max } => positive("gamma_max", *gamma_max, false),
            Self::Weighted { joint_weights } => {
                if joint_weights.len() != nv {
                    return Err(Error::SizeMismatch {
                        what: "joint weights (one per joint)".into(),
                        expected: nv,
                        got: joint_weights.len(),
                    });
                }
                check_finite("joint weights", joint_weights)?;
                match joint_weights.iter().find(|w| **w <= 0.0) {
                    Some(w) => Err(Error::invalid("joint weights", format!("each must be > 0, got {}", readable(*w)))),
                    None => Ok(()),
                }
            }
        }
    }

    /// `q_dot = J# v` for the `m x n` task Jacobian `j`; returns the damping
    /// used (0 for the undamped inverses). `dt > 0` is the control period
    /// (the selective inverse bounds the step `q_dot dt`).
    pub(crate) fn apply(
        &self,
        ws: &mut LinalgWorkspace,
        j: &DMatrix<f64>,
        v: &mut DVector<f64>,
        dt: f64,
        ones: &[f64],
        q_dot: &mut DVector<f64>,
    ) -> Result<f64> {
        match self {
            Self::Pinv { rcond } => ws.solve_pinv(j, &*v, *rcond, q_dot).map(|_| 0.0),
            Self::Dls { damping } => ws.solve_dls(j, &*v, *damping, q_dot).map(|_| *damping),
            Self::Adaptive { threshold, lambda_max } => ws.solve_dls_adaptive(j, &*v, *threshold, *lambda_max, q_dot),
            Self::Selective { gamma_max } => {
                // the step v dt, scaled in place and back
                *v *= dt;
                let solved = ws.solve_sdls(j, &*v, *gamma_max, q_dot);
                *v /= dt;
                solved?;
                *q_dot /= dt;
                Ok(0.0)
            }
            Self::Weighted { joint_weights } => {
                ws.solve_weighted(j, &*v, joint_weights, &ones[..j.nrows()], DEFAULT_RCOND, q_dot).map(|_| 0.0)
            }
        }
    }
}
