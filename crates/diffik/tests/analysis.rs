//! Singularity analysis: closed forms, lost directions, kinds, names, the
//! search and the felt singularity on planar2, the spherical wrist and the
//! PUMA 560.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::f64::consts::PI;

use common::{cases, random_q, Rng, SEED};
use diffik::analysis::{
    felt_singularity, find_singularities, AnalysisOptions, Analyzer, FeltOptions, Posture, SearchOptions, Task,
};
use diffik::{robots, Error, Model, Reference, Report, SingularityKind};
use nalgebra::DMatrix;

fn report(m: &Model, q: &[f64], task: Task) -> Report {
    let mut d = m.data();
    m.analyze(&mut d, q, task).unwrap()
}

fn all_finite_or_inf(r: &Report) {
    assert!(r.singular_values.iter().all(|x| x.is_finite()));
    assert!(r.manipulability.is_finite());
    assert!(!r.condition_number.is_nan());
    assert!(r.lost_directions.iter().all(|x| x.is_finite()));
    assert!(r.dependent_joints.iter().all(|x| x.is_finite()));
    assert!(r.force_ellipsoid.lengths.iter().all(|x| !x.is_nan()));
}

fn wrapped(x: f64) -> f64 {
    (x + PI).rem_euclid(2.0 * PI) - PI
}

#[test]
fn planar2_closed_forms() {
    let (l1, l2) = (1.0, 0.7);
    let robot = robots::planar2(l1, l2).unwrap();
    let mut rng = Rng::new(SEED);
    for _ in 0..cases() {
        let q = [rng.uniform(-3.0, 3.0), rng.uniform(0.2, 2.9)];
        let r = report(&robot, &q, Task::Position);
        // the z row is dropped: a 2 x 2 J with det = l1 l2 sin(theta2)
        assert_eq!(r.rows, vec![0, 1]);
        assert_eq!(r.generic_rank, 2);
        assert_eq!(r.rank, 2);
        assert!((r.manipulability - l1 * l2 * q[1].sin().abs()).abs() < 1e-12);
        let s = &r.singular_values;
        assert!((r.condition_number - s[0] / s[1]).abs() < 1e-9 * r.condition_number);
        assert_eq!(r.kind, SingularityKind::Regular);
        assert!(r.lost_directions.ncols() == 0 && !r.near_singular && !r.singular);
        all_finite_or_inf(&r);
    }
}

#[test]
fn planar2_stretched_is_a_boundary_singularity_along_the_arm() {
    let (l1, l2) = (1.0, 0.7);
    let robot = robots::planar2(l1, l2).unwrap();
    let q = [0.4, 0.0];
    let r = report(&robot, &q, Task::Position);
    assert_eq!(r.rank, 1);
    assert!(r.singular && r.near_singular);
    assert_eq!(r.condition_number, f64::INFINITY);
    assert_eq!(r.manipulability, 0.0);
    assert_eq!(r.kind, SingularityKind::Boundary);
    assert_eq!(r.posture, Some(Posture::Stretched));
    assert_eq!(r.name, Some("elbow"));
    // lost direction: along the arm, (cos q1, sin q1, 0) up to sign
    let u = r.lost_directions.column(0);
    assert_eq!(u.len(), 3);
    assert!((u[0] * q[0].cos() + u[1] * q[0].sin()).abs() > 1.0 - 1e-12, "{u}");
    // dependent joints: l2 q1_dot + ... : J v = 0 with J's columns
    let v = r.dependent_joints.column(0);
    let mut data = robot.data();
    let j = robot.jacobian(&mut data, &q, Reference::World).unwrap().clone();
    assert!((j.rows(0, 2) * v).norm() < 1e-12);
    assert!((v.norm() - 1.0).abs() < 1e-12);
    let text = r.explain();
    assert!(text.contains("cannot move along the arm"), "{text}");
    assert!(text.contains("stretched"), "{text}");
    assert!(text.contains("Boundary"), "{text}");
    all_finite_or_inf(&r);
}

