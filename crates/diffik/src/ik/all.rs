//! Several distinct solutions of one target, e.g. the elbow-up and
//! elbow-down configurations of an arm.

use std::time::Instant;

use super::limits;
use super::objective::{Distinct, IkObjective};
use super::options::IkOptions;
use super::result::IkResult;
use super::solve::{Solver, Start, Workspace};
use super::target::check_target;
use crate::error::{Error, Result};
use crate::spatial::SE3;
use crate::Model;

impl Model {
    /// Distinct solutions for `target`: `options.max_restarts + 1` searches
    /// (the first from `q0`, the others from random configurations drawn
    /// from `options.seed`), each with `max_restarts = 0`, within the total
    /// `max_time`. Converged configurations that differ by less than
    /// `merge_tolerance` in every joint (the short way round for continuous
    /// joints; default [`super::MERGE_TOLERANCE`]) count once. The solutions come sorted by distance from the
    /// start; an unreachable target gives an empty list.
    ///
    /// Each result's `restarts` is the index of the search that found it,
    /// `iterations` that search's iterations, `elapsed` the time to it.
    pub fn ik_all(
        &self,
        target: &SE3,
        q0: Option<&[f64]>,
        options: &IkOptions,
        merge_tolerance: f64,
    ) -> Result<Vec<IkResult>> {
        if !(merge_tolerance.is_finite() && merge_tolerance > 0.0) {
            return Err(Error::invalid("merge_tolerance", format!("got {merge_tolerance}; must be finite and > 0")));
        }
        let t0 = Instant::now();
        let deadline = options.max_time.map(|t| t0 + t);
        let mut single = options.clone();
        single.max_restarts = 0;
        single.prefer_nearest = false;
        single.objective = IkObjective::First;
        let solver = Solver::new(self, &single)?;
        let target = check_target(target, "target")?;
        let mut ws = Workspace::new(self, std::sync::Arc::default());
        let start = solver.start(&ws, q0, "q0")?;
        let mut rng_seed_source = crate::model::Rng::new(options.seed);
        let mut q = start.clone();
        let mut found: Distinct<IkResult> = Distinct::new(merge_tolerance);
        for attempt in 0..=options.max_restarts {
            if attempt > 0 {
                limits::sample(&ws.bounds, &mut rng_seed_source, &mut q);
            }
            // Every search from its own start: `q0` (or the neutral
            // configuration), then the draws.
            let mut r = solver.solve(&mut ws, &target, Start { q: &q, given: true }, 0);
            if r.success && found.is_new(&ws.bounds, &r.q) {
                r.restarts = attempt;
                r.elapsed = t0.elapsed();
                let cost = limits::distance_squared(&ws.bounds, &start, &r.q);
                found.push(&ws.bounds, &r.q.clone(), cost, r);
            }
            if deadline.is_some_and(|d| Instant::now() >= d) {
                break;
            }
        }
        Ok(found.into_sorted().into_iter().map(|c| c.item).collect())
    }
}
