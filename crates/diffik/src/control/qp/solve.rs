//! The QP controller's solves: every priority level in turn, the fallbacks
//! of level 0 when its hard rows conflict, and the active set of the answer.

use nalgebra::{DMatrix, DVector};

use super::super::collision_limit::PROMISE_TOLERANCE;
use super::super::limits::Bounds;
use super::super::result::{ActiveConstraint, ConstraintKind, ControlStatus};
use super::fast::Direct;
use super::{QpController, ELASTIC_RHO, SHORTENINGS};
use crate::error::Result;
use crate::qp::{QpProblem, QpSolution, QpStatus};

/// How far a fixed frame's equalities may be off at an accepted answer,
/// relative to `|E| |v| + |f|` (the solver keeps them to `1e-12`).
pub(super) const FIXED_TOLERANCE: f64 = 1e-9;

impl QpController {
    /// For a step whose collision rows the corrections did not settle (a
    /// distance whose linearisation misleads, at an edge or a vertex of a
    /// box or a mesh): tries `x` and points toward the rates nearest zero
    /// within the bounds (a half, three quarters, ... of the way; all of it
    /// last), stops at the first whose true distances keep the damper's
    /// promise and else takes the one that falls least short. Returns
    /// whether the promise holds; the bounds hold all along the way (the
    /// box is convex).
    pub(super) fn shorten(&mut self, q: &[f64], dt: f64) -> Result<bool> {
        let b = if self.relaxed_in_use { &self.relaxed } else { &self.bounds };
        brake(&mut self.x_try, b);
        let Some(c) = self.collision.as_mut() else { return Ok(true) };
        // the answer itself, then points toward the rates nearest zero; the one that falls least short wins
        let mut best = (c.shortfall(&self.model, q, self.x.as_slice(), dt)?, 0.0);
        let mut s = 0.5;
        for k in 0..=SHORTENINGS {
            if best.0 <= PROMISE_TOLERANCE {
                break;
            }
            if k == SHORTENINGS {
                s = 1.0;
            }
            for j in 0..self.x.len() {
                self.q_next_rates[j] = self.x[j] + s * (self.x_try[j] - self.x[j]);
            }
            let short = c.shortfall(&self.model, q, &self.q_next_rates, dt)?;
            if short < best.0 {
                best = (short, s);
            }
            s = 0.5 * (1.0 + s);
        }
        let s = best.1;
        for j in 0..self.x.len() {
            self.x[j] += s * (self.x_try[j] - self.x[j]);
        }
        Ok(best.0 <= PROMISE_TOLERANCE)
    }

    /// Whether `x` undoes the last step: it points against the previous
    /// rates (cosine below -1/2) and differs from them by more than 0.5 rad/s
    /// (or m/s). A near-singular self-motion of the linearised problem does
    /// that, step after step, at the speed limits. Only when the caller
    /// follows the rates (this `q` is the last one moved on by them), so that
    /// calls at unrelated configurations are answered alike.
    pub(super) fn reverses(&self) -> bool {
        let (mut dot, mut xx, mut pp, mut diff) = (0.0, 0.0, 0.0, 0.0);
        for (x, p) in self.x.iter().zip(&self.prev) {
            dot += x * p;
            xx += x * x;
            pp += p * p;
            diff += (x - p) * (x - p);
        }
        self.following && dot < -0.5 * (xx * pp).sqrt() && diff > 0.25
    }

    /// The bounds the levels are solved within: the limits' own, or without
    /// the acceleration limits once those had to give way.
    fn active_bounds(&self) -> &Bounds {
        if self.relaxed_in_use {
            &self.relaxed
        } else {
            &self.bounds
        }
    }