#[test]
fn planar2_folded_is_boundary_unless_the_tip_reaches_the_base() {
    let robot = robots::planar2(1.0, 0.6).unwrap();
    let r = report(&robot, &[-0.7, PI], Task::Position);
    assert_eq!(r.kind, SingularityKind::Boundary);
    assert_eq!(r.posture, Some(Posture::Folded));
    assert!(r.explain().contains("folded"));
    // l1 = l2: the folded tip sits on the base, inside the disc it can reach
    let robot = robots::planar2(1.0, 1.0).unwrap();
    let r = report(&robot, &[-0.7, PI], Task::Position);
    assert!(r.singular);
    assert_eq!(r.kind, SingularityKind::Internal);
}

#[test]
fn rank_tolerance_and_near_threshold() {
    let robot = robots::planar2(1.0, 1.0).unwrap();
    // sigma_min ~ sin(theta2) / 2.2: below 1e-10 sigma_max counts as lost rank
    let r = report(&robot, &[0.0, 1e-12], Task::Position);
    assert_eq!(r.rank, 1);
    assert_eq!(r.condition_number, f64::INFINITY);
    let r = report(&robot, &[0.0, 1e-6], Task::Position);
    assert_eq!(r.rank, 2);
    assert!(r.condition_number.is_finite() && r.condition_number > 1e6);
    assert!(!r.singular && r.near_singular);
    assert_eq!(r.kind, SingularityKind::Boundary);
    assert!(r.explain().contains("Near a singularity"));
    // beyond near * sigma_max: regular
    let r = report(&robot, &[0.0, 0.5], Task::Position);
    assert!(!r.near_singular);
    assert_eq!(r.kind, SingularityKind::Regular);
    // a stricter near threshold
    let opts = AnalysisOptions { near: 1e-8, ..Default::default() };
    let mut a = Analyzer::new(&robot, Task::Position, opts).unwrap();
    let r = a.analyze(&robot, &mut robot.data(), &[0.0, 1e-6]).unwrap();
    assert!(!r.near_singular);
}

#[test]
fn spherical_wrist_aligned_roll_axes() {
    let wrist = robots::spherical_wrist().unwrap();
    let mut rng = Rng::new(SEED ^ 1);
    for _ in 0..cases() {
        let q = rng.vec(3, -3.0, 3.0);
        let r = report(&wrist, &q, Task::Full);
        // position rows never move (tip at the centre): J_rot only, det = -sin(theta5)
        assert_eq!(r.rows, vec![3, 4, 5]);
        assert!((r.manipulability - q[1].sin().abs()).abs() < 1e-12);
    }
    let r = report(&wrist, &[0.3, 0.0, -0.8], Task::Full);
    assert!(r.singular);
    assert_eq!(r.rank, 2);
    assert_eq!(r.kind, SingularityKind::Internal);
    assert_eq!(r.name, Some("wrist"));
    assert_eq!(r.aligned.len(), 1);
    assert_eq!((r.aligned[0].first, r.aligned[0].second), (0, 2));
    // the lost direction is a rotation (6 task rows, linear part zero) normal to both axes
    let u = r.lost_directions.column(0);
    assert_eq!(u.len(), 6);
    assert!(u.rows(0, 3).norm() < 1e-12);
    let (s4, c4) = 0.3_f64.sin_cos();
    // axis of joint 5 after joint 4 (about y): (s4, 0, c4); joint 4 and 6 about y
    assert!(u[4].abs() < 1e-12 && (u[3] * s4 + u[5] * c4).abs() < 1e-12);
    // joints 1 and 3 turn against each other
    let v = r.dependent_joints.column(0);
    assert!((v[0] + v[2]).abs() < 1e-12 && v[1].abs() < 1e-12);
    let text = r.explain();
    assert!(text.contains("joint 1 (joint4)") && text.contains("joint 3 (joint6)"), "{text}");
    assert!(text.contains("1st and 3rd joint axes") && text.contains("are aligned"), "{text}");
    assert!(text.contains("first and third roll axes") && text.contains("joints 4 and 6"), "{text}");
    assert!(r.aligned[0].wrist_rolls);
    assert!(text.contains("Internal"), "{text}");
}

