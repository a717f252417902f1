//! Collision-free IK: distance constraints inside the iteration.
//!
//! With [`IkOptions::collision`](super::IkOptions::collision) set, a solve
//! succeeds only at a configuration within the tolerances whose pairs (self
//! pairs and robot-obstacle pairs alike) are all at least `min_distance`
//! apart, as measured by [`CollisionModel::compute`] there.
//!
//! An IK solution need not be reached without collision on the way, and
//! most solutions are clear, so each attempt first runs as without a
//! collision model and measures the pairs where it converges. A clear pose
//! is a success. A pose in collision turns the constraints on for the rest
//! of the attempt: every evaluation then measures the pairs, and every joint
//! step is held to their linearised distances,
//!
//! ```text
//! d_i(q + dq) ~ d_i(q) + J_d,i dq >= d_min + margin     for each pair with d_i < d_min + influence
//! ```
//!
//! (`J_d,i` the distance Jacobian, [`CollisionModel::compute_jacobians`]).
//! When the method's own step keeps every such row, it is taken as it is;
//! otherwise the step becomes the small QP
//!
//! ```text
//! minimise    1/2 |J dq - e|^2 + lambda/2 |dq|^2
//! subject to  max(q_lower - q, -r) <= dq <= min(q_upper - q, r),   -J_d dq <= d - d_min - margin
//! ```
//!
//! (the Levenberg-Marquardt step with the rows added; `lambda` at least
//! [`MIN_QP_DAMPING`] so that the QP is strictly convex; `r` the trust
//! radius of [`TRUST_RADIUS`]), solved by the dense active-set solver, or by
//! its elastic mode (the least-violating step) when the rows cannot all be
//! met within the box. The `margin` ([`COLLISION_MARGIN`]) absorbs the
//! curvature the linearisation misses.
//!
//! A constrained step is accepted when it lowers the largest violation
//! `max(0, d_min - min_i d_i)`, or keeps it and lowers the error energy (a
//! filter: out of collision first, then to the target). The attempt thus
//! slides along the obstacles towards the target; one held in a local
//! minimum of the error on the constraint stalls, and the search restarts.
//! When no attempt succeeds and the pose nearest the target found has a
//! pair within [`BLOCKED_BAND`] of `min_distance` (or in collision), the
//! result has the status [`IkStatus::Collision`](super::IkStatus::Collision).

use std::sync::Arc;

use nalgebra::{DMatrix, DVector, Matrix6xX, Vector6};

use super::limits::Bound;
use crate::collision::{CollisionData, CollisionModel};
use crate::dense::qp::{QpProblem, QpStatus, QpWorkspace};
use crate::error::{readable, Error, Result};
use crate::{Data, Model};

/// The rows aim this far (m) beyond `min_distance`, so that the curvature
/// the linearisation misses does not end a step inside it.
pub const COLLISION_MARGIN: f64 = 1e-4;

/// A failed solve whose configuration nearest the target has a pair closer
/// than `min_distance` plus this (m) ends with the status
/// [`IkStatus::Collision`](super::IkStatus::Collision): a collision, or a
/// collision constraint holding it, stood in the way.
pub const BLOCKED_BAND: f64 = 1e-3;

/// Default of [`IkCollision::influence`] (m).
pub const DEFAULT_INFLUENCE: f64 = 0.05;

/// Smallest damping of the constrained step's QP, relative to the largest
/// diagonal entry of `J^T J` (and absolute below 1): `J^T J` alone is
/// singular on a redundant arm.
pub const MIN_QP_DAMPING: f64 = 1e-6;

/// The constrained step's trust region (infinity norm, rad or m): its
/// radius at the start of the constrained part of an attempt, its largest,
/// and its smallest before the attempt stalls. It halves after a rejected
/// step and doubles after an accepted one: a pose converged in collision
/// has no error energy left to scale Levenberg-Marquardt's damping, so the
/// length of the step out of collision is held by this instead.
pub const TRUST_RADIUS: (f64, f64, f64) = (0.2, 0.5, 1e-6);

/// Penalty of the elastic fallback's slacks, relative to the QP's curvature.
const ELASTIC_PENALTY: f64 = 1e6;