    /// Every level in turn within the bounds and rows of this step; the
    /// answer in `x`, its active constraints in `accepted_active`.
    ///
    /// Level 0 falls back in this order when its rows conflict with the
    /// bounds: without the acceleration limits (position, speed and
    /// collision limits kept), then the elastic solve (position and speed
    /// limits kept, the collision rows broken least). An iteration limit
    /// keeps the last iterate when it meets every bound and row, else the
    /// elastic solve's, else the rates nearest zero within the bounds.
    pub(super) fn solve_levels(&mut self) -> Result<ControlStatus> {
        let mut status = ControlStatus::Ok;
        self.relaxed_in_use = false;
        self.rows_broken = false;
        self.verified = true;
        for k in 0..self.levels.len() {
            // the fixed frames' rows, then the levels above this one
            let e = (self.e[k].nrows() > 0).then(|| (&self.e[k], self.f[k].as_slice()));
            let (c, d) = match &self.collision {
                Some(rows) => rows.rows(),
                None if self.hard.inequalities() > 0 => self.hard.rows(),
                None => (&self.no_rows, &[][..]),
            };
            let b = if self.relaxed_in_use { &self.relaxed } else { &self.bounds };
            let level = &self.levels[k];
            let direct = self.direct.solve(&level.a, &level.b, &level.lin, &level.kinds, self.damping_now, e, b, c, d);
            let answered = match direct {
                // the minimiser under the equalities alone meets every bound and row: the QP's answer
                Direct::Solved => {
                    self.x_try.copy_from(&self.direct.x);
                    true
                }
                // else the QP over the free entries, when the solver answers it and the rows hold (without
                // equalities that is the full QP itself, below)
                Direct::Constrained if e.is_some() => {
                    self.reduced[k].solve(&self.direct.elimination(), b, c, d, &mut self.x_try)?
                        && keeps(&self.x_try, e, c, d)
                }
                Direct::Constrained | Direct::Failed => false,
            };
            let mut solution = if answered {
                QpSolution { status: QpStatus::Solved, iterations: 0, objective: 0.0, max_violation: 0.0 }
            } else {
                super::objective_into(level, self.damping_now, &mut self.h, &mut self.g);
                let problem = QpProblem { h: &self.h, g: &self.g, lower: &b.lower, upper: &b.upper, c, d, e };
                self.solver.solve(&problem, &mut self.x_try)?
            };
            if k > 0 {
                if solution.status != QpStatus::Solved {
                    // a lower level that cannot be solved keeps the higher levels' answer
                    break;
                }
            } else if solution.status == QpStatus::Infeasible && (!d.is_empty() || e.is_some()) {
                // the dampers or the fixed frames conflict with the bounds: first without the acceleration limits
                status = ControlStatus::Infeasible;
                if self.has_acceleration {
                    self.relaxed.compute(
                        &self.model,
                        &self.limits_without_acceleration,
                        &self.last_q,
                        &self.prev,
                        self.last_dt,
                    );
                    self.relaxed_in_use = true;
                    let b = &self.relaxed;
                    let problem = QpProblem { h: &self.h, g: &self.g, lower: &b.lower, upper: &b.upper, c, d, e };
                    solution = self.solver.solve(&problem, &mut self.x_try)?;
                }
                if solution.status != QpStatus::Solved && !d.is_empty() {
                    // then position and speed limits kept, the rows broken least
                    let b = if self.relaxed_in_use { &self.relaxed } else { &self.bounds };
                    let problem = QpProblem { h: &self.h, g: &self.g, lower: &b.lower, upper: &b.upper, c, d, e };
                    solution = self.solver.solve_elastic(&problem, ELASTIC_RHO, &mut self.x_try)?;
                    self.rows_broken = true;
                }
                if solution.status != QpStatus::Solved {
                    let b = if self.relaxed_in_use { &self.relaxed } else { &self.bounds };
                    brake(&mut self.x_try, b);
                }
            } else if solution.status != QpStatus::Solved {
                status = ControlStatus::IterationLimit;
                if !self.feasible(&self.x_try) {
                    let b = &self.bounds;
                    let problem = QpProblem { h: &self.h, g: &self.g, lower: &b.lower, upper: &b.upper, c, d, e };
                    let elastic = self.solver.solve_elastic(&problem, ELASTIC_RHO, &mut self.x_try)?;
                    self.rows_broken = true;
                    if elastic.status != QpStatus::Solved || !self.feasible(&self.x_try) {
                        brake(&mut self.x_try, &self.bounds);
                    }
                }
            }
            self.x.copy_from(&self.x_try);
            // the direct and reduced solves checked the fixed frames' rows (the first of every level's)
            self.verified &= answered;
            self.record_active();
            if k + 1 < self.levels.len() {
                // level k+1 keeps levels 0..=k: their rows and the values A q_dot they reached
                let (head, tail) = self.e.split_at_mut(k + 1);
                let (fh, ft) = self.f.split_at_mut(k + 1);
                let (prev_rows, next) = (head[k].nrows(), &mut tail[0]);
                next.rows_mut(0, prev_rows).copy_from(&head[k]);
                ft[0].rows_mut(0, prev_rows).copy_from(&fh[k]);
                let a = &self.levels[k].a;
                for r in 0..a.nrows() {
                    next.row_mut(prev_rows + r).copy_from(&a.row(r));
                    ft[0][prev_rows + r] = a.row(r).dot(&self.x.transpose());
                }
            }
        }
        if self.relaxed_in_use {
            // the joints whose acceleration limit gave way
            let b = &self.bounds;
            for j in 0..self.x.len() {
                if self.x[j] < b.lower[j] || self.x[j] > b.upper[j] {
                    let a = ActiveConstraint { kind: ConstraintKind::Acceleration, index: j };
                    if !self.accepted_active.contains(&a) {
                        self.accepted_active.push(a);
                    }
                }
            }
        }
        Ok(status)
    }

