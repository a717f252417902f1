//! One whole-body QP step on Talos (example-robot-data's talos_reduced.urdf
//! on a free flyer, nq = 39, nv = 38, half sitting), the problem of
//! benchmarks/wholebody.py: both hands on targets moving along small
//! circles (frame tasks, cost 1, gain 5/s), both soles fixed (equalities,
//! drift gain 0.5), the centre of mass held (cost 10, gain 2/s), a light
//! posture task on the actuated joints, position and velocity limits,
//! dt = 0.01 s. The configurations are those of a closed loop along the
//! path, stepped through in order (the controller sees the configurations
//! it produced). Without example-robot-data (or `DIFFIK_ROBOT_DATA`) the
//! bench says so and does nothing.
//!
//! `cargo bench -p diffik --bench wholebody` (criterion); with
//! `-- --loop N` it instead runs N steps in a plain loop and prints the
//! mean, for `perf record`.

use std::hint::black_box;
use std::path::PathBuf;
use std::sync::Arc;

use criterion::{criterion_group, Criterion};
use diffik::control::{
    ComTask, Controller, FixedFrame, FrameTask, QpConstraints, QpController, QpLimit, QpOptions, QpTask, TaskTarget,
};
use diffik::{FloatingBase, Model, UrdfOptions, SE3};
use nalgebra::{Vector3, Vector6};

const ERD: &str = "cmeel.prefix/share/example-robot-data/robots";
const DT: f64 = 0.01;
const STEPS: usize = 300;

fn talos() -> Option<Arc<Model>> {
    let mut roots: Vec<PathBuf> =
        std::env::var_os("DIFFIK_ROBOT_DATA").map(|v| std::env::split_paths(&v).collect()).unwrap_or_default();
    let script = "import site; print('\\n'.join(site.getsitepackages() + [site.getusersitepackages()]))";
    if let Ok(out) = std::process::Command::new("python3").args(["-c", script]).output() {
        roots.extend(String::from_utf8_lossy(&out.stdout).lines().map(PathBuf::from));
    }
    let rel = "talos_data/robots/talos_reduced.urdf";
    let path = roots.into_iter().map(|r| r.join(ERD).join(rel)).find(|p| p.is_file())?;
    let options = UrdfOptions { floating_base: Some(FloatingBase::Free), ..UrdfOptions::default() };
    Model::from_urdf_file(path, &options).ok().map(Arc::new)
}

/// talos.srdf's `half_sitting` (example-robot-data's talos_data/srdf).
fn stance(m: &Model) -> Option<Vec<f64>> {
    const HALF_SITTING: [(&str, f64); 30] = [
        ("arm_left_1_joint", 0.25847),
        ("arm_left_2_joint", 0.173046),
        ("arm_left_3_joint", -0.0002),
        ("arm_left_4_joint", -0.525366),
        ("arm_left_5_joint", 0.0),
        ("arm_left_6_joint", 0.0),
        ("arm_left_7_joint", 0.1),
        ("arm_right_1_joint", -0.25847),
        ("arm_right_2_joint", -0.173046),
        ("arm_right_3_joint", 0.0002),
        ("arm_right_4_joint", -0.525366),
        ("arm_right_5_joint", 0.0),
        ("arm_right_6_joint", 0.0),
        ("arm_right_7_joint", 0.1),
        ("head_1_joint", 0.0),
        ("head_2_joint", 0.0),
        ("leg_left_1_joint", 0.0),
        ("leg_left_2_joint", 0.0),
        ("leg_left_3_joint", -0.411354),
        ("leg_left_4_joint", 0.859395),
        ("leg_left_5_joint", -0.448041),
        ("leg_left_6_joint", -0.001708),
        ("leg_right_1_joint", 0.0),
        ("leg_right_2_joint", 0.0),
        ("leg_right_3_joint", -0.411354),
        ("leg_right_4_joint", 0.859395),
        ("leg_right_5_joint", -0.448041),
        ("leg_right_6_joint", -0.001708),
        ("torso_1_joint", 0.0),
        ("torso_2_joint", 0.006761),
    ];
    let mut q = m.neutral();
    q[2] = 1.01927;
    for (name, v) in HALF_SITTING {
        let j = m.joint_id(name).ok()?;
        q[m.idx_q(j)?] = v;
    }
    Some(q)
}

