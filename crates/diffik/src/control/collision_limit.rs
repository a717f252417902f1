//! Collision avoidance as hard rows of the QP controller, in the
//! velocity-damper form (Faverjon and Tournassoud; the form of Haviland and
//! Corke's NEO): for every pair closer than the influence distance `d_i`,
//!
//! ```text
//! d_dot = J_d q_dot >= -xi (d - d_s) / (d_i - d_s)
//! ```
//!
//! so the distance may shrink at most at a rate that vanishes at the
//! safety distance `d_s`. In steps of `dt` the linearised distance then
//! contracts by at most the factor `1 - xi dt / (d_i - d_s)` per step toward
//! `d_s`, so it cannot cross `d_s` while `xi dt <= d_i - d_s`, which is
//! checked.
//!
//! The damper is first order: the true distance at `q + dt q_dot` differs
//! from `d + dt J_d q_dot` by the curvature of the distance along the step.
//! [`CollisionRows::correct`] measures that difference at the new
//! configuration and tightens the rows that promised too much, so that the
//! QP's answer keeps the damper's promise on the true distance,
//!
//! ```text
//! d(q + dt q_dot) >= d - dt xi (d - d_s) / (d_i - d_s) - PROMISE_TOLERANCE
//! ```
//!
//! (`>= d_s - PROMISE_TOLERANCE` from `d >= d_s`; a pair inside `d_s`
//! moves out at the damper's rate) for every pair within the influence
//! distance at `q`.

use nalgebra::{DMatrix, DVector};

use crate::collision::{CollisionData, CollisionModel};
use crate::error::{readable, Error, Result};
use crate::{Data, Model};

/// How far (m) the true distance at the next configuration may fall short
/// of the damper's promise after [`CollisionRows::correct`].
pub const PROMISE_TOLERANCE: f64 = 1e-7;

/// The collision limit of a [`QpController`](super::QpController).
#[derive(Debug, Clone)]
pub struct CollisionLimit {
    /// Geometries, pairs and obstacles (obstacle poses may be changed
    /// between steps through [`QpController::collision_mut`](super::QpController::collision_mut)).
    pub collision: CollisionModel,
    /// `d_i` (m): pairs farther apart are not constrained.
    pub influence: f64,
    /// `d_s` (m): the distance the damper keeps.
    pub safety: f64,
    /// `xi` (m/s): the largest approach speed, at `d = d_i`.
    pub gain: f64,
}

impl CollisionLimit {
    /// Checks `0 <= d_s < d_i` (finite) and `xi > 0`.
    pub fn check(&self, model: &Model) -> Result<()> {
        let finite = |x: f64| x.is_finite();
        if !(finite(self.safety) && finite(self.influence) && self.safety >= 0.0 && self.influence > self.safety) {
            return Err(Error::invalid(
                "influence",
                format!(
                    "need 0 <= safety < influence (m), got safety {} and influence {}",
                    readable(self.safety),
                    readable(self.influence)
                ),
            ));
        }
        if !(finite(self.gain) && self.gain > 0.0) {
            return Err(Error::invalid(
                "gain",
                format!("the damper gain must be > 0 (m/s), got {}", readable(self.gain)),
            ));
        }
        self.collision.check_model(model)
    }

    /// Checks the step condition `xi dt <= d_i - d_s`.
    pub(crate) fn check_dt(&self, dt: f64) -> Result<()> {
        if self.gain * dt > self.influence - self.safety {
            return Err(Error::invalid(
                "dt",
                format!(
                    "the collision damper needs gain * dt <= influence - safety ({} * {} > {}); lower the gain or dt",
                    readable(self.gain),
                    readable(dt),
                    readable(self.influence - self.safety)
                ),
            ));
        }
        Ok(())
    }
}

/// The limit with its query workspace and rows.
///
/// Only the pairs within the influence distance become rows; they are
/// packed into the smallest of a few preallocated matrices (1, 2, 4, ...
/// up to the number of pairs rows), the rest padded with `0 <= 1`, so the
/// QP pays for the close pairs only and nothing is allocated per step.
#[derive(Debug, Clone)]
pub(crate) struct CollisionRows {
    pub limit: CollisionLimit,
    cdata: CollisionData,
    /// Row buffers of sizes 0, 1, 2, 4, ... and their right-hand sides.
    buffers: Vec<(DMatrix<f64>, DVector<f64>)>,
    /// Which buffer holds this step's rows.
    current: usize,
    /// The pair of each packed row.
    pair_of_row: Vec<usize>,
    /// Per packed row: the distance at `q` and the right-hand side as filled.
    distance: Vec<f64>,
    rhs: Vec<f64>,
    /// The next configuration's query, for [`CollisionRows::correct`].
    probe_data: Data,
    probe: CollisionData,
    /// `q + dt x` (nq) and `dt x` (nv).
    q_next: Vec<f64>,
    step: Vec<f64>,
    /// Per pair, the distance at the start of an MPC step (empty: none).
    start: Vec<f64>,
}