/// The collision part of [`IkOptions`](super::IkOptions).
#[derive(Debug, Clone)]
pub struct IkCollision {
    /// Geometry, pairs and obstacles, shared (cheap to clone the options).
    /// The obstacles are where they were when this was made.
    pub model: Arc<CollisionModel>,
    /// Every returned success has all pair distances at least this (m, >= 0).
    pub min_distance: f64,
    /// Pairs closer than `min_distance + influence` (m, > 0) constrain the step.
    pub influence: f64,
}

impl PartialEq for IkCollision {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.model, &other.model)
            && self.min_distance == other.min_distance
            && self.influence == other.influence
    }
}

impl IkCollision {
    /// `collision` with `min_distance` and the default influence.
    pub fn new(collision: CollisionModel, min_distance: f64) -> Self {
        Self { model: Arc::new(collision), min_distance, influence: DEFAULT_INFLUENCE }
    }

    /// Checks the distances and that the collision model was made for `model`.
    pub fn check(&self, model: &Model) -> Result<()> {
        self.check_distances()?;
        self.model.check_model(model)
    }

    /// Checks `min_distance >= 0` and `influence > 0`, both finite.
    pub fn check_distances(&self) -> Result<()> {
        if !(self.min_distance.is_finite() && self.min_distance >= 0.0) {
            return Err(Error::invalid(
                "min_distance",
                format!("got {}; must be a finite distance >= 0 (m)", readable(self.min_distance)),
            ));
        }
        if !(self.influence.is_finite() && self.influence > 0.0) {
            return Err(Error::invalid(
                "collision influence",
                format!("got {}; must be a finite distance > 0 (m)", readable(self.influence)),
            ));
        }
        Ok(())
    }

    /// The clearance `min_i d_i - d_min` of the query in `cdata` (pairs
    /// beyond the query's reach count with a lower bound past it).
    fn clearance(&self, cdata: &CollisionData) -> f64 {
        cdata.min_distance() - self.min_distance
    }
}

/// The per-workspace state of collision-free IK: the queries at the current
/// and the trial configuration, the rows at the current one and the QP.
pub(crate) struct CollisionState {
    cdata: CollisionData,
    cdata_new: CollisionData,
    /// `-J_d` rows (`pairs x n`, the first `rows` used) and their right-hand sides.
    c: DMatrix<f64>,
    d: Vec<f64>,
    rows: usize,
    /// The QP's workspace, made at the first constrained step (most solves
    /// never take one).
    qp: Option<QpWorkspace>,
    h: DMatrix<f64>,
    g: DVector<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    x: DVector<f64>,
    /// The QP's rows, in the smallest of these (1, 2, 4, ... rows) that
    /// holds them, padded with `0 <= 1`: nothing is allocated per step.
    packed: Vec<(DMatrix<f64>, Vec<f64>)>,
    pairs: usize,
    /// The trust region's radius ([`TRUST_RADIUS`]).
    radius: f64,
}

impl CollisionState {
    pub fn new(model: &Model, collision: &IkCollision) -> Self {
        let n = model.nv();
        let pairs = collision.model.pairs().len();
        Self {
            cdata: collision.model.data(model),
            cdata_new: collision.model.data(model),
            c: DMatrix::zeros(pairs, n),
            d: vec![0.0; pairs],
            rows: 0,
            qp: None,
            h: DMatrix::zeros(n, n),
            g: DVector::zeros(n),
            lower: vec![0.0; n],
            upper: vec![0.0; n],
            x: DVector::zeros(n),
            packed: Vec::new(),
            pairs,
            radius: TRUST_RADIUS.0,
        }
    }

    /// Sized for `collision` on `model`.
    pub fn fits(&self, model: &Model, collision: &IkCollision) -> bool {
        self.pairs == collision.model.pairs().len() && self.g.len() == model.nv()
    }

    /// Measures the pairs at the poses in `data` (into the trial query when
    /// `trial`); returns the clearance. A query that fails counts as a
    /// collision of infinite depth (it cannot with a checked model).
    pub fn query(&mut self, collision: &IkCollision, model: &Model, data: &Data, trial: bool) -> f64 {
        let cdata = if trial { &mut self.cdata_new } else { &mut self.cdata };
        let reach = collision.min_distance + collision.influence;
        match collision.model.compute(model, data, cdata, reach) {
            Ok(()) => collision.clearance(cdata),
            Err(_) => f64::NEG_INFINITY,
        }
    }

    /// The trust region after a step that was `accepted` or not.
    pub fn adapt(&mut self, accepted: bool) {
        let (_, largest, smallest) = TRUST_RADIUS;
        self.radius = if accepted { (2.0 * self.radius).min(largest) } else { (0.5 * self.radius).max(smallest) };
    }

