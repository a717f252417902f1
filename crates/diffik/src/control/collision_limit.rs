//! Collision avoidance as hard rows of the QP controller, in the
//! velocity-damper form (Faverjon and Tournassoud; the form of Haviland and
//! Corke's NEO): for every pair closer than the influence distance `d_i`,
//!
//! ```text
//! d_dot = J_d q_dot >= -xi (d - d_s) / (d_i - d_s)
//! ```
//!
//! so the distance may shrink at most at a rate that vanishes at the
//! safety distance `d_s`. In steps of `dt` the distance then contracts by at
//! most the factor `1 - xi dt / (d_i - d_s)` per step toward `d_s` (to first
//! order), so it cannot cross `d_s` while `xi dt <= d_i - d_s`, which is
//! checked.

use nalgebra::{DMatrix, DVector};

use crate::collision::{CollisionData, CollisionModel};
use crate::error::{readable, Error, Result};
use crate::{Data, Model};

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
#[derive(Debug, Clone)]
pub(crate) struct CollisionRows {
    pub limit: CollisionLimit,
    cdata: CollisionData,
    /// `P x n` rows `-J_d` and right-hand sides (zero rows, `1` for pairs out of range).
    pub c: DMatrix<f64>,
    pub d: DVector<f64>,
}

impl CollisionRows {
    pub fn new(model: &Model, limit: CollisionLimit) -> Result<Self> {
        limit.check(model)?;
        let pairs = limit.collision.pairs().len();
        Ok(Self {
            cdata: limit.collision.data(model),
            c: DMatrix::zeros(pairs, model.nv()),
            d: DVector::from_element(pairs, 1.0),
            limit,
        })
    }

    /// Fills the rows at the joint poses in `data`.
    pub fn fill(&mut self, model: &Model, data: &Data, dt: f64) -> Result<()> {
        self.limit.check_dt(dt)?;
        let CollisionLimit { collision, influence, safety, gain } = &self.limit;
        collision.compute(model, data, &mut self.cdata, *influence)?;
        collision.compute_jacobians(model, data, &mut self.cdata, *influence)?;
        for (p, r) in self.cdata.results().iter().enumerate() {
            let row = self.cdata.jacobian_row(p).filter(|_| r.computed && r.distance < *influence);
            match row {
                Some(j) => {
                    for (c, v) in j.iter().enumerate() {
                        self.c[(p, c)] = -v;
                    }
                    self.d[p] = gain * (r.distance - safety) / (influence - safety);
                }
                None => {
                    self.c.row_mut(p).fill(0.0);
                    self.d[p] = 1.0;
                }
            }
        }
        Ok(())
    }

    /// Distances of the last [`fill`](Self::fill) (pairs out of range report a lower bound).
    pub fn min_distance(&self) -> f64 {
        self.cdata.min_distance()
    }
}
