//! The QP controller's hard rows beyond the box bounds: the fixed frames'
//! equalities (the first rows of every level's `E v = f`), and the support
//! polygon's and a floating base's position limits as inequality rows
//! `C v <= d` (padded to a fixed count with rows `0 <= 1`).

use nalgebra::{DMatrix, Matrix3xX, Vector2};

use super::super::base_limits::{base_bounds, fill_base_row, BaseBound};
use super::super::fixed_frame::{FixedFrame, FixedRows};
use super::super::limits::QpLimit;
use super::super::result::{ActiveConstraint, ConstraintKind};
use super::super::support_polygon::SupportPolygon;
use crate::error::Result;
use crate::{Data, Model};

/// Hard constraints of a [`super::QpController`] beyond its [`QpLimit`]s:
/// frames held still and the centre of mass kept over the feet.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct QpConstraints {
    /// Frames whose twist is held at zero (equalities of every level).
    pub fixed: Vec<FixedFrame>,
    /// The centre of mass kept inside the contacts' support polygon.
    pub support: Option<SupportPolygon>,
}

/// This step's rows of the constraints.
#[derive(Debug, Clone)]
pub(crate) struct HardRows {
    pub fixed: FixedRows,
    support: Option<SupportPolygon>,
    support_max: usize,
    support_edges: usize,
    base: Vec<BaseBound>,
    /// The position limit's gain (the base rows are kept only with one).
    position_gain: Option<f64>,
    /// `[support rows; base rows]`.
    c: DMatrix<f64>,
    d: Vec<f64>,
    jc: Matrix3xX<f64>,
    corners: Vec<Vector2<f64>>,
    edges: Vec<(Vector2<f64>, f64)>,
}

impl HardRows {
    pub fn new(model: &Model, constraints: QpConstraints, limits: &[QpLimit]) -> Result<Self> {
        if let Some(s) = &constraints.support {
            s.check(model)?;
        }
        let position_gain = limits
            .iter()
            .filter_map(|l| match l {
                QpLimit::Position { gain } => Some(*gain),
                _ => None,
            })
            .reduce(f64::min);
        let base = if position_gain.is_some() { base_bounds(model) } else { Vec::new() };
        let support_max = constraints.support.as_ref().map_or(0, SupportPolygon::max_rows);
        let rows = support_max + base.len();
        let n = model.nv();
        Ok(Self {
            fixed: FixedRows::new(model, constraints.fixed)?,
            support: constraints.support,
            support_max,
            support_edges: 0,
            base,
            position_gain,
            c: DMatrix::zeros(rows, n),
            d: vec![1.0; rows],
            jc: Matrix3xX::zeros(n),
            corners: Vec::with_capacity(support_max),
            edges: Vec::with_capacity(support_max),
        })
    }

    /// The number of inequality rows (zero: none to pass the solver).
    pub fn inequalities(&self) -> usize {
        self.c.nrows()
    }

    /// Fills every row at `q` (forward kinematics in `data` done at `q`).
    pub fn fill(&mut self, model: &Model, data: &mut Data, q: &[f64], dt: f64) -> Result<()> {
        self.fixed.fill(model, data, dt);
        if let Some(s) = &self.support {
            self.support_edges =
                s.fill(model, data, &mut self.jc, &mut self.corners, &mut self.edges, &mut self.c, &mut self.d, 0, dt)?;
        }
        if let Some(gain) = self.position_gain {
            for (k, b) in self.base.iter().enumerate() {
                fill_base_row(b, q, gain, dt, &mut self.c, &mut self.d, self.support_max + k);
            }
        }
        Ok(())
    }

    /// This step's inequality rows `C v <= d`.
    pub fn rows(&self) -> (&DMatrix<f64>, &[f64]) {
        (&self.c, &self.d)
    }

    /// The constraint behind inequality row `i` (`None`: a padding row).
    pub fn constraint(&self, i: usize) -> Option<ActiveConstraint> {
        if i < self.support_max {
            return (i < self.support_edges)
                .then_some(ActiveConstraint { kind: ConstraintKind::SupportPolygon, index: i });
        }
        self.base
            .get(i - self.support_max)
            .map(|b| ActiveConstraint { kind: ConstraintKind::BasePosition, index: b.q_entry })
    }
}