impl CollisionRows {
    pub fn new(model: &Model, limit: CollisionLimit) -> Result<Self> {
        limit.check(model)?;
        let pairs = limit.collision.pairs().len();
        let mut sizes = vec![0];
        let mut k = 1;
        while k < pairs {
            sizes.push(k);
            k *= 2;
        }
        if pairs > 0 {
            sizes.push(pairs);
        }
        let buffers = sizes.iter().map(|&m| (DMatrix::zeros(m, model.nv()), DVector::from_element(m, 1.0))).collect();
        Ok(Self {
            cdata: limit.collision.data(model),
            buffers,
            current: 0,
            pair_of_row: Vec::with_capacity(pairs),
            distance: Vec::with_capacity(pairs),
            rhs: Vec::with_capacity(pairs),
            probe_data: model.data(),
            probe: limit.collision.data(model),
            q_next: vec![0.0; model.nq()],
            step: vec![0.0; model.nv()],
            start: Vec::with_capacity(pairs),
            limit,
        })
    }

    /// The most rows a step can have (the number of pairs).
    pub fn max_rows(&self) -> usize {
        self.buffers.last().map_or(0, |b| b.0.nrows())
    }

    /// This step's rows `C q_dot <= d`.
    pub fn rows(&self) -> (&DMatrix<f64>, &[f64]) {
        let (c, d) = &self.buffers[self.current];
        (c, d.as_slice())
    }

    /// The collision pair behind packed row `row`.
    pub fn pair(&self, row: usize) -> usize {
        self.pair_of_row.get(row).copied().unwrap_or(row)
    }

    /// Fills the rows at the joint poses in `data`.
    pub fn fill(&mut self, model: &Model, data: &Data, dt: f64) -> Result<()> {
        self.limit.check_dt(dt)?;
        let (influence, safety, gain) = (self.limit.influence, self.limit.safety, self.limit.gain);
        self.fill_with(model, data, |_, d| gain * (d - safety) / (influence - safety))
    }

    /// Fills position-level rows at the joint poses in `data`: `-J_d dq <=
    /// d - d_s`, the linearised `d + J_d dq >= d_s` of a step `dq` from
    /// there (the MPC's form), for the configuration `time` (s) ahead. A
    /// pair that was inside `d_s` at the start ([`set_start`](Self::set_start))
    /// is asked for `min(d_s, d_start + xi time)` instead: out at the
    /// damper's largest speed, so that a start in collision can be left.
    pub fn fill_distance(&mut self, model: &Model, data: &Data, time: f64) -> Result<()> {
        let (safety, gain) = (self.limit.safety, self.limit.gain);
        let start = std::mem::take(&mut self.start);
        let out = self.fill_with(model, data, |p, d| {
            let from = start.get(p).copied().unwrap_or(f64::INFINITY);
            d - safety.min(from + gain * time)
        });
        self.start = start;
        out
    }

    /// The distance of every pair at `q` (m; beyond the influence distance,
    /// a lower bound), where [`fill_distance`](Self::fill_distance) measures
    /// the way out of a collision from.
    pub fn set_start(&mut self, model: &Model, q: &[f64]) -> Result<()> {
        model.forward_kinematics(&mut self.probe_data, q)?;
        self.limit.collision.compute(model, &self.probe_data, &mut self.probe, self.limit.influence)?;
        self.start.clear();
        self.start.extend(self.probe.results().iter().map(|r| r.distance));
        Ok(())
    }

    /// Whether a pair was inside the safety distance at the last
    /// [`set_start`](Self::set_start).
    pub fn starts_inside(&self) -> bool {
        self.start.iter().any(|d| *d < self.limit.safety)
    }

    /// The distance at the linearisation point of packed row `row` of the
    /// last fill (m).
    pub fn row_distance(&self, row: usize) -> f64 {
        self.distance.get(row).copied().unwrap_or(f64::INFINITY)
    }

    /// Rows of the last fill that belong to a pair (the rest is padding).
    pub fn count(&self) -> usize {
        self.pair_of_row.len()
    }

