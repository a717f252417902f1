//! Batched forward kinematics and Jacobians equal the single calls, on the
//! calling thread (small batches) and in parallel (large ones).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{random_q, Rng, SEED};
use diffik::{robots, FrameId, Model, Reference};

/// Batch sizes on both sides of the parallel threshold (256).
const SIZES: [usize; 6] = [1, 2, 17, 255, 256, 1031];

fn random_batch(model: &Model, n: usize, rng: &mut Rng) -> Vec<f64> {
    (0..n).flat_map(|_| random_q(model, rng)).collect()
}

/// The single-call pose of `frame` as a row-major 4x4.
fn single_pose(model: &Model, q: &[f64], frame: FrameId) -> [f64; 16] {
    let mut data = model.data();
    let t = model.fk_frame(&mut data, q, frame).unwrap();
    let mut out = [0.0; 16];
    for r in 0..3 {
        for c in 0..3 {
            out[4 * r + c] = t.rotation[(r, c)];
        }
        out[4 * r + 3] = t.translation[r];
    }
    out[15] = 1.0;
    out
}

/// The single-call Jacobian of `frame`, row-major 6 x nv.
fn single_jacobian(model: &Model, q: &[f64], frame: FrameId, reference: Reference) -> Vec<f64> {
    let mut data = model.data();
    let j = model.frame_jacobian(&mut data, q, frame, reference).unwrap();
    (0..6).flat_map(|r| (0..j.ncols()).map(move |c| (r, c))).map(|(r, c)| j[(r, c)]).collect()
}

fn frames_to_check(model: &Model) -> Vec<FrameId> {
    let mut frames = vec![model.tip(), model.base()];
    if model.frames().len() > 3 {
        frames.push(model.frame_id(&model.frames()[2].name).unwrap());
    }
    frames
}

#[test]
fn batches_equal_single_calls() {
    let mut rng = Rng::new(SEED);
    for model in [robots::panda().unwrap(), robots::ur5().unwrap(), robots::planar3(0.5, 0.4, 0.3).unwrap()] {
        let (nq, nv) = (model.nq(), model.nv());
        for n in SIZES {
            let qs = random_batch(&model, n, &mut rng);
            for frame in frames_to_check(&model) {
                let mut poses = vec![f64::NAN; n * 16];
                model.fk_batch(&qs, frame, &mut poses).unwrap();
                for reference in [Reference::World, Reference::Body, Reference::Space] {
                    let mut jacs = vec![f64::NAN; n * 6 * nv];
                    model.jacobian_batch(&qs, frame, reference, &mut jacs).unwrap();
                    let mut poses2 = vec![f64::NAN; n * 16];
                    let mut jacs2 = vec![f64::NAN; n * 6 * nv];
                    model.fk_jacobian_batch(&qs, frame, reference, &mut poses2, &mut jacs2).unwrap();
                    for (i, q) in qs.chunks(nq).enumerate() {
                        let what = format!("{} n = {n} item {i} frame {} {reference:?}", model.name(), frame.index());
                        let pose = single_pose(&model, q, frame);
                        let jac = single_jacobian(&model, q, frame, reference);
                        // Same arithmetic, so bit-for-bit equal.
                        assert_eq!(&poses[16 * i..16 * (i + 1)], &pose[..], "{what}: fk_batch");
                        assert_eq!(&poses2[16 * i..16 * (i + 1)], &pose[..], "{what}: fk_jacobian_batch pose");
                        assert_eq!(&jacs[6 * nv * i..6 * nv * (i + 1)], &jac[..], "{what}: jacobian_batch");
                        assert_eq!(&jacs2[6 * nv * i..6 * nv * (i + 1)], &jac[..], "{what}: fk_jacobian_batch");
                    }
                }
            }
        }
    }
}

#[test]
fn batch_jacobians_are_row_major_six_by_nv() {
    let model = robots::planar2(1.0, 1.0).unwrap();
    let qs = [0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0];
    let mut jacs = [0.0; 2 * 12];
    model.jacobian_batch(&qs, model.tip(), Reference::World, &mut jacs).unwrap();
    // Stretched along x: v_y row is (l1 + l2, l2), w_z row is (1, 1).
    assert_eq!(&jacs[2..4], &[2.0, 1.0]);
    assert_eq!(&jacs[10..12], &[1.0, 1.0]);
    assert!(jacs[0..2].iter().all(|x| x.abs() < 1e-15));
    // Pointing along y: v_x row is (-2, -1).
    assert!((jacs[12] + 2.0).abs() < 1e-15 && (jacs[13] + 1.0).abs() < 1e-15);
    let mut poses = [0.0; 2 * 16];
    model.fk_batch(&qs, model.tip(), &mut poses).unwrap();
    assert_eq!(&poses[12..16], &[0.0, 0.0, 0.0, 1.0]);
    assert_eq!(poses[3], 2.0);
    assert!((poses[16 + 7] - 2.0).abs() < 1e-15, "second item's y translation");
}

#[test]
fn empty_batches_are_fine() {
    let model = robots::panda().unwrap();
    assert_eq!(model.check_batch(&[]).unwrap(), 0);
    model.fk_batch(&[], model.tip(), &mut []).unwrap();
    model.jacobian_batch(&[], model.tip(), Reference::World, &mut []).unwrap();
    model.fk_jacobian_batch(&[], model.tip(), Reference::Body, &mut [], &mut []).unwrap();
}

#[test]
fn batch_check_counts_configurations() {
    let model = robots::ur5().unwrap();
    let qs = model.random_configurations(300, 3).unwrap();
    assert_eq!(qs.len(), 300 * 6);
    assert_eq!(model.check_batch(&qs).unwrap(), 300);
    assert!(qs.chunks(6).all(|q| model.within_limits(q)));
    // Deterministic in the seed.
    assert_eq!(qs, model.random_configurations(300, 3).unwrap());
    assert_ne!(qs, model.random_configurations(300, 4).unwrap());
}

#[test]
fn a_model_is_shared_between_threads() {
    let model = robots::iiwa14().unwrap();
    let mut rng = Rng::new(SEED ^ 1);
    let qs = random_batch(&model, 64, &mut rng);
    let expected: Vec<[f64; 16]> = qs.chunks(7).map(|q| single_pose(&model, q, model.tip())).collect();
    std::thread::scope(|s| {
        for t in 0..4 {
            let (model, qs, expected) = (&model, &qs, &expected);
            s.spawn(move || {
                let mut data = model.data();
                for (i, q) in qs.chunks(7).enumerate().skip(t) {
                    let pose = model.fk(&mut data, q).unwrap();
                    assert_eq!(pose.translation[2], expected[i][11]);
                }
            });
        }
    });
}
