//! [`felt_singularity`]: how a singularity is felt nearby — the joint-rate
//! norm a unit tip velocity needs, against the distance to the singular pose.

use nalgebra::DVector;

use super::{AnalysisOptions, Analyzer, Task};
use crate::error::{Error, Result};
use crate::linalg::DEFAULT_RCOND;
use crate::Model;

/// Options of [`felt_singularity`].
#[derive(Debug, Clone, PartialEq)]
pub struct FeltOptions {
    /// The joint moved away from the singular pose (0-based).
    pub joint: usize,
    /// Offsets of that joint from its singular value (rad or m); default 41
    /// values spaced logarithmically from 1e-4 to 1.
    pub distances: Vec<f64>,
    /// Damping `lambda` of the DLS comparison (default 0.05, J's units).
    pub damping: f64,
    /// Which rows of the Jacobian (default the full `[v; w]`).
    pub task: Task,
}

impl FeltOptions {
    /// Options moving `joint`, with the default distances, damping and task.
    pub fn new(joint: usize) -> Self {
        let distances = (0..41).map(|i| 10f64.powf(-4.0 + 0.1 * i as f64)).collect();
        Self { joint, distances, damping: 0.05, task: Task::Full }
    }
}

/// The curves of [`felt_singularity`], one entry per distance.
#[derive(Debug, Clone, PartialEq)]
pub struct FeltSingularity {
    /// Offset of the joint from its singular value (rad or m).
    pub distance: Vec<f64>,
    /// Smallest singular value of the task Jacobian there (the generic-rank-th).
    pub sigma_min: Vec<f64>,
    /// `|J^+ u|`: the joint-rate norm (rad/s) the pseudo-inverse gives for a
    /// unit tip velocity along the direction `u` lost at the singular pose;
    /// grows like `1 / distance`, infinite at the singularity itself.
    pub pinv_rate: Vec<f64>,
    /// `|J_dls u|` with `J_dls = J^T (J J^T + lambda^2 I)^-1`: bounded by
    /// `1 / (2 lambda)`.
    pub dls_rate: Vec<f64>,
    /// `1 / sigma_min`: the worst joint-rate norm of a unit tip velocity in
    /// any direction (pseudo-inverse); infinite where sigma_min = 0.
    pub worst_rate: Vec<f64>,
    /// The lost direction `u` at the singular pose (task rows analysed).
    pub direction: DVector<f64>,
    /// `1 / (2 lambda)`, the DLS bound.
    pub dls_bound: f64,
}

/// How the singular pose `q_singular` is felt nearby: for each offset `d`
/// of `options.joint`, the joint-rate norm that a unit tip velocity along
/// the direction lost at `q_singular` needs through the pseudo-inverse
/// (about `1 / d`) and through damped least squares (bounded), and the
/// worst-direction rate `1 / sigma_min`. `q_singular` need not be exactly
/// singular: the direction used is its weakest one; but it must be near a
/// singularity (`sigma_min <= 1e-2 sigma_max`, the `near` threshold of the
/// reports), else the curves would describe nothing and it is an error.
pub fn felt_singularity(model: &Model, q_singular: &[f64], options: &FeltOptions) -> Result<FeltSingularity> {
    model.check_configuration(q_singular)?;
    model.require_one_value_joints("felt_singularity")?;
    if options.joint >= model.nq() {
        return Err(Error::invalid(
            "joint",
            format!("expected a joint index in 0..{} for {}, got {}", model.nq(), model.name(), options.joint),
        ));
    }
    let lambda = options.damping;
    if !(lambda.is_finite() && lambda > 0.0) {
        return Err(Error::invalid("damping", format!("expected a finite damping factor > 0, got {lambda}")));
    }
    if let Some(d) = options.distances.iter().find(|d| !d.is_finite()) {
        return Err(Error::NonFinite { what: "distances".into(), index: 0, value: *d });
    }
    let mut analyzer = Analyzer::new(model, options.task, AnalysisOptions::default())?;
    let mut data = model.data();
    let (sigma0, smax0, u0, _) = analyzer.weakest(model, &mut data, q_singular)?;
    let near = AnalysisOptions::default().near;
    if sigma0 > near * smax0 {
        return Err(Error::invalid(
            "q_singular",
            format!(
                "it is not near a singularity of this task: sigma_min / sigma_max = {:.3} there, above the {near} \
                 of a near-singular pose; start from a singular q (find_singularities, or analyze(...).singular)",
                sigma0 / smax0
            ),
        ));
    }
    let g = analyzer.generic_rank().max(1);
    let count = options.distances.len();
    let mut out = FeltSingularity {
        distance: options.distances.clone(),
        sigma_min: Vec::with_capacity(count),
        pinv_rate: Vec::with_capacity(count),
        dls_rate: Vec::with_capacity(count),
        worst_rate: Vec::with_capacity(count),
        direction: u0.clone(),
        dls_bound: 1.0 / (2.0 * lambda),
    };
    let mut q = q_singular.to_vec();
    for &d in &options.distances {
        if let (Some(slot), Some(&base)) = (q.get_mut(options.joint), q_singular.get(options.joint)) {
            *slot = base + d;
        }
        analyzer.decompose(model, &mut data, &q)?;
        let s = analyzer.ws.singular_values();
        let u = analyzer.ws.left_singular_vectors();
        let smax = s.iter().copied().fold(0.0, f64::max);
        let smin = s.get(g - 1).copied().unwrap_or(0.0);
        let (mut pinv2, mut dls2) = (0.0_f64, 0.0_f64);
        for i in 0..s.len() {
            let c = u.column(i).dot(&u0);
            let sig = s[i];
            if sig > DEFAULT_RCOND * smax {
                pinv2 += (c / sig).powi(2);
            }
            dls2 += (c * sig / (sig * sig + lambda * lambda)).powi(2);
        }
        if smin <= DEFAULT_RCOND * smax {
            // the lost direction itself is not invertible: pinv drops it
            pinv2 = f64::INFINITY;
        }
        out.sigma_min.push(smin);
        out.pinv_rate.push(pinv2.sqrt());
        out.dls_rate.push(dls2.sqrt());
        out.worst_rate.push(if smin > 0.0 { 1.0 / smin } else { f64::INFINITY });
    }
    Ok(out)
}
