//! Forward kinematics and Jacobians of the Panda: single queries and a
//! batch of 100,000 configurations; and of three whole robots of
//! example-robot-data when installed (Talos, a humanoid on a free-flyer;
//! Solo12, a quadruped on a free-flyer; the Allegro right hand): every
//! joint, every frame, one frame and its Jacobian, the centre of mass with
//! its Jacobian, a relative Jacobian, the four end frames over a batch.
//!
//! `cargo bench -p diffik --bench kinematics -- --warm-up-time 1 --measurement-time 3`
//!
//! The robot files are looked for under `DIFFIK_ROBOT_DATA` (a path list),
//! then Python's site-packages; a robot not found is skipped, saying so.

#![allow(clippy::expect_used, clippy::unwrap_used)]

use std::hint::black_box;

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use diffik::{robots, FloatingBase, Model, Reference, UrdfOptions, SE3};
use nalgebra::{Matrix3xX, Matrix6xX};

const BATCH: usize = 100_000;

fn single(c: &mut Criterion) {
    let panda = robots::panda().expect("built-in Panda");
    let mut data = panda.data();
    let q = panda.random_configurations(1, 42).unwrap();
    let tip = panda.tip();
    let mut group = c.benchmark_group("panda");

    group.bench_function("fk", |b| b.iter(|| panda.fk(&mut data, black_box(&q)).expect("fk").translation));
    group.bench_function("fk_world_jacobian", |b| {
        b.iter(|| {
            let j = panda.jacobian(&mut data, black_box(&q), Reference::World).expect("jacobian")[(0, 0)];
            let pose = panda.frame_pose(&data, tip).expect("pose");
            (pose.translation, j)
        })
    });
    group.bench_function("fk_then_world_jacobian", |b| {
        b.iter(|| {
            let pose = panda.fk(&mut data, black_box(&q)).expect("fk");
            let j = panda.jacobian(&mut data, black_box(&q), Reference::World).expect("jacobian")[(0, 0)];
            (pose.translation, j)
        })
    });
    for (name, reference) in
        [("jacobian_world", Reference::World), ("jacobian_body", Reference::Body), ("jacobian_space", Reference::Space)]
    {
        group.bench_function(name, |b| {
            b.iter(|| panda.jacobian(&mut data, black_box(&q), reference).expect("jacobian")[(0, 0)])
        });
    }
    group.finish();
}

fn batch(c: &mut Criterion) {
    let panda = robots::panda().expect("built-in Panda");
    let qs = panda.random_configurations(BATCH, 7).unwrap();
    let mut poses = vec![0.0; BATCH * 16];
    let mut jacobians = vec![0.0; BATCH * 6 * panda.nv()];
    let mut group = c.benchmark_group("panda_batch");
    group.throughput(Throughput::Elements(BATCH as u64));
    group.sample_size(20);
    group.bench_function("fk_jacobian_batch_100k", |b| {
        b.iter(|| {
            panda
                .fk_jacobian_batch(black_box(&qs), panda.tip(), Reference::World, &mut poses, &mut jacobians)
                .expect("batch");
            jacobians[0]
        })
    });
    group.bench_function("fk_batch_100k", |b| {
        b.iter(|| {
            panda.fk_batch(black_box(&qs), panda.tip(), &mut poses).expect("batch");
            poses[0]
        })
    });
    group.finish();
}

const ERD: &str = "cmeel.prefix/share/example-robot-data/robots";
const TREE_BATCH: usize = 10_000;

