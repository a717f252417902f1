//! Solve objectives: each returns a solution no worse by its criterion than
//! the first solution of the same search, in every case. The criteria are
//! computed here on their own (manipulability from the singular values of
//! the Jacobian, distances and margins from the joint values).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::f64::consts::PI;

use common::{cases, random_q, Rng, SEED};
use diffik::ik::{IkObjective, IkOptions, IkResult, POSITION_ONLY};
use diffik::spatial::angle_between;
use diffik::{robots, Model, Reference};

/// Joint distance, the short way round for continuous joints.
fn distance(model: &Model, a: &[f64], b: &[f64]) -> f64 {
    model
        .joints()
        .iter()
        .zip(a.iter().zip(b))
        .map(|(j, (x, y))| {
            let d = x - y;
            let d = if j.lower.is_finite() && j.upper.is_finite() { d } else { (d + PI).rem_euclid(2.0 * PI) - PI };
            d * d
        })
        .sum::<f64>()
        .sqrt()
}

/// Product of the singular values of the selected rows of the world Jacobian.
fn manipulability(model: &Model, q: &[f64], rows: &[usize]) -> f64 {
    let j = model.jacobian(&mut model.data(), q, Reference::World).unwrap().clone();
    let selected = nalgebra::DMatrix::from_fn(rows.len(), j.ncols(), |r, c| j[(rows[r], c)]);
    selected.singular_values().iter().product()
}

/// The smallest normalised margin to a limit.
fn margin(model: &Model, q: &[f64]) -> f64 {
    model
        .joints()
        .iter()
        .zip(q)
        .filter(|(j, _)| j.lower.is_finite() && j.upper.is_finite())
        .map(|(j, v)| (v - j.lower).min(j.upper - v) / (j.upper - j.lower))
        .fold(0.5, f64::min)
}

fn solve(model: &Model, target: &diffik::SE3, q0: &[f64], options: &IkOptions, objective: IkObjective) -> IkResult {
    model.ik(target, Some(q0), &IkOptions { objective, ..options.clone() }).unwrap()
}

/// Panda (redundant, full pose), UR5 (eight solutions) and the Panda's
/// position only (a continuum), from random targets and starts.
fn scenarios() -> Vec<(Model, IkOptions, Vec<usize>)> {
    let budget = IkOptions { max_restarts: 12, ..IkOptions::default() };
    vec![
        (robots::panda().unwrap(), budget.clone(), (0..6).collect()),
        (robots::ur5().unwrap(), budget.clone(), (0..6).collect()),
        (robots::panda().unwrap(), IkOptions { weights: POSITION_ONLY, ..budget }, vec![0, 1, 2]),
    ]
}

#[test]
fn every_objective_is_no_worse_than_the_first_solution() {
    let mut rng = Rng::new(SEED);
    let n = cases().min(60);
    let mut strictly_better = [0usize; 3];
    for (model, options, rows) in scenarios() {
        for _ in 0..n {
            let target = model.fk(&mut model.data(), &random_q(&model, &mut rng)).unwrap();
            let q0 = random_q(&model, &mut rng);
            let first = solve(&model, &target, &q0, &options, IkObjective::First);
            if !first.success {
                continue;
            }
            assert!(first.alternatives.is_empty());
            let slack = 1e-12;
            let nearest = solve(&model, &target, &q0, &options, IkObjective::Nearest);
            let (dn, df) = (distance(&model, &nearest.q, &q0), distance(&model, &first.q, &q0));
            assert!(nearest.success && dn <= df + slack, "nearest {dn} > first {df}");
            let manip = solve(&model, &target, &q0, &options, IkObjective::Manipulability);
            let (mm, mf) = (manipulability(&model, &manip.q, &rows), manipulability(&model, &first.q, &rows));
            assert!(manip.success && mm >= mf * (1.0 - 1e-9), "manipulability {mm} < first {mf}");
            let limits = solve(&model, &target, &q0, &options, IkObjective::LimitMargin);
            let (lm, lf) = (margin(&model, &limits.q), margin(&model, &first.q));
            assert!(limits.success && lm >= lf - slack, "limit margin {lm} < first {lf}");
            for (r, better) in [(dn < df - 1e-6), (mm > mf * 1.001), (lm > lf + 1e-6)].into_iter().enumerate() {
                strictly_better[r] += usize::from(better);
            }
            // The alternatives are distinct converged solutions, sorted by the criterion.
            for r in [&nearest, &manip, &limits] {
                for alt in &r.alternatives {
                    let pose = model.fk(&mut model.data(), alt).unwrap();
                    assert!((pose.translation - target.translation).norm() <= 1e-5);
                    if rows.len() == 6 {
                        assert!(angle_between(&pose.rotation, &target.rotation) <= 1e-5);
                    }
                    assert!(distance(&model, alt, &r.q) > 1e-4);
                }
            }
            let d: Vec<f64> = nearest.alternatives.iter().map(|a| distance(&model, a, &q0)).collect();
            assert!(d.iter().all(|x| *x >= dn - slack) && d.windows(2).all(|w| w[0] <= w[1] + slack), "{d:?}");
        }
    }
    println!("strictly better than the first (nearest, manipulability, limit margin): {strictly_better:?}");
    // The objectives choose: each found a better solution than the first one in some case.
    assert!(strictly_better.iter().all(|&k| k > 0), "{strictly_better:?}");
}

#[test]
fn objectives_search_the_whole_budget_and_report_the_others() {
    let model = robots::ur5().unwrap();
    let q = [0.4, -1.1, 1.3, -0.6, 1.2, 0.3];
    let target = model.fk(&mut model.data(), &q).unwrap();
    let options = IkOptions { max_restarts: 40, objective: IkObjective::Nearest, ..IkOptions::default() };
    let r = model.ik(&target, Some(&[0.0; 6]), &options).unwrap();
    assert!(r.success);
    assert_eq!(r.restarts, 40, "every attempt of the budget runs");
    // The UR5 has up to eight solutions (and more with its +-2 pi ranges); several are found.
    assert!(r.alternatives.len() >= 3, "{} alternatives", r.alternatives.len());
}