    /// Whether `x` meets this step's bounds, collision rows, hard rows and
    /// fixed frames.
    fn feasible(&self, x: &DVector<f64>) -> bool {
        let b = self.active_bounds();
        let in_box = x.iter().enumerate().all(|(j, v)| *v >= b.lower[j] && *v <= b.upper[j]);
        let meets = |(c, d): (&DMatrix<f64>, &[f64])| {
            (0..c.nrows()).all(|i| {
                let (excess, scale) = row_excess(c, d, x, i);
                excess <= crate::qp::FEASIBILITY_TOLERANCE * scale
            })
        };
        let rows = match &self.collision {
            Some(rows) => meets(rows.rows()),
            None => meets(self.hard.rows()),
        };
        in_box && rows && self.hard.fixed.residual(x) <= FIXED_TOLERANCE
    }

    /// For a step whose answer does not keep the fixed frames (their rows
    /// conflict with the joint limits): the rates of level 0's objective
    /// that keep them within the speed limits alone, or else zero. The
    /// fixed frames are listed active; the caller reports the step
    /// infeasible.
    pub(super) fn hold_fixed(&mut self) -> Result<()> {
        self.objective(0);
        self.speed_only.compute(&self.model, &self.speed_limits, &self.last_q, &self.prev, self.last_dt);
        let rows = self.hard.fixed.count();
        let (e, f) = (&self.hard.fixed.e, self.hard.fixed.f.as_slice());
        let b = &self.speed_only;
        let problem = QpProblem {
            h: &self.h,
            g: &self.g,
            lower: &b.lower,
            upper: &b.upper,
            c: &self.no_rows,
            d: &[],
            e: (rows > 0).then_some((e, f)),
        };
        let solution = self.solver.solve(&problem, &mut self.x_try)?;
        if solution.status == QpStatus::Solved && self.hard.fixed.residual(&self.x_try) <= FIXED_TOLERANCE {
            self.x.copy_from(&self.x_try);
        } else {
            // zero rates hold every fixed frame without drift feedback
            self.x.fill(0.0);
        }
        self.record_active();
        for k in 0..self.hard.fixed.frames.len() {
            self.accepted_active.push(ActiveConstraint { kind: ConstraintKind::FixedFrame, index: k });
        }
        Ok(())
    }

    /// The constraints active at the accepted answer of the last level solved.
    pub(super) fn record_active(&mut self) {
        self.accepted_active.clear();
        let b = if self.relaxed_in_use { &self.relaxed } else { &self.bounds };
        for j in 0..self.x.len() {
            let at_upper = self.x[j] >= b.upper[j];
            let at_lower = self.x[j] <= b.lower[j];
            let found = if at_upper {
                b.active(j, true)
            } else if at_lower {
                b.active(j, false)
            } else {
                None
            };
            if let Some(a) = found {
                self.accepted_active.push(a);
            }
        }
        if let Some(rows) = &self.collision {
            let (c, d) = rows.rows();
            for i in 0..rows.count() {
                let (excess, scale) = row_excess(c, d, &self.x, i);
                if excess >= -1e-9 * scale.max(1e-300) {
                    self.accepted_active
                        .push(ActiveConstraint { kind: ConstraintKind::Collision, index: rows.pair(i) });
                }
            }
        }
        let (c, d) = self.hard.rows();
        for i in 0..self.hard.inequalities() {
            let (excess, scale) = row_excess(c, d, &self.x, i);
            if excess >= -1e-9 * scale.max(1e-300) {
                if let Some(a) = self.hard.constraint(i) {
                    self.accepted_active.push(a);
                }
            }
        }
    }
}

/// Whether `x` of the reduced QP keeps the equalities `e` and the rows
/// `c x <= d` to [`FIXED_TOLERANCE`] of their rounding scale (the
/// reduced solve keeps them to the rounding of the elimination).
fn keeps(x: &DVector<f64>, e: Option<(&DMatrix<f64>, &[f64])>, c: &DMatrix<f64>, d: &[f64]) -> bool {
    let rows_hold = (0..c.nrows()).all(|i| {
        let (excess, scale) = row_excess(c, d, x, i);
        excess <= FIXED_TOLERANCE * scale
    });
    let equalities_hold = e.is_none_or(|(e, f)| {
        (0..e.nrows()).all(|i| {
            let (excess, scale) = row_excess(e, f, x, i);
            excess.abs() <= FIXED_TOLERANCE * scale.max(1e-300)
        })
    });
    rows_hold && equalities_hold
}

/// `c_i^T x - d_i` and its rounding scale `|c_i|^T |x| + |d_i|`.
fn row_excess(c: &DMatrix<f64>, d: &[f64], x: &DVector<f64>, i: usize) -> (f64, f64) {
    let (mut lhs, mut scale) = (0.0, d[i].abs());
    for (cij, xj) in c.row(i).iter().zip(x.iter()) {
        lhs += cij * xj;
        scale += (cij * xj).abs();
    }
    (lhs - d[i], scale)
}

/// The rates nearest zero within `b`.
pub(super) fn brake(x: &mut DVector<f64>, b: &Bounds) {
    for j in 0..x.len() {
        x[j] = 0.0f64.max(b.lower[j]).min(b.upper[j]);
    }
}