struct Problem {
    qp: QpController,
    samples: Vec<(Vec<f64>, [SE3; 2])>,
}

fn problem() -> Option<Problem> {
    let m = talos()?;
    let q0 = stance(&m)?;
    let hands = [m.frame_id("gripper_left_base_link").ok()?, m.frame_id("gripper_right_base_link").ok()?];
    let feet = [m.frame_id("left_sole_link").ok()?, m.frame_id("right_sole_link").ok()?];
    let start: Vec<SE3> = hands.iter().map(|&h| m.fk_frame(&mut m.data(), &q0, h)).collect::<Result<_, _>>().ok()?;
    let actuated: Vec<&str> = m.joints().iter().skip(1).map(|j| j.name.as_str()).collect();
    let build = || -> Option<QpController> {
        let hand = |k: usize| QpTask::Frame { task: FrameTask::new(hands[k], start[k], 5.0), cost: [1.0; 6] };
        let options = QpOptions {
            levels: vec![vec![
                hand(0),
                hand(1),
                QpTask::Com(ComTask::new(10.0, 2.0)),
                QpTask::posture_of(&m, &actuated, q0.clone(), 1e-3, 1.0).ok()?,
            ]],
            limits: QpLimit::defaults(&m),
            damping: 1e-6,
            collision: None,
        };
        let fixed = feet.iter().map(|&f| FixedFrame { gain: 0.5, ..FixedFrame::new(f) }).collect();
        QpController::with_constraints(m.clone(), options, QpConstraints { fixed, support: None }).ok()
    };
    let mut qp = build()?;
    let mut q = q0.clone();
    let mut samples = Vec::with_capacity(STEPS);
    for k in 0..STEPS {
        let a = 2.0 * std::f64::consts::PI * k as f64 / STEPS as f64;
        let targets = [0, 1].map(|h| {
            let mut t = start[h];
            t.translation += Vector3::new(0.05, 0.0, 0.03) + 0.03 * Vector3::new(a.cos() - 1.0, 0.0, a.sin());
            t
        });
        samples.push((q.clone(), targets));
        for (h, t) in targets.iter().enumerate() {
            qp.set_target_of(h, TaskTarget::Pose(*t, Vector6::zeros())).ok()?;
        }
        let v: Vec<f64> = qp.step(&q, DT).ok()?.as_slice().iter().map(|x| x * DT).collect();
        q = m.integrate(&q, &v).ok()?;
    }
    Some(Problem { qp: build()?, samples })
}

fn one(p: &mut Problem, i: usize) -> f64 {
    let (q, targets) = &p.samples[i % p.samples.len()];
    for (h, t) in targets.iter().enumerate() {
        let _ = p.qp.set_target_of(h, TaskTarget::Pose(*t, Vector6::zeros()));
    }
    p.qp.step(black_box(q), DT).map(|v| v[0]).unwrap_or(f64::NAN)
}

fn bench_wholebody(c: &mut Criterion) {
    let Some(mut p) = problem() else {
        println!("skipped: talos_reduced.urdf not found (pip install example-robot-data, or set DIFFIK_ROBOT_DATA)");
        return;
    };
    let mut i = 0;
    c.bench_function("qp_talos_wholebody", |b| {
        b.iter(|| {
            i += 1;
            black_box(one(&mut p, i))
        })
    });
}

criterion_group!(benches, bench_wholebody);

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(k) = args.iter().position(|a| a == "--loop") {
        let n: usize = args.get(k + 1).and_then(|s| s.parse().ok()).unwrap_or(100_000);
        let Some(mut p) = problem() else {
            println!("skipped: talos_reduced.urdf not found");
            return;
        };
        let t0 = std::time::Instant::now();
        let mut sum = 0.0;
        for i in 0..n {
            sum += one(&mut p, i);
        }
        println!("{n} steps: {:.2} us per step ({sum:.3})", t0.elapsed().as_secs_f64() * 1e6 / n as f64);
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
