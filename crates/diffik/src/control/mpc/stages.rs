//! The MPC's QP in the predicted configurations `z = (q_1, .., q_N)`, the
//! rates eliminated (`u_k = (q_{k+1} - q_k) / dt`), for the band
//! interior-point solver: every cost and limit couples a step only to its
//! neighbours, so the Hessian is a band of half-width `2 n` and a step of
//! the controller costs `O(N n^3)` rather than the condensed form's
//! `O(N^3 n^3)`.
//!
//! ```text
//! minimise    sum_k w_k 1/2 |A_k (q_k - qbar_k) - b_k|^2               (tasks at step k)
//!             + input/2 sum_k |q_{k+1} - q_k|^2 / dt^2
//!             + rate/2 sum_k |q_{k+1} - 2 q_k + q_{k-1}|^2 / dt^2      (q_{-1} = q_0 - dt u_{-1})
//! subject to  q_0 + dt lower_0 <= q_1 <= q_0 + dt upper_0              (the first step's box)
//!             |q_{k+1} - q_k| <= v dt, |q_{k+1} - 2 q_k + q_{k-1}| <= a dt^2
//!             lower <= q_k <= upper (brought back at the speed limit from outside)
//!             d_k + J_d,k (q_k - qbar_k) >= d_s                          (collision rows)
//! ```
//!
//! This is the condensed problem of `condense.rs` exactly, in other
//! variables: the two solve the same QP and the tests compare them.

// the loops below index several arrays by joint and step at once
#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector};

use super::super::limits::Bounds;
use super::super::result::{ActiveConstraint, ConstraintKind};
use super::condense::{predict, shortfall, Costs, Inputs};
use crate::dense::ipm::{BandedQp, IpmStatus, IpmWorkspace, Start};
use crate::error::Result;
use crate::Model;

/// What a row of the problem limits.
#[derive(Debug, Clone, Copy)]
enum Tag {
    /// The first step's box of a joint (speed and acceleration from the rates applied last).
    First(usize),
    /// A joint's position limits at some step.
    Position(usize),
    /// A speed, acceleration or collision limit.
    Limit(ActiveConstraint),
}

/// The kinds of row that can move along the horizon, for [`Stages::key`].
#[derive(Debug, Clone, Copy)]
enum Kind {
    First,
    Velocity,
    Acceleration,
    Position,
    Collision,
}

/// Interior-point iterations of the last step above which a step starts
/// cold: where the active set changes at every step (a reference out of
/// reach, limits taking turns) a warm start from the shifted plan takes 25
/// to 40 iterations and a cold one 12 to 15. Chosen on the benchmark's step
/// and on example 08 (mean iterations per step 13.5 warm only, 11.1 with
/// this rule, 10.4 with 12, which costs the benchmark's warm steps twice as
/// many).
const WARM_UNTIL: usize = 15;

#[derive(Debug, Clone)]
pub(super) struct Stages {
    n: usize,
    steps: usize,
    dt: f64,
    position: bool,
    vmax: Vec<f64>,
    amax: Option<Vec<f64>>,
    pairs: usize,
    qp: BandedQp,
    ipm: IpmWorkspace,
    z: Vec<f64>,
    tags: Vec<Tag>,
    /// Each row's step and kind ([`Stages::key`]), this fill's and the last's, and a table from the
    /// last fill's keys to its rows (+1; 0 for none), to carry the multipliers a step along.
    keys: Vec<usize>,
    last_keys: Vec<usize>,
    table: Vec<usize>,
    spent: usize,
    a: DMatrix<f64>,
    b: DVector<f64>,
    lin: DVector<f64>,
    ata: DMatrix<f64>,
    tmp: DVector<f64>,
    qbar: Vec<f64>,
}

impl Stages {
    /// The problem for `steps` steps of `dt`; `pairs` collision rows a step at most.
    pub fn new(model: &Model, steps: usize, dt: f64, limits: Limits<'_>, pairs: usize, task_rows: usize) -> Self {
        let n = model.nv();
        let nn = steps * n;
        let rows = 4 * nn + steps * pairs;
        let entries = 3 * 4 * nn + steps * pairs * n;
        Self {
            n,
            steps,
            dt,
            position: limits.position,
            vmax: limits.vmax.to_vec(),
            amax: limits.amax.map(<[f64]>::to_vec),
            pairs,
            qp: BandedQp::new(nn, 2 * n, rows, entries),
            ipm: IpmWorkspace::new(nn, 2 * n, rows),
            z: vec![0.0; nn],
            tags: Vec::with_capacity(rows),
            keys: Vec::with_capacity(rows),
            last_keys: Vec::with_capacity(rows),
            table: vec![0; (steps + 1) * (4 * n + pairs)],
            spent: 0,
            a: DMatrix::zeros(task_rows, n),
            b: DVector::zeros(task_rows),
            lin: DVector::zeros(n),
            ata: DMatrix::zeros(n, n),
            tmp: DVector::zeros(n),
            qbar: vec![0.0; (steps + 1) * n],
        }
    }