fn puma_elbow_angles() -> [f64; 2] {
    // d4 c3 - a3 s3 = 0 (RTB Puma560: a3 = 0.0203, d4 = 0.4318)
    let t = 0.4318_f64.atan2(0.0203);
    [-t, PI - t]
}

#[test]
fn puma_wrist_elbow_shoulder() {
    let puma = robots::puma560().unwrap();
    let mut rng = Rng::new(SEED ^ 2);
    for _ in 0..cases() {
        let mut q = rng.vec(6, -2.5, 2.5);
        // wrist: theta5 = 0
        q[4] = 0.0;
        let r = report(&puma, &q, Task::Full);
        assert!(r.singular, "{q:?}");
        assert_eq!(r.kind, SingularityKind::Internal, "{q:?}");
        assert_eq!(r.name, Some("wrist"), "{q:?}");
        assert!(r.explain().contains("joint 4 (joint4) and joint 6 (joint6)"));
    }
    let [stretched, folded] = puma_elbow_angles();
    let q = [0.3, 0.5, stretched, 0.2, 0.7, -0.4];
    let r = report(&puma, &q, Task::Full);
    assert!(r.singular);
    assert_eq!(r.kind, SingularityKind::Boundary);
    assert_eq!(r.posture, Some(Posture::Stretched));
    assert_eq!(r.name, Some("elbow"));
    // the shoulder offset d3 tilts the lost direction by atan(d3 / reach) off the arm
    let reach = (0.4318_f64 + 0.4318_f64.hypot(0.0203)).hypot(0.0);
    let tilt = (0.15005 / reach).atan();
    assert!((r.reach_angle().unwrap() - tilt).abs() < 0.02, "{:?} vs {tilt}", r.reach_angle());
    assert!(r.explain().contains("cannot move along the arm"));
    // folded: next to the shoulder singularity on this arm (see the module docs)
    let r = report(&puma, &[0.3, 0.5, folded, 0.2, 0.7, -0.4], Task::Full);
    assert!(r.singular);
    // shoulder: theta1 = 0, the tip in the plane x = 0 (through z0, parallel to z1)
    let mut data = puma.data();
    for t3 in [0.3, -0.9, 2.0] {
        let x = |t2: f64| puma.fk(&mut data.clone(), &[0.0, t2, t3, 0.4, 0.8, 0.1]).unwrap().translation.x;
        let (mut lo, mut hi) = (-PI, -PI);
        let mut t = -PI;
        while t < PI {
            if x(t) * x(t + 0.1) < 0.0 {
                (lo, hi) = (t, t + 0.1);
                break;
            }
            t += 0.1;
        }
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if x(lo) * x(mid) <= 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let q = [0.0, 0.5 * (lo + hi), t3, 0.4, 0.8, 0.1];
        let r = puma.analyze(&mut data, &q, Task::Full).unwrap();
        assert!(r.singular, "{q:?}: {:?}", r.singular_values);
        assert_eq!(r.kind, SingularityKind::Internal, "{q:?}");
        assert_eq!(r.name, Some("shoulder"), "{q:?}");
        // the lost translation is along the axis of joint 2 (the y axis at theta1 = 0)
        let u = r.lost_directions.column(0);
        assert!(u[1].abs() > 0.9, "{u}");
    }
    // q = 0 of the Robotics Toolbox (qz) has theta5 = 0: a wrist singularity
    let r = report(&puma, &[0.0; 6], Task::Full);
    assert!(r.singular && r.name == Some("wrist"));
}