/// A whole robot of example-robot-data: its group name, file, base, the
/// frame whose Jacobian is timed and the four end frames a task tracks.
struct Tree {
    name: &'static str,
    file: &'static str,
    base: Option<FloatingBase>,
    jacobian_frame: &'static str,
    ends: [&'static str; 4],
}

const TREES: [Tree; 3] = [
    Tree {
        name: "talos",
        file: "talos_data/robots/talos_reduced.urdf",
        base: Some(FloatingBase::Free),
        jacobian_frame: "left_sole_link",
        ends: ["left_sole_link", "right_sole_link", "gripper_left_base_link", "gripper_right_base_link"],
    },
    Tree {
        name: "solo12",
        file: "solo_description/robots/solo12.urdf",
        base: Some(FloatingBase::Free),
        jacobian_frame: "FL_FOOT",
        ends: ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"],
    },
    Tree {
        name: "allegro",
        file: "allegro_hand_description/urdf/allegro_right_hand.urdf",
        base: None,
        jacobian_frame: "link_3.0_tip",
        ends: ["link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip"],
    },
];

/// `relative` under example-robot-data in `DIFFIK_ROBOT_DATA` or one of
/// Python's site-packages.
fn find_robot_file(relative: &str) -> Option<PathBuf> {
    let mut roots: Vec<PathBuf> =
        std::env::var_os("DIFFIK_ROBOT_DATA").map(|v| std::env::split_paths(&v).collect()).unwrap_or_default();
    let script = "import site; print('\\n'.join(site.getsitepackages() + [site.getusersitepackages()]))";
    if let Ok(out) = std::process::Command::new("python3").args(["-c", script]).output() {
        roots.extend(String::from_utf8_lossy(&out.stdout).lines().map(PathBuf::from));
    }
    roots.into_iter().map(|r| r.join(ERD).join(relative)).find(|p| p.is_file())
}

/// Per tree: every joint's placement, every frame, one frame, one frame's
/// world Jacobian, the centre of mass with its Jacobian, a relative
/// Jacobian (the second end frame in the first), and the four end frames
/// over a batch (all cores).
fn trees(c: &mut Criterion) {
    for tree in &TREES {
        let Some(path) = find_robot_file(tree.file) else {
            println!(
                "{}: skipped, {} not found (pip install example-robot-data, or set DIFFIK_ROBOT_DATA)",
                tree.name, tree.file
            );
            continue;
        };
        let options = UrdfOptions { floating_base: tree.base, ..Default::default() };
        let model = Model::from_urdf_file(&path, &options).expect("the robot loads");
        let mut data = model.data();
        let q = model.random_configurations(1, 42).unwrap();
        let frame = model.frame_id(tree.jacobian_frame).expect("the Jacobian's frame");
        let ends: Vec<_> = tree.ends.iter().map(|f| model.frame_id(f).expect("an end frame")).collect();
        let mut all: Vec<SE3> = Vec::with_capacity(model.frames().len());
        let mut com_j = Matrix3xX::zeros(model.nv());
        let mut rel_j = Matrix6xX::zeros(model.nv());
        let mut group = c.benchmark_group(tree.name);
        group.bench_function("fk_every_joint", |b| {
            b.iter(|| {
                model.forward_kinematics(&mut data, black_box(&q)).expect("fk");
                model.frame_pose(&data, frame).expect("pose").translation
            })
        });
        group.bench_function("fk_all_frames", |b| {
            b.iter(|| {
                model.fk_all(&mut data, black_box(&q), &mut all).expect("fk_all");
                all[all.len() - 1].translation
            })
        });
        group.bench_function("fk_one_frame", |b| {
            b.iter(|| model.fk_frame(&mut data, black_box(&q), frame).expect("fk").translation)
        });
        group.bench_function("jacobian_world", |b| {
            b.iter(|| {
                model.frame_jacobian(&mut data, black_box(&q), frame, Reference::World).expect("jacobian")[(0, 0)]
            })
        });
        if model.mass() > 0.0 {
            group.bench_function("com_and_jacobian", |b| {
                b.iter(|| model.com_jacobian(&mut data, black_box(&q), &mut com_j).expect("com"))
            });
        }
        group.bench_function("relative_jacobian", |b| {
            b.iter(|| {
                model
                    .relative_jacobian(&mut data, black_box(&q), ends[1], ends[0], &mut rel_j)
                    .expect("relative")
                    .translation
            })
        });
        group.finish();

        let qs = model.random_configurations(TREE_BATCH, 7).unwrap();
        let mut poses = vec![0.0; TREE_BATCH * 16];
        let mut group = c.benchmark_group(format!("{}_batch", tree.name));
        group.throughput(Throughput::Elements(TREE_BATCH as u64));
        group.sample_size(20);
        group.bench_function("fk_four_end_frames_batch_10k", |b| {
            b.iter(|| {
                for &end in &ends {
                    model.fk_batch(black_box(&qs), end, &mut poses).expect("batch");
                }
                poses[0]
            })
        });
        group.finish();
    }
}

criterion_group!(benches, single, batch, trees);
criterion_main!(benches);