    /// The key of a row of `kind` at horizon step `k` for joint (or
    /// collision slot) `index`: `k (4 n + pairs) + offset`, unique.
    fn key(&self, k: usize, kind: Kind, index: usize) -> usize {
        let n = self.n;
        let offset = match kind {
            Kind::First => 0,
            Kind::Velocity => n,
            Kind::Acceleration => 2 * n,
            Kind::Position => 3 * n,
            Kind::Collision => 4 * n,
        };
        k * (4 * n + self.pairs) + offset + index
    }

    /// Interior-point iterations of the last solve (both starts).
    pub fn iterations(&self) -> usize {
        self.spent
    }

    /// Adds `weight/2 (sum_j c_j q_{k_j} + constant)^2` for one joint: the
    /// entries are `(step, c)`, step 0 being the measured `q0` (a constant).
    fn stencil(&mut self, joint: usize, entries: &[(usize, f64)], constant: f64, weight: f64, q0: &[f64]) {
        let n = self.n;
        let mut c0 = constant;
        for &(k, c) in entries {
            if k == 0 {
                c0 += c * q0[joint];
            }
        }
        for &(k, c) in entries.iter().filter(|e| e.0 > 0) {
            let i = (k - 1) * n + joint;
            self.qp.g[i] += weight * c * c0;
            for &(l, d) in entries.iter().filter(|e| e.0 > 0 && e.0 <= k) {
                self.qp.h.add(i, (l - 1) * n + joint, weight * c * d);
            }
        }
    }

    /// The problem linearised along `ubar` from `q0` (`prev` is `u_{-1}`),
    /// with the first step's box `bounds0`.
    pub fn fill(
        &mut self,
        inputs: Inputs<'_>,
        q0: &[f64],
        prev: &[f64],
        ubar: &DVector<f64>,
        costs: Costs,
        bounds0: &Bounds,
    ) -> Result<()> {
        let mut inputs = inputs;
        let model = inputs.model;
        let moving = inputs.begin();
        let (n, steps, dt) = (self.n, self.steps, self.dt);
        predict(q0, ubar, dt, &mut self.qbar);
        self.qp.h.fill(0.0);
        self.qp.g.fill(0.0);
        self.qp.clear_rows();
        self.tags.clear();
        std::mem::swap(&mut self.keys, &mut self.last_keys);
        self.keys.clear();
        for k in 1..=steps {
            let w = if k == steps { costs.terminal } else { 1.0 };
            let base = (k - 1) * n;
            let qk = &self.qbar[k * n..(k + 1) * n];
            inputs.tasks_at(k, qk, &mut self.a, &mut self.b, &mut self.lin)?;
            // w/2 |A (q_k - qbar_k) - b|^2 + w lin^T (qbar_k - q_k): gradient -w (A^T A qbar_k + A^T b + lin)
            self.a.tr_mul_to(&self.a, &mut self.ata);
            for i in 0..n {
                for j in 0..=i {
                    self.qp.h.add(base + i, base + j, w * self.ata[(i, j)]);
                }
            }
            self.a.tr_mul_to(&self.b, &mut self.tmp);
            for i in 0..n {
                let aq: f64 = (0..n).map(|j| self.ata[(i, j)] * self.qbar[k * n + j]).sum();
                self.qp.g[base + i] -= w * (aq + self.tmp[i] + self.lin[i]);
            }
            if let Some(rows) = inputs.collision_at(k, dt, moving)? {
                let (cr, dr) = rows.rows();
                for slot in 0..rows.count().min(self.pairs) {
                    let shift: f64 = (0..n).map(|i| cr[(slot, i)] * self.qbar[k * n + i]).sum();
                    self.qp.push_row((0..n).map(|i| (base + i, cr[(slot, i)])), f64::NEG_INFINITY, dr[slot] + shift);
                    let kind = ActiveConstraint { kind: ConstraintKind::Collision, index: rows.pair(slot) };
                    self.tags.push(Tag::Limit(kind));
                    self.keys.push(self.key(k, Kind::Collision, slot));
                    if costs.clearance > 0.0 {
                        // clearance/2 (cr q_k - (cr qbar_k - shortfall))^2
                        let c0 = shift - shortfall(rows, slot);
                        for i in 0..n {
                            self.qp.g[base + i] -= costs.clearance * cr[(slot, i)] * c0;
                            for j in 0..=i {
                                self.qp.h.add(base + i, base + j, costs.clearance * cr[(slot, i)] * cr[(slot, j)]);
                            }
                        }
                    }
                }
            }
        }
        inputs.end(moving);
        let (input, rate) = (costs.input / (dt * dt), costs.rate / (dt * dt));
        for i in 0..n {
            for k in 0..steps {
                self.stencil(i, &[(k + 1, 1.0), (k, -1.0)], 0.0, input, q0);
                if rate > 0.0 {
                    if k == 0 {
                        self.stencil(i, &[(1, 1.0), (0, -1.0)], -dt * prev[i], rate, q0);
                    } else {
                        self.stencil(i, &[(k + 1, 1.0), (k, -2.0), (k - 1, 1.0)], 0.0, rate, q0);
                    }
                }
            }
        }
        self.limits(model, q0, bounds0);
        self.z.copy_from_slice(&self.qbar[n..]);
        Ok(())
    }