#[test]
fn manipulability_and_parts_match_direct_computations() {
    let panda = robots::panda().unwrap();
    let mut data = panda.data();
    let mut a = Analyzer::new(&panda, Task::Full, AnalysisOptions::default()).unwrap();
    let mut rng = Rng::new(SEED ^ 4);
    for _ in 0..cases() {
        let q = random_q(&panda, &mut rng);
        let r = a.analyze(&panda, &mut data, &q).unwrap();
        let j: DMatrix<f64> =
            DMatrix::from_iterator(6, 7, panda.jacobian(&mut data, &q, Reference::World).unwrap().iter().copied());
        let det = (&j * j.transpose()).determinant();
        assert!((r.manipulability - det.sqrt()).abs() < 1e-9 * (1.0 + det.sqrt()));
        let svd = j.clone().svd(false, false).singular_values;
        for (x, y) in r.singular_values.iter().zip(svd.iter()) {
            assert!((x - y).abs() < 1e-10);
        }
        let tr = r.translational.as_ref().unwrap();
        let sv = j.rows(0, 3).into_owned().svd(false, false).singular_values;
        for (x, y) in tr.singular_values.iter().zip(sv.iter()) {
            assert!((x - y).abs() < 1e-10);
        }
        let rot = r.rotational.as_ref().unwrap();
        let sw = j.rows(3, 3).into_owned().svd(false, false).singular_values;
        for (x, y) in rot.singular_values.iter().zip(sw.iter()) {
            assert!((x - y).abs() < 1e-10);
        }
        assert!((tr.manipulability - sv.iter().product::<f64>()).abs() < 1e-10);
        // ellipsoids: orthonormal axes, J J^T u_i = sigma_i^2 u_i, dual lengths
        let ax = &r.velocity_ellipsoid.axes;
        assert!((ax.transpose() * ax - DMatrix::identity(6, 6)).norm() < 1e-9);
        for i in 0..6 {
            let s = r.velocity_ellipsoid.lengths[i];
            assert!((&j * j.transpose() * ax.column(i) - ax.column(i) * s * s).norm() < 1e-9);
            assert!((r.force_ellipsoid.lengths[i] * s - 1.0).abs() < 1e-9);
        }
        all_finite_or_inf(&r);
    }
}

#[test]
fn batch_equals_single_calls() {
    let puma = robots::puma560().unwrap();
    let qs = puma.random_configurations(100, 3).unwrap();
    let reports = puma.analyze_batch(&qs, Task::Position, AnalysisOptions::default()).unwrap();
    assert_eq!(reports.len(), 100);
    let mut data = puma.data();
    for (q, r) in qs.chunks(6).zip(&reports) {
        let single = puma.analyze(&mut data, q, Task::Position).unwrap();
        assert_eq!(&single, r);
    }
    assert!(puma.analyze_batch(&[], Task::Full, AnalysisOptions::default()).unwrap().is_empty());
}

#[test]
fn bad_input_is_a_clear_error() {
    let puma = robots::puma560().unwrap();
    let mut data = puma.data();
    let e = puma.analyze(&mut data, &[0.0; 5], Task::Full).unwrap_err();
    assert!(matches!(e, Error::SizeMismatch { expected: 6, got: 5, .. }), "{e}");
    let e = puma.analyze(&mut data, &[0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0], Task::Full).unwrap_err();
    assert!(matches!(e, Error::NonFinite { .. }), "{e}");
    let e = Task::from_mask(&[false; 6]).unwrap_err();
    assert!(e.to_string().contains("selects no rows"), "{e}");
    let e = Task::from_mask(&[true; 5]).unwrap_err();
    assert!(matches!(e, Error::SizeMismatch { expected: 6, got: 5, .. }), "{e}");
    let e = Task::parse("elbow").unwrap_err();
    assert!(e.to_string().contains("position"), "{e}");
    let wrist = robots::spherical_wrist().unwrap();
    let e = wrist.analyze(&mut wrist.data(), &[0.0; 3], Task::Position).unwrap_err();
    assert!(e.to_string().contains("cannot move its tip"), "{e}");
    let e = Analyzer::new(&puma, Task::Full, AnalysisOptions { near: 0.0, ..Default::default() }).unwrap_err();
    assert!(e.to_string().contains("near"), "{e}");
    let e = Analyzer::new(&puma, Task::Full, AnalysisOptions { rcond: 1.5, ..Default::default() }).unwrap_err();
    assert!(e.to_string().contains("rcond"), "{e}");
    let e = find_singularities(&puma, &SearchOptions { starts: 0, ..Default::default() }).unwrap_err();
    assert!(e.to_string().contains("start"), "{e}");
    let e = felt_singularity(&puma, &[0.0; 6], &FeltOptions::new(9)).unwrap_err();
    assert!(e.to_string().contains("joint index"), "{e}");
    let mut a = Analyzer::new(&puma, Task::Full, AnalysisOptions::default()).unwrap();
    let e = a.analyze(&wrist, &mut wrist.data(), &[0.0; 3]).unwrap_err();
    assert!(e.to_string().contains("make one for spherical_wrist"), "{e}");
}

