//! [`find_singularities`]: many seeded starts, a Newton iteration on the
//! weakest singular value, distinct results merged.

use nalgebra::DVector;

use super::{AnalysisOptions, Analyzer, Report, Task};
use crate::error::{Error, Result};
use crate::{Data, Model};

/// Options of [`find_singularities`].
#[derive(Debug, Clone, PartialEq)]
pub struct SearchOptions {
    /// Which rows of the Jacobian (default the full `[v; w]`).
    pub task: Task,
    /// Number of random starts, drawn within the sampling bounds of
    /// [`Model::random_configurations`] (default 64).
    pub starts: usize,
    /// Seed of the starts (default 0).
    pub seed: u64,
    /// Newton iterations per start (default 60).
    pub max_iterations: usize,
    /// A start has converged when `sigma <= tolerance * sigma_max` (default 1e-12).
    pub tolerance: f64,
    /// Thresholds of the reports.
    pub analysis: AnalysisOptions,
}

impl Default for SearchOptions {
    fn default() -> Self {
        Self {
            task: Task::Full,
            starts: 64,
            seed: 0,
            max_iterations: 60,
            tolerance: 1e-12,
            analysis: AnalysisOptions::default(),
        }
    }
}

/// Most starts one search takes: a million starts run for minutes and keep
/// every converged pose for merging; more is a mistake, not a search.
pub const MAX_STARTS: usize = 1_000_000;

/// Step of the finite differences of `J` (rad or m).
const FD_STEP: f64 = 1e-6;
/// Largest Newton step (norm, rad or m).
const MAX_STEP: f64 = 0.5;

struct Searcher<'a> {
    model: &'a Model,
    analyzer: Analyzer,
    data: Data,
    angular: Vec<bool>,
}

