//! What makes one solution better than another, when a target has many:
//! the solve objectives (TRAC-IK's Speed, Distance and Manip1, and the
//! margin to the joint limits), and the list of distinct solutions a search
//! keeps to choose among them (shared with [`Model::ik_all`](crate::Model::ik_all)).
//!
//! With an objective other than [`IkObjective::First`] the search does not
//! stop at its first solution: it runs through every attempt of its budget
//! (`max_restarts + 1`, within `max_time`), with the same iteration and the
//! same restarts as the first-solution search, keeps the distinct
//! converged configurations, and returns the best by the objective. The
//! first solution is among them, so the answer is never worse by the
//! criterion than `"first"`'s on the same target, options and seed.

use nalgebra::{Matrix6, Matrix6xX};

use super::limits::{self, Bound};
use crate::error::{Error, Result};

/// Default `merge_tolerance` of [`Model::ik_all`](crate::Model::ik_all), and
/// the tolerance of the objectives' list: solutions closer than this in
/// every joint (rad or m; the short way round for continuous joints) are
/// the same solution.
pub const MERGE_TOLERANCE: f64 = 1e-3;

/// Which of several solutions a solve returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum IkObjective {
    /// The first converged solution (TRAC-IK's Speed). The default, and the fastest.
    #[default]
    First,
    /// The solution nearest the start `q0`: smallest Euclidean joint
    /// distance, the short way round for continuous joints (TRAC-IK's Distance).
    Nearest,
    /// The largest manipulability `sqrt(det(J_s J_s^T))` (Yoshikawa), `J_s`
    /// the rows of the world Jacobian of the selected task components
    /// (TRAC-IK's Manip1, the product of the singular values).
    Manipulability,
    /// The largest margin to the joint limits: the smallest, over joints with
    /// two finite limits, of `min(q - lower, upper - q) / (upper - lower)`
    /// (0 at a limit, 0.5 in the middle).
    LimitMargin,
}

impl IkObjective {
    /// Every objective, in declaration order.
    pub const ALL: [IkObjective; 4] = [Self::First, Self::Nearest, Self::Manipulability, Self::LimitMargin];

    /// Parses "first", "nearest", "manipulability" or "limit_margin"; the error lists them.
    pub fn parse(name: &str) -> Result<Self> {
        let wanted = name.to_ascii_lowercase().replace('-', "_");
        Self::ALL.into_iter().find(|o| o.name() == wanted).ok_or_else(|| Error::UnknownName {
            kind: "IK objective",
            name: name.to_string(),
            available: Self::ALL.iter().map(|o| o.name().to_string()).collect(),
        })
    }

    /// Snake-case name, as in Python.
    pub fn name(&self) -> &'static str {
        match self {
            Self::First => "first",
            Self::Nearest => "nearest",
            Self::Manipulability => "manipulability",
            Self::LimitMargin => "limit_margin",
        }
    }
}

/// The manipulability `sqrt(det(J_s J_s^T))` of the rows of `jac` (6 x n)
/// that `selected` keeps.
pub(crate) fn manipulability(jac: &Matrix6xX<f64>, selected: &[bool; 6]) -> f64 {
    let mut g: Matrix6<f64> = jac * jac.transpose();
    for (i, &s) in selected.iter().enumerate() {
        if !s {
            // An identity row and column leave the determinant of the selected block.
            g.row_mut(i).fill(0.0);
            g.column_mut(i).fill(0.0);
            g[(i, i)] = 1.0;
        }
    }
    g.determinant().max(0.0).sqrt()
}

/// The limit margin of `q` (see [`IkObjective::LimitMargin`]); 0.5 when no
/// joint has two finite limits.
pub(crate) fn limit_margin(bounds: &[Bound], q: &[f64]) -> f64 {
    bounds
        .iter()
        .zip(q)
        .filter(|(b, _)| b.blocks() && b.lower.is_finite() && b.upper.is_finite() && b.upper > b.lower)
        .map(|(b, &v)| (v - b.lower).min(b.upper - v) / (b.upper - b.lower))
        .fold(0.5, f64::min)
}

/// A distinct solution and its cost (lower is better).
#[derive(Debug, Clone)]
pub(crate) struct Candidate<T> {
    pub q: Vec<f64>,
    pub cost: f64,
    pub item: T,
}

/// Distinct converged configurations, with a cost each: a configuration
/// within `merge_tolerance` of one already kept (in every joint) is the same
/// solution, and the first one found stands for it.
#[derive(Debug, Clone)]
pub(crate) struct Distinct<T> {
    pub found: Vec<Candidate<T>>,
    merge_tolerance: f64,
}

impl<T> Distinct<T> {
    pub fn new(merge_tolerance: f64) -> Self {
        Self { found: Vec::new(), merge_tolerance }
    }

    /// Whether `q` differs from every kept solution.
    pub fn is_new(&self, bounds: &[Bound], q: &[f64]) -> bool {
        !self.found.iter().any(|c| limits::distance_max(bounds, &c.q, q) < self.merge_tolerance)
    }

    /// Keeps `q` when it is new; returns whether it was.
    pub fn push(&mut self, bounds: &[Bound], q: &[f64], cost: f64, item: T) -> bool {
        let new = self.is_new(bounds, q);
        if new {
            self.found.push(Candidate { q: q.to_vec(), cost, item });
        }
        new
    }

    /// Keeps `q` when it is new, or in place of the kept solution it matches
    /// when it costs less.
    pub fn offer(&mut self, bounds: &[Bound], q: &[f64], cost: f64, item: T) {
        let tolerance = self.merge_tolerance;
        match self.found.iter_mut().find(|c| limits::distance_max(bounds, &c.q, q) < tolerance) {
            Some(c) if cost < c.cost => {
                c.q.copy_from_slice(q);
                c.cost = cost;
                c.item = item;
            }
            Some(_) => {}
            None => self.found.push(Candidate { q: q.to_vec(), cost, item }),
        }
    }

    /// The solutions by cost, lowest first (the order found among equals).
    pub fn into_sorted(mut self) -> Vec<Candidate<T>> {
        self.found.sort_by(|a, b| a.cost.total_cmp(&b.cost));
        self.found
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_list_the_valid_ones() {
        for o in IkObjective::ALL {
            assert_eq!(IkObjective::parse(o.name()).unwrap(), o);
        }
        assert_eq!(IkObjective::parse("Limit-Margin").unwrap(), IkObjective::LimitMargin);
        let message = IkObjective::parse("best").unwrap_err().to_string();
        for o in IkObjective::ALL {
            assert!(message.contains(o.name()), "{message}");
        }
    }

    #[test]
    fn manipulability_of_the_selected_rows_is_the_product_of_their_singular_values() {
        // Rows scaled by 2, 3, 5, ...: J J^T diagonal, det = product of the squares.
        let mut j = Matrix6xX::zeros(7);
        let scales = [2.0, 3.0, 5.0, 7.0, 11.0, 13.0];
        for (i, s) in scales.iter().enumerate() {
            j[(i, i)] = *s;
        }
        let all = manipulability(&j, &[true; 6]);
        assert!((all - scales.iter().product::<f64>()).abs() <= 1e-9 * all);
        let position = manipulability(&j, &[true, true, true, false, false, false]);
        assert!((position - 30.0).abs() <= 1e-12);
    }
}