    fn fill_with(&mut self, model: &Model, data: &Data, rhs: impl Fn(usize, f64) -> f64) -> Result<()> {
        let CollisionLimit { collision, influence, .. } = &self.limit;
        collision.compute(model, data, &mut self.cdata, *influence)?;
        collision.compute_jacobians(model, data, &mut self.cdata, *influence)?;
        self.pair_of_row.clear();
        self.distance.clear();
        self.rhs.clear();
        for (p, r) in self.cdata.results().iter().enumerate() {
            if r.computed && r.distance < *influence {
                self.pair_of_row.push(p);
                self.distance.push(r.distance);
                self.rhs.push(rhs(p, r.distance));
            }
        }
        let rows = self.pair_of_row.len();
        self.current = self.buffers.iter().position(|b| b.0.nrows() >= rows).unwrap_or(self.buffers.len() - 1);
        let (c, d) = &mut self.buffers[self.current];
        for i in 0..c.nrows() {
            match self.pair_of_row.get(i).and_then(|&p| Some((p, self.cdata.jacobian_row(p)?))) {
                Some((_, j)) => {
                    for (k, v) in j.iter().enumerate() {
                        c[(i, k)] = -v;
                    }
                    d[i] = self.rhs[i];
                }
                None => {
                    c.row_mut(i).fill(0.0);
                    d[i] = 1.0;
                }
            }
        }
        Ok(())
    }

    /// After a solve `x` of the rows of [`fill`](Self::fill) at `q`: the true
    /// distance of every row's pair at `q + dt x` against the damper's
    /// promise `d - dt rhs`. Each row short of it by more than a tenth of
    /// [`PROMISE_TOLERANCE`] is tightened by the shortfall and half the
    /// tolerance (over `dt`); returns whether any was, so that the caller solves
    /// again. The shortfall is the linearisation error along the step,
    /// locally constant, so a few rounds settle it.
    pub fn correct(&mut self, model: &Model, q: &[f64], x: &[f64], dt: f64) -> Result<bool> {
        if self.pair_of_row.is_empty() {
            return Ok(false);
        }
        self.probe_at(model, q, x, dt)?;
        let (_, d) = &mut self.buffers[self.current];
        let mut tightened = false;
        for (i, &p) in self.pair_of_row.iter().enumerate() {
            let promise = self.distance[i] - dt * self.rhs[i];
            let shortfall = promise - self.probe.results()[p].distance;
            if shortfall > 0.1 * PROMISE_TOLERANCE {
                d[i] -= (shortfall + 0.5 * PROMISE_TOLERANCE) / dt;
                tightened = true;
            }
        }
        Ok(tightened)
    }

    /// How far (m) the true distance at `q + dt x` falls short of the
    /// damper's promise, at worst over the rows of the last fill (`<= 0`:
    /// kept). For a step whose rows the corrections could not settle.
    pub fn shortfall(&mut self, model: &Model, q: &[f64], x: &[f64], dt: f64) -> Result<f64> {
        if self.pair_of_row.is_empty() {
            return Ok(f64::NEG_INFINITY);
        }
        self.probe_at(model, q, x, dt)?;
        let mut worst = f64::NEG_INFINITY;
        for (i, &p) in self.pair_of_row.iter().enumerate() {
            let promise = self.distance[i] - dt * self.rhs[i];
            worst = worst.max(promise - self.probe.results()[p].distance);
        }
        Ok(worst)
    }

    /// The distances at `q + dt x` (`Model::integrate` on a model that is
    /// not a serial layout) into the probe.
    fn probe_at(&mut self, model: &Model, q: &[f64], x: &[f64], dt: f64) -> Result<()> {
        if model.has_one_value_joints() {
            for ((next, q), x) in self.q_next.iter_mut().zip(q).zip(x) {
                *next = q + dt * x;
            }
        } else {
            // any layout: q (nq) moved by the rates x (nv) through the model's integration
            for (s, x) in self.step.iter_mut().zip(x) {
                *s = dt * x;
            }
            model.integrate_into(q, &self.step, &mut self.q_next)?;
        }
        model.forward_kinematics(&mut self.probe_data, &self.q_next)?;
        let CollisionLimit { collision, influence, .. } = &self.limit;
        collision.compute(model, &self.probe_data, &mut self.probe, *influence)
    }

    /// Distances of the last [`fill`](Self::fill) (pairs out of range report a lower bound).
    pub fn min_distance(&self) -> f64 {
        self.cdata.min_distance()
    }
}