impl Searcher<'_> {
    /// (sigma, sigma_max, gradient of sigma) at q.
    fn sigma_and_gradient(&mut self, q: &[f64]) -> Result<(f64, f64, DVector<f64>)> {
        let (sigma, smax, u, v) = self.analyzer.weakest(self.model, &mut self.data, q)?;
        let n = q.len();
        let mut g = DVector::zeros(n);
        let mut qq = q.to_vec();
        for j in 0..n {
            let q0 = qq[j];
            qq[j] = q0 + FD_STEP;
            let plus = (u.transpose() * self.analyzer.task_jacobian(self.model, &mut self.data, &qq)? * &v)[(0, 0)];
            qq[j] = q0 - FD_STEP;
            let minus = (u.transpose() * self.analyzer.task_jacobian(self.model, &mut self.data, &qq)? * &v)[(0, 0)];
            qq[j] = q0;
            g[j] = (plus - minus) / (2.0 * FD_STEP);
        }
        Ok((sigma, smax, g))
    }

    fn sigma(&mut self, q: &[f64]) -> Result<(f64, f64)> {
        let (s, smax, _, _) = self.analyzer.weakest(self.model, &mut self.data, q)?;
        Ok((s, smax))
    }

    /// Newton on `sigma(q) = 0` from `q`; returns the end point and whether
    /// `sigma <= tol * sigma_max` there.
    fn descend(&mut self, q: &[f64], iterations: usize, tol: f64, line_search: bool) -> Result<(Vec<f64>, bool)> {
        let mut q = q.to_vec();
        for _ in 0..iterations {
            let (sigma, smax, g) = self.sigma_and_gradient(&q)?;
            if sigma <= tol * smax.max(f64::MIN_POSITIVE) {
                return Ok((q, true));
            }
            let g2 = g.norm_squared();
            if g2.is_nan() || g2 <= 1e-300 {
                break;
            }
            let mut step = g * (-sigma / g2);
            let norm = step.norm();
            if norm > MAX_STEP {
                step *= MAX_STEP / norm;
            }
            let mut accepted = false;
            let mut alpha = 1.0;
            for _ in 0..if line_search { 12 } else { 1 } {
                let trial: Vec<f64> = q.iter().zip(step.iter()).map(|(a, b)| a + alpha * b).collect();
                let (s_new, _) = self.sigma(&trial)?;
                if s_new < sigma || !line_search {
                    q = trial;
                    accepted = true;
                    break;
                }
                alpha *= 0.5;
            }
            if !accepted {
                break;
            }
        }
        let (sigma, smax) = self.sigma(&q)?;
        Ok((q, sigma <= tol * smax.max(f64::MIN_POSITIVE)))
    }

    /// `b - a`, angular joints wrapped to (-pi, pi].
    fn delta(&self, a: &[f64], b: &[f64]) -> Vec<f64> {
        a.iter().zip(b).zip(&self.angular).map(|((x, y), &ang)| if ang { wrap(y - x) } else { y - x }).collect()
    }

    fn distance(&self, a: &[f64], b: &[f64]) -> f64 {
        self.delta(a, b).iter().map(|x| x * x).sum::<f64>().sqrt()
    }

    /// Whether the straight segment from `a` to `b` stays on the singular
    /// set: points along it, pulled back by a few Newton steps, move little.
    fn connected(&mut self, a: &[f64], b: &[f64]) -> Result<bool> {
        let d = self.delta(a, b);
        let len = d.iter().map(|x| x * x).sum::<f64>().sqrt();
        if len < 1e-6 {
            return Ok(true);
        }
        for t in [0.25, 0.5, 0.75] {
            let p: Vec<f64> = a.iter().zip(&d).map(|(x, y)| x + t * y).collect();
            let (end, ok) = self.descend(&p, 6, 1e-9, false)?;
            if !ok || self.distance(&p, &end) > 0.1 * len + 1e-6 {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// Whether a walk from `a` towards `b` in steps of at most
    /// [`WALK_STEP`], each pulled back onto the singular set, reaches `b`:
    /// `a` and `b` lie on one curved singular set.
    fn walk(&mut self, a: &[f64], b: &[f64]) -> Result<bool> {
        let mut p = a.to_vec();
        for _ in 0..WALK_MAX_STEPS {
            let d = self.delta(&p, b);
            let len = d.iter().map(|x| x * x).sum::<f64>().sqrt();
            if len < 1e-3 {
                return Ok(true);
            }
            let t = (WALK_STEP / len).min(1.0);
            let trial: Vec<f64> = p.iter().zip(&d).map(|(x, y)| x + t * y).collect();
            let (end, ok) = self.descend(&trial, 8, 1e-9, false)?;
            if !ok || self.distance(&trial, &end) > 2.0 * WALK_STEP {
                return Ok(false);
            }
            p = end;
        }
        Ok(false)
    }
}

impl Searcher<'_> {
    /// Number of lost directions (`sigma <= near * sigma_max`) at `q`.
    fn lost_count(&mut self, q: &[f64]) -> Result<usize> {
        Ok(self.analyzer.analyze(self.model, &mut self.data, q)?.lost_singular_values.len())
    }

    /// Moves a singular pose to a tidier point of its singular set: joint by
    /// joint, the value is set to 0 and the pose pulled back by Newton
    /// steps; kept when the pose stays on the same singular set (see
    /// [`Searcher::connected`]) with no more lost directions and that joint
    /// stays within 1e-9 of 0.
    fn settle(&mut self, q: &[f64]) -> Result<Vec<f64>> {
        let mut q = q.to_vec();
        let lost = self.lost_count(&q)?;
        for j in 0..q.len() {
            if q.get(j).is_none_or(|x| x.abs() < 1e-12) {
                continue;
            }
            let mut trial = q.clone();
            trial[j] = 0.0;
            let (end, ok) = self.descend(&trial, 8, 1e-12, false)?;
            if ok
                && end.get(j).is_some_and(|x| x.abs() < 1e-9)
                && self.lost_count(&end)? <= lost
                && self.connected(&q, &end)?
            {
                q = end;
            }
        }
        Ok(q.iter().zip(&self.angular).map(|(&x, &ang)| if ang { wrap(x) } else { x }).collect())
    }
}

/// Step of [`Searcher::walk`] (rad or m) and its budget.
const WALK_STEP: f64 = 0.2;
const WALK_MAX_STEPS: usize = 200;

/// Wraps an angle to (-pi, pi].
fn wrap(x: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let y = x.rem_euclid(two_pi);
    if y > std::f64::consts::PI {
        y - two_pi
    } else {
        y
    }
}

/// Searches the configuration space of `model` for singular poses of
/// `options.task`: from `options.starts` seeded random configurations, a
/// Newton iteration drives the weakest singular value (the `generic rank`-th)
/// to zero, with the gradient `d sigma / d q_j = u^T (dJ/dq_j) v` (central
/// differences of J) and a halving line search. Joint limits are ignored
/// (singularities are a property of the kinematics); angular joints are
/// wrapped to (-pi, pi]. Converged poses are merged when the segment between
/// them (wrapped) stays singular, which gathers a whole singular set (e.g.
/// theta2 = 0 of the planar arm, for every theta1) into one result; each
/// result is reported at its member with the smallest wrapped `|q|`, moved
/// along its singular set to zero as many joints as it can (without losing
/// more directions), e.g. q = (0, 0) for the stretched planar arm.
///
/// Returns one [`Report`] per distinct singularity (most starts first), each
/// with its `q` and, where recognisable, a `name` ("wrist", "elbow",
/// "shoulder"). An empty list means no start converged. Deterministic in
/// `options.seed`.
pub fn find_singularities(model: &Model, options: &SearchOptions) -> Result<Vec<Report>> {
    find_singularities_until(model, options, &|| false)
}

/// [`find_singularities`] that asks `interrupted` between starts and stops
/// with [`Error::Interrupted`] when it answers true (e.g. on Ctrl-C).
pub fn find_singularities_until(
    model: &Model,
    options: &SearchOptions,
    interrupted: &dyn Fn() -> bool,
) -> Result<Vec<Report>> {
    if options.starts == 0 || options.starts > MAX_STARTS {
        return Err(Error::invalid(
            "starts",
            format!(
                "expected 1 to {MAX_STARTS} starts (default 64; each costs up to a millisecond), got {}",
                options.starts
            ),
        ));
    }
    if !(options.tolerance > 0.0 && options.tolerance < 1e-3) {
        return Err(Error::invalid(
            "tolerance",
            format!("expected a relative tolerance in (0, 1e-3) (default 1e-12), got {}", options.tolerance),
        ));
    }
    model.require_one_value_joints("the singularity search")?;
    let analyzer = Analyzer::new(model, options.task, options.analysis)?;
    let angular = model.joints().iter().map(|j| j.kind.is_angular()).collect();
    let mut s = Searcher { model, analyzer, data: model.data(), angular };
    let nq = model.nq();
    let mut starts = model.random_draws(options.seed);
    let mut found: Vec<Vec<f64>> = Vec::new();
    for _ in 0..options.starts {
        if interrupted() {
            return Err(Error::Interrupted);
        }
        let q0 = starts.next_configuration().to_vec();
        let (q, ok) = s.descend(&q0, options.max_iterations, options.tolerance, true)?;
        if ok {
            let q: Vec<f64> = q.iter().zip(&s.angular).map(|(&x, &ang)| if ang { wrap(x) } else { x }).collect();
            found.push(q);
        }
    }
    // clusters of connected results
    let mut clusters: Vec<Vec<usize>> = Vec::new();
    for i in 0..found.len() {
        let mut home = None;
        for (c, members) in clusters.iter().enumerate() {
            let nearest = members
                .iter()
                .copied()
                .min_by(|&a, &b| s.distance(&found[a], &found[i]).total_cmp(&s.distance(&found[b], &found[i])));
            if let Some(m) = nearest {
                let (a, b) = (found[m].clone(), found[i].clone());
                if s.connected(&a, &b)? {
                    home = Some(c);
                    break;
                }
            }
        }
        match home.and_then(|c| clusters.get_mut(c)) {
            Some(members) => members.push(i),
            None => clusters.push(vec![i]),
        }
    }
    let zero = vec![0.0; nq];
    let mut reps: Vec<(Vec<usize>, Report)> = Vec::with_capacity(clusters.len());
    for members in clusters {
        let best = members
            .iter()
            .copied()
            .min_by(|&a, &b| s.distance(&zero, &found[a]).total_cmp(&s.distance(&zero, &found[b])));
        if let Some(b) = best {
            let q = s.settle(&found[b])?;
            let report = s.analyzer.analyze(model, &mut s.data, &q)?;
            reps.push((members, report));
        }
    }
    // clusters of one name joined by a walk along a curved singular set
    let mut merged: Vec<(Vec<usize>, Report)> = Vec::with_capacity(reps.len());
    for (members, report) in reps {
        let mut home = None;
        for (i, (_, other)) in merged.iter().enumerate() {
            if other.name.is_some() && other.name == report.name && other.kind == report.kind {
                let (a, b) = (report.q.as_slice().to_vec(), other.q.as_slice().to_vec());
                if s.walk(&a, &b)? || s.walk(&b, &a)? {
                    home = Some(i);
                    break;
                }
            }
        }
        match home.and_then(|i| merged.get_mut(i)) {
            Some((m, r)) => {
                if s.distance(&zero, report.q.as_slice()) < s.distance(&zero, r.q.as_slice()) {
                    *r = report;
                }
                m.extend(members);
            }
            None => merged.push((members, report)),
        }
    }
    merged.sort_by_key(|(m, _)| std::cmp::Reverse(m.len()));
    Ok(merged.into_iter().map(|(_, r)| r).collect())
}