#[test]
fn masks_pick_rows() {
    let panda = robots::panda().unwrap();
    let q = panda.neutral();
    let r = report(&panda, &q, Task::from_mask(&[true, true, true, false, false, true]).unwrap());
    assert_eq!(r.rows, vec![0, 1, 2, 5]);
    assert_eq!(r.singular_values.len(), 4);
    assert_eq!(r.velocity_ellipsoid.axes.nrows(), 4);
    let r = report(&panda, &q, Task::Orientation);
    assert!(r.translational.is_none() && r.rotational.is_some());
}

#[test]
fn search_finds_the_planar_and_wrist_singularities() {
    let planar = robots::planar2(1.0, 0.6).unwrap();
    let found = find_singularities(&planar, &SearchOptions { task: Task::Position, ..Default::default() }).unwrap();
    assert_eq!(found.len(), 2, "{:?}", found.iter().map(|r| r.q.as_slice().to_vec()).collect::<Vec<_>>());
    let mut t2: Vec<f64> = found.iter().map(|r| wrapped(r.q[1]).abs()).collect();
    t2.sort_by(f64::total_cmp);
    assert!(t2[0] < 1e-6 && (t2[1] - PI).abs() < 1e-6, "{t2:?}");
    assert!(found.iter().all(|r| r.singular && r.kind == SingularityKind::Boundary));

    let wrist = robots::spherical_wrist().unwrap();
    let found = find_singularities(&wrist, &SearchOptions::default()).unwrap();
    assert!(found.iter().any(|r| wrapped(r.q[1]).abs() < 1e-6), "{found:?}");
    assert!(found.iter().all(|r| r.name == Some("wrist") && r.kind == SingularityKind::Internal));
    // same seed, same answer
    let again = find_singularities(&wrist, &SearchOptions::default()).unwrap();
    assert_eq!(found, again);
}

#[test]
fn search_finds_the_three_puma_singularities() {
    let puma = robots::puma560().unwrap();
    let found = find_singularities(&puma, &SearchOptions::default()).unwrap();
    let names: Vec<Option<&str>> = found.iter().map(|r| r.name).collect();
    for name in ["wrist", "elbow", "shoulder"] {
        assert!(names.contains(&Some(name)), "{names:?}");
    }
    for r in &found {
        assert!(r.singular);
        match r.name {
            Some("wrist") => assert!(wrapped(r.q[4]).abs() < 1e-6 || (wrapped(r.q[4]).abs() - PI).abs() < 1e-6),
            Some("elbow") => {
                assert!(puma_elbow_angles().iter().any(|t| wrapped(r.q[2] - t).abs() < 1e-6), "{}", r.q);
                assert_eq!(r.kind, SingularityKind::Boundary);
            }
            Some("shoulder") => assert_eq!(r.kind, SingularityKind::Internal),
            _ => {}
        }
    }
}