    /// The rows of the joint limits.
    fn limits(&mut self, model: &Model, q0: &[f64], bounds0: &Bounds) {
        let (n, steps, dt) = (self.n, self.steps, self.dt);
        for i in 0..n {
            let (lo, hi) = (bounds0.lower[i], bounds0.upper[i]);
            self.qp.push_row([(i, 1.0)], q0[i] + dt * lo, q0[i] + dt * hi);
            self.tags.push(Tag::First(i));
            self.keys.push(self.key(0, Kind::First, i));
        }
        for k in 1..steps {
            for i in 0..n {
                let v = self.vmax[i] * dt;
                if v.is_finite() {
                    self.qp.push_row([((k - 1) * n + i, -1.0), (k * n + i, 1.0)], -v, v);
                    self.tags.push(Tag::Limit(ActiveConstraint { kind: ConstraintKind::Velocity, index: i }));
                    self.keys.push(self.key(k, Kind::Velocity, i));
                }
                let Some(amax) = &self.amax else { continue };
                let a = amax[i] * dt * dt;
                if a.is_finite() {
                    let kind = Tag::Limit(ActiveConstraint { kind: ConstraintKind::Acceleration, index: i });
                    if k == 1 {
                        let c = q0[i];
                        self.qp.push_row([(n + i, 1.0), (i, -2.0)], -a - c, a - c);
                    } else {
                        self.qp.push_row([((k - 2) * n + i, 1.0), ((k - 1) * n + i, -2.0), (k * n + i, 1.0)], -a, a);
                    }
                    self.tags.push(kind);
                    self.keys.push(self.key(k, Kind::Acceleration, i));
                }
            }
        }
        if self.position {
            for (i, j) in model.joints().iter().enumerate().take(n) {
                for k in 1..=steps {
                    let reach = k as f64 * dt * self.vmax[i];
                    let hi = if j.upper.is_finite() { q0[i] + (j.upper - q0[i]).max(-reach) } else { f64::INFINITY };
                    let lo =
                        if j.lower.is_finite() { q0[i] - (q0[i] - j.lower).max(-reach) } else { f64::NEG_INFINITY };
                    if lo.is_finite() || hi.is_finite() {
                        self.qp.push_row([((k - 1) * n + i, 1.0)], lo, hi);
                        self.tags.push(Tag::Position(i));
                        self.keys.push(self.key(k, Kind::Position, i));
                    }
                }
            }
        }
    }

