//! Singularity analysis of the Panda: one reused `Analyzer` (the hot path),
//! `Model::analyze` (which samples the generic rank each call), and the
//! statics helpers.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use diffik::analysis::{AnalysisOptions, Analyzer, Task};
use diffik::statics::{self, WrenchSolver, NEAR_SINGULAR_RCOND};
use diffik::{robots, Reference};

fn bench_analysis(c: &mut Criterion) {
    let Ok(panda) = robots::panda() else { return };
    let mut data = panda.data();
    let q = vec![0.1, -0.3, 0.2, -1.8, 0.1, 1.6, 0.7];
    let Ok(mut analyzer) = Analyzer::new(&panda, Task::Full, AnalysisOptions::default()) else { return };
    c.bench_function("analyze_panda", |b| b.iter(|| analyzer.analyze(&panda, &mut data, black_box(&q))));
    c.bench_function("analyze_panda_new_analyzer", |b| b.iter(|| panda.analyze(&mut data, black_box(&q), Task::Full)));
    let Ok(j) = panda.jacobian(&mut data, &q, Reference::World).cloned() else { return };
    let w = [1.0, -2.0, 3.0, 0.1, 0.2, -0.3];
    let mut tau = [0.0; 7];
    c.bench_function("joint_torques_panda", |b| b.iter(|| statics::joint_torques(black_box(&j), &w, &mut tau)));
    let t = [1.0, 2.0, 0.5, -1.0, 0.3, 0.2, 0.1];
    c.bench_function("tip_wrench_pinv_panda", |b| {
        b.iter(|| statics::tip_wrench(black_box(&j), &t, WrenchSolver::default(), NEAR_SINGULAR_RCOND))
    });
}

criterion_group!(benches, bench_analysis);
criterion_main!(benches);