#[test]
fn felt_singularity_grows_like_one_over_distance_and_dls_stays_bounded() {
    let planar = robots::planar2(1.0, 1.0).unwrap();
    let mut opts = FeltOptions::new(1);
    opts.task = Task::Position;
    let felt = felt_singularity(&planar, &[0.3, 0.0], &opts).unwrap();
    assert_eq!(felt.distance.len(), 41);
    for i in 0..felt.distance.len() {
        let d = felt.distance[i];
        assert!(felt.dls_rate[i] <= felt.dls_bound + 1e-12);
        if d < 1e-2 {
            // |J^+ u| d -> sigma_max / (l1 l2) = sqrt(5) for l1 = l2 = 1 (sigma_min sigma_max = l1 l2 sin d)
            let c = felt.pinv_rate[i] * d;
            assert!((c - 5f64.sqrt()).abs() < 0.01, "d = {d}: {c}");
        }
    }
    assert!(felt.pinv_rate[0] > 1e3 && felt.dls_rate[0] < 20.0);
    // the wrist along theta5
    let wrist = robots::spherical_wrist().unwrap();
    let felt = felt_singularity(&wrist, &[0.2, 0.0, 0.1], &FeltOptions::new(1)).unwrap();
    for i in 0..felt.distance.len() {
        let d = felt.distance[i];
        if d < 1e-2 {
            // sigma_min = sin(theta5) / (sigma_max sigma_mid), sigma_max -> sqrt(2) and sigma_mid -> 1
            assert!((felt.pinv_rate[i] * d.sin() - 2f64.sqrt()).abs() < 1e-2, "{}", felt.pinv_rate[i]);
        }
        assert!(felt.dls_rate[i] <= felt.dls_bound + 1e-12);
    }
    // at the singular pose itself the pinv rate is infinite, not NaN
    let mut opts = FeltOptions::new(1);
    opts.distances = vec![0.0, 0.1];
    let felt = felt_singularity(&wrist, &[0.2, 0.0, 0.1], &opts).unwrap();
    assert_eq!(felt.pinv_rate[0], f64::INFINITY);
    assert_eq!(felt.worst_rate[0], f64::INFINITY);
    assert!(felt.dls_rate[0].is_finite());
}

#[test]
fn coaxial_joints_of_a_planar_arm_are_internal_but_not_a_wrist() {
    // planar 3-link with l1 = l2 folded at theta2 = pi: joint 3's axis is joint 1's
    let arm = robots::planar3(1.0, 1.0, 0.5).unwrap();
    let r = report(&arm, &[0.4, PI, 0.7], Task::Full);
    assert!(r.singular);
    assert_eq!(r.kind, SingularityKind::Internal);
    assert_eq!(r.aligned.len(), 1);
    assert_eq!((r.aligned[0].first, r.aligned[0].second), (0, 2));
    assert!(!r.aligned[0].wrist_rolls);
    assert_eq!(r.name, None);
    assert!(r.explain().contains("1st and 3rd joint axes"));
}

#[test]
fn lost_pairs_satisfy_the_svd_relations_near_singularities() {
    // at random poses close to the PUMA's wrist singularity and the planar arm's
    // stretched pose: J v = sigma u, J^T u = sigma v, unit vectors, sigma small
    let puma = robots::puma560().unwrap();
    let planar = robots::planar2(1.0, 0.7).unwrap();
    let mut rng = Rng::new(SEED ^ 5);
    for _ in 0..cases() {
        let mut q = rng.vec(6, -2.5, 2.5);
        q[4] = rng.uniform(-1e-3, 1e-3);
        let p = [rng.uniform(-3.0, 3.0), rng.uniform(-1e-3, 1e-3)];
        for (m, q, task) in [(&puma, q.as_slice(), Task::Full), (&planar, &p[..], Task::Position)] {
            let r = report(m, q, task);
            assert!(r.near_singular, "{q:?}");
            let mut data = m.data();
            let j6 = m.jacobian(&mut data, q, Reference::World).unwrap().clone();
            let rows: Vec<usize> = task.rows();
            let j = j6.select_rows(&rows);
            for c in 0..r.lost_directions.ncols() {
                let (u, v, s) = (r.lost_directions.column(c), r.dependent_joints.column(c), r.lost_singular_values[c]);
                assert!((u.norm() - 1.0).abs() < 1e-9 && (v.norm() - 1.0).abs() < 1e-9);
                assert!((&j * v - u * s).norm() < 1e-9, "{q:?}");
                assert!((j.transpose() * u - v * s).norm() < 1e-9, "{q:?}");
            }
            assert_ne!(r.kind, SingularityKind::Regular);
        }
    }
}