    /// Solves the filled problem from the linearisation point; on success
    /// the rates `u_0 .. u_{N-1}` are in `x`. With `warm` (the point is a
    /// plan, the last step's shifted or this step's) the interior point
    /// starts close to the boundary with the last solve's multipliers, and
    /// from well inside when that fails; with `shifted` (the last step's
    /// plan) each row takes the multipliers of the row it continues a step
    /// later ([`carried`]).
    ///
    /// At most `budget` (>= 1) interior-point iterations in all (both
    /// starts): a solve stopped there is not solved, and its last iterate's
    /// rates are in `x` (the linearisation point's if it overflowed): the
    /// answer at an iteration cap, nearer the solution than the point, and
    /// where the next step starts.
    pub fn solve(&mut self, q0: &[f64], x: &mut DVector<f64>, warm: bool, shifted: bool, budget: usize) -> IpmStatus {
        // a warm start that needed many iterations last step is not trusted this step
        let warm = warm && self.spent <= WARM_UNTIL;
        self.ipm.set_cap(budget);
        if warm && shifted {
            self.table.fill(0);
            for (row, &key) in self.last_keys.iter().enumerate() {
                if let Some(t) = self.table.get_mut(key) {
                    *t = row + 1;
                }
            }
            let width = 4 * self.n + self.pairs;
            let (keys, table) = (&self.keys, &self.table);
            self.ipm.carry_multipliers(self.qp.rows(), |r| carried(keys, table, width, self.n, r));
        }
        let mut status = self.ipm.solve(&self.qp, &mut self.z, if warm { Start::Warm } else { Start::Cold });
        self.spent = self.ipm.iterations();
        if warm && status != IpmStatus::Solved && self.spent < budget {
            self.ipm.set_cap(budget - self.spent);
            self.z.copy_from_slice(&self.qbar[self.n..]);
            status = self.ipm.solve(&self.qp, &mut self.z, Start::Cold);
            self.spent += self.ipm.iterations();
        }
        if !self.z.iter().all(|v| v.is_finite()) {
            // an iterate that overflowed: the linearisation point instead
            self.z.copy_from_slice(&self.qbar[self.n..]);
        }
        let (n, dt) = (self.n, self.dt);
        for k in 0..self.steps {
            for i in 0..n {
                let before = if k == 0 { q0[i] } else { self.z[(k - 1) * n + i] };
                x[k * n + i] = (self.z[k * n + i] - before) / dt;
            }
        }
        status
    }

    /// The problem as dense matrices, and the last solution (`z`).
    pub fn export(&self) -> super::MpcQp {
        let nn = self.z.len();
        let h = DMatrix::from_fn(nn, nn, |i, j| if j <= i { self.qp.h.get(i, j) } else { self.qp.h.get(j, i) });
        let rows = self.qp.rows();
        let mut a = DMatrix::zeros(rows, nn);
        let (mut lower, mut upper) = (Vec::with_capacity(rows), Vec::with_capacity(rows));
        for r in 0..rows {
            for (j, v) in self.qp.row(r) {
                a[(r, j)] += v;
            }
            let (l, u) = self.qp.bounds(r);
            lower.push(l);
            upper.push(u);
        }
        super::MpcQp { h, g: DVector::from_column_slice(&self.qp.g), a, lower, upper, solution: self.z.clone() }
    }

    /// The limits at a bound in the last solve.
    pub fn active<'a>(&'a self, bounds0: &'a Bounds) -> impl Iterator<Item = ActiveConstraint> + 'a {
        self.ipm.active().filter_map(move |(row, upper)| match self.tags.get(row)? {
            Tag::First(joint) => bounds0.active(*joint, upper),
            Tag::Position(joint) => Some(ActiveConstraint {
                kind: if upper { ConstraintKind::PositionUpper } else { ConstraintKind::PositionLower },
                index: *joint,
            }),
            Tag::Limit(a) => Some(*a),
        })
    }
}

/// The last fill's row that this fill's row `r` continues, the plan being
/// shifted by a step: the same kind and index one step later (`width` keys
/// a step), or at the same step for the horizon's last step; the first
/// step's box continues the acceleration and speed rows of step 1 (the
/// larger multiplier is taken); `table` maps the last fill's keys to its
/// rows + 1.
fn carried(keys: &[usize], table: &[usize], width: usize, n: usize, r: usize) -> [Option<usize>; 2] {
    let Some(&key) = keys.get(r) else { return [None, None] };
    let row = |k: usize| table.get(k).copied().filter(|&row| row > 0).map(|row| row - 1);
    if key < n {
        // the first step's box of joint i (key i) bounds u_0, which was u_1: its acceleration and speed rows
        let (acceleration, speed) = (row(width + 2 * n + key), row(width + n + key));
        if acceleration.is_some() || speed.is_some() {
            return [acceleration, speed];
        }
    }
    [row(key + width).or(row(key)), None]
}

/// The joint limits the problem's rows come from.
pub(super) struct Limits<'a> {
    pub position: bool,
    pub vmax: &'a [f64],
    pub amax: Option<&'a [f64]>,
}