    /// The trial query becomes the current one.
    pub fn accept(&mut self) {
        std::mem::swap(&mut self.cdata, &mut self.cdata_new);
    }

    /// A new attempt: no rows, the initial trust radius.
    pub fn restart(&mut self) {
        self.rows = 0;
        self.radius = TRUST_RADIUS.0;
    }

    /// The rows at the current configuration, whose poses are in `data` and
    /// whose query is the current one.
    pub fn linearise(&mut self, collision: &IkCollision, model: &Model, data: &Data) {
        let reach = collision.min_distance + collision.influence;
        self.rows = 0;
        if collision.model.compute_jacobians(model, data, &mut self.cdata, reach).is_err() {
            return;
        }
        let aim = collision.min_distance + COLLISION_MARGIN;
        for (p, r) in self.cdata.results().iter().enumerate() {
            let Some(jac) = self.cdata.jacobian_row(p) else { continue };
            if !(r.computed && r.distance < reach) {
                continue;
            }
            for (k, v) in jac.iter().enumerate() {
                self.c[(self.rows, k)] = -v;
            }
            self.d[self.rows] = r.distance - aim;
            self.rows += 1;
        }
    }

    /// Holds the step `dq` from `q` to the rows: kept when it satisfies
    /// them, else replaced by the constrained step (see the module
    /// documentation) for the scaled Jacobian `jac` and error `e`, damping
    /// `lambda`, and `max_step` (infinity norm; infinite for none).
    #[allow(clippy::too_many_arguments)]
    pub fn constrain(
        &mut self,
        jac: &Matrix6xX<f64>,
        e: &Vector6<f64>,
        lambda: f64,
        bounds: &[Bound],
        q: &[f64],
        max_step: f64,
        dq: &mut DVector<f64>,
    ) {
        let m = self.rows;
        let kept = (0..m).all(|i| (0..dq.len()).map(|k| self.c[(i, k)] * dq[k]).sum::<f64>() <= self.d[i]);
        if kept {
            return;
        }
        self.h.gemm_tr(1.0, jac, jac, 0.0);
        let scale = self.h.diagonal().max().max(1.0);
        let damping = lambda.max(MIN_QP_DAMPING * scale);
        for i in 0..self.h.nrows() {
            self.h[(i, i)] += damping;
        }
        self.g.gemv_tr(-1.0, jac, e, 0.0);
        for (k, b) in bounds.iter().enumerate() {
            let (lo, hi) =
                if b.blocks() { (b.lower - q[k], b.upper - q[k]) } else { (f64::NEG_INFINITY, f64::INFINITY) };
            let reach = max_step.min(self.radius);
            self.lower[k] = lo.max(-reach).min(0.0);
            self.upper[k] = hi.min(reach).max(0.0);
        }
        if self.qp.is_none() {
            let (n, pairs) = (dq.len(), self.pairs);
            self.packed = std::iter::successors(Some(1usize), |k| (*k < pairs).then_some(2 * k))
                .map(|k| (DMatrix::zeros(k, n), vec![1.0; k]))
                .collect();
            let max_rows = self.packed.last().map_or(1, |(c, _)| c.nrows());
            self.qp = Some(QpWorkspace::new(n, max_rows, 0));
        }
        let (Some((c, d)), Some(qp)) = (self.packed.iter_mut().find(|(c, _)| c.nrows() >= m), self.qp.as_mut()) else {
            return;
        };
        for (i, di) in d.iter_mut().enumerate() {
            if i < m {
                c.row_mut(i).copy_from(&self.c.row(i));
                *di = self.d[i];
            } else {
                c.row_mut(i).fill(0.0);
                *di = 1.0;
            }
        }
        let problem = QpProblem { h: &self.h, g: &self.g, lower: &self.lower, upper: &self.upper, c, d, e: None };
        let solved = match qp.solve(&problem, &mut self.x) {
            Ok(s) if s.status == QpStatus::Solved => true,
            _ => qp
                .solve_elastic(&problem, ELASTIC_PENALTY * scale, &mut self.x)
                .is_ok_and(|s| s.status != QpStatus::Infeasible),
        };
        if solved && self.x.iter().all(|v| v.is_finite()) {
            dq.copy_from(&self.x);
        } else {
            dq.fill(0.0);
        }
    }
}
