//! Several targets on whole robots (`Model::ik_targets`): Talos on a free
//! flyer with both hands to targets and its feet held, Solo12's body moved
//! over its four held feet, Baxter's two hands, the Allegro hand's four
//! fingertips (positions only). Targets come from forward kinematics of
//! configurations that satisfy the fixed frames, so they are reachable;
//! every converged answer is checked by forward kinematics, the fixed
//! frames, the limits and the base quaternion independently of the solver.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::whole::{frame, load, pose, quaternion_defect, with_joints, within_limits};
use common::{cases, Rng, SEED};
use diffik::ik::pose_error;
use diffik::ik::targets::{FixedFrame, Mask, MultiIkOptions, TargetSpec};
use diffik::{Error, FloatingBase, FrameId, Model, Reference, SE3};
use nalgebra::{DMatrix, DVector};

/// Random joint motion that keeps `fixed` (with their masks) where they are at `q0`: steps in the null
/// space of their Jacobian, each followed by Newton corrections; `None` if it leaves the limits or the
/// correction does not get the drift below 1e-12.
fn walk_on_constraints(m: &Model, q0: &[f64], fixed: &[FixedFrame], steps: usize, rng: &mut Rng) -> Option<Vec<f64>> {
    let mut data = m.data();
    let goals: Vec<SE3> = fixed.iter().map(|f| pose(m, q0, f.frame)).collect();
    let rows: Vec<(usize, usize)> =
        fixed.iter().enumerate().flat_map(|(k, f)| (0..6).filter(|&r| f.mask.0[r]).map(move |r| (k, r))).collect();
    let system = |q: &[f64], data: &mut diffik::Data| {
        let mut j = DMatrix::zeros(rows.len(), m.nv());
        let mut e = DVector::zeros(rows.len());
        for (k, f) in fixed.iter().enumerate() {
            let jf = m.frame_jacobian(data, q, f.frame, Reference::World).unwrap().clone();
            let err = pose_error(&pose(m, q, f.frame), &goals[k]);
            for (i, &(kk, r)) in rows.iter().enumerate() {
                if kk == k {
                    j.row_mut(i).copy_from(&jf.row(r));
                    e[i] = err[r];
                }
            }
        }
        (j, e)
    };
    let mut q = q0.to_vec();
    for _ in 0..steps {
        let (j, _) = system(&q, &mut data);
        let svd = j.svd(true, true);
        let vt = svd.v_t.unwrap();
        let z = DVector::from_fn(m.nv(), |_, _| rng.uniform(-1.0, 1.0));
        let dv = (&z - vt.transpose() * (&vt * &z)) * 0.05;
        q = m.integrate(&q, dv.as_slice()).unwrap();
        for _ in 0..20 {
            let (j, e) = system(&q, &mut data);
            if e.amax() < 1e-13 {
                break;
            }
            let dv = j.pseudo_inverse(1e-12).unwrap() * e;
            q = m.integrate(&q, dv.as_slice()).unwrap();
        }
        let (_, e) = system(&q, &mut data);
        if e.amax() > 1e-12 || !within_limits(m, &q) {
            return None;
        }
    }
    Some(q)
}

/// One case: solves, and when converged checks every target, fixed frame, limit and quaternion by FK.
fn check_case(m: &Model, targets: &[TargetSpec], fixed: &[FixedFrame], q0: &[f64], o: &MultiIkOptions) -> bool {
    let r = m.ik_targets(targets, fixed, Some(q0), o).unwrap();
    assert_eq!(r.q.len(), m.nq());
    assert!(within_limits(m, &r.q), "a joint left its limits");
    assert!(quaternion_defect(m, &r.q) < 1e-12, "base quaternion not unit");
    for f in fixed {
        let e = pose_error(&pose(m, &r.q, f.frame), &pose(m, q0, f.frame));
        let worst = (0..6).filter(|&i| f.mask.0[i]).map(|i| e[i].abs()).fold(0.0, f64::max);
        assert!(worst <= 1e-9, "fixed frame moved by {worst:e} ({})", r.status);
    }
    if r.success {
        for (t, got) in targets.iter().zip(&r.targets) {
            let e = pose_error(&pose(m, &r.q, t.frame), &t.pose);
            let sel = |range: std::ops::Range<usize>| range.filter(|&i| t.mask.0[i]).map(|i| e[i] * e[i]).sum::<f64>();
            assert!(sel(0..3).sqrt() <= o.position_tolerance * (1.0 + 1e-9), "position error {:e}", sel(0..3).sqrt());
            assert!(sel(3..6).sqrt() <= o.rotation_tolerance * (1.0 + 1e-9), "rotation error {:e}", sel(3..6).sqrt());
            assert!(got.met);
        }
    }
    r.success
}

/// Success rate over `cases()` targets made by `make`, asserted at least `floor`.
fn rate(what: &str, floor: f64, mut make: impl FnMut(&mut Rng) -> Option<bool>) {
    let mut rng = Rng::new(SEED ^ what.len() as u64);
    let (mut ok, mut n) = (0, 0);
    while n < cases() {
        if let Some(s) = make(&mut rng) {
            ok += s as usize;
            n += 1;
        }
    }
    let r = ok as f64 / n as f64;
    println!("{what}: {ok}/{n} converged");
    assert!(r >= floor, "{what}: {ok}/{n} converged, below {floor}");
}

fn random_within(m: &Model, rng: &mut Rng, q: &mut [f64], joints: impl Fn(&str) -> bool) {
    for (i, j) in m.joints().iter().enumerate() {
        if j.mimic.is_none() && j.kind.is_one_value() && joints(&j.name) {
            q[m.idx_q(i).unwrap()] = rng.uniform(j.lower, j.upper);
        }
    }
}

fn talos_stance(m: &Model) -> Vec<f64> {
    let mut q = m.neutral();
    q[2] = 1.02;
    let legs = [("3", -0.411354), ("4", 0.859395), ("5", -0.448041)];
    let mut set: Vec<(String, f64)> = Vec::new();
    for side in ["left", "right"] {
        for (k, v) in legs {
            set.push((format!("leg_{side}_{k}_joint"), v));
        }
    }
    let set: Vec<(&str, f64)> = set.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    with_joints(m, q, &set)
}

#[test]
fn talos_hands_to_targets_feet_held() {
    let Some(m) = load("talos_data/robots/talos_reduced.urdf", Some(FloatingBase::Free)) else { return };
    let q0 = talos_stance(&m);
    let feet = [FixedFrame::new(frame(&m, "left_sole_link")), FixedFrame::new(frame(&m, "right_sole_link"))];
    let hands = [frame(&m, "gripper_left_base_link"), frame(&m, "gripper_right_base_link")];
    let o = MultiIkOptions::default();
    rate("talos", 0.95, |rng| {
        // The upper body drawn at random, then a walk that moves the base over the held feet.
        let mut q = q0.clone();
        random_within(&m, rng, &mut q, |n| n.starts_with("arm_") || n.starts_with("torso_"));
        let q = walk_on_constraints(&m, &q, &feet, 3, rng)?;
        let targets: Vec<TargetSpec> = hands.iter().map(|&h| TargetSpec::new(h, pose(&m, &q, h))).collect();
        Some(check_case(&m, &targets, &feet, &q0, &o))
    });
}

#[test]
fn solo12_body_moved_over_its_four_feet() {
    let Some(m) = load("solo_description/robots/solo12.urdf", Some(FloatingBase::Free)) else { return };
    let mut q0 = m.neutral();
    q0[2] = 0.24;
    let q0 = with_joints(
        &m,
        q0,
        &[("FL_HFE", 0.8), ("FL_KFE", -1.6), ("FR_HFE", 0.8), ("FR_KFE", -1.6)]
            .into_iter()
            .chain([("HL_HFE", -0.8), ("HL_KFE", 1.6), ("HR_HFE", -0.8), ("HR_KFE", 1.6)])
            .collect::<Vec<_>>(),
    );
    let feet: Vec<FixedFrame> = ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"]
        .iter()
        .map(|n| FixedFrame::new(frame(&m, n)).with_mask(Mask::POSITION))
        .collect();
    let body = frame(&m, "base_link");
    let o = MultiIkOptions::default();
    rate("solo12", 0.95, |rng| {
        let q = walk_on_constraints(&m, &q0, &feet, 4, rng)?;
        Some(check_case(&m, &[TargetSpec::new(body, pose(&m, &q, body))], &feet, &q0, &o))
    });
}

#[test]
fn baxter_two_hands() {
    let Some(m) = load("baxter_description/urdf/baxter.urdf", None) else { return };
    let hands = [frame(&m, "left_gripper"), frame(&m, "right_gripper")];
    let q0 = m.neutral();
    let o = MultiIkOptions::default();
    rate("baxter", 0.95, |rng| {
        let mut q = q0.clone();
        random_within(&m, rng, &mut q, |_| true);
        let targets: Vec<TargetSpec> = hands.iter().map(|&h| TargetSpec::new(h, pose(&m, &q, h))).collect();
        Some(check_case(&m, &targets, &[], &q0, &o))
    });
}

#[test]
fn allegro_four_fingertips_positions() {
    let Some(m) = load("allegro_hand_description/urdf/allegro_right_hand.urdf", None) else { return };
    let tips: Vec<FrameId> =
        ["link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip"].iter().map(|n| frame(&m, n)).collect();
    let q0 = m.neutral();
    let o = MultiIkOptions::default();
    rate("allegro", 0.95, |rng| {
        let mut q = q0.clone();
        random_within(&m, rng, &mut q, |_| true);
        let targets: Vec<TargetSpec> =
            tips.iter().map(|&t| TargetSpec::new(t, pose(&m, &q, t)).with_mask(Mask::POSITION)).collect();
        Some(check_case(&m, &targets, &[], &q0, &o))
    });
}

#[test]
fn bad_input_is_a_clear_error() {
    let Some(m) = load("baxter_description/urdf/baxter.urdf", None) else { return };
    let o = MultiIkOptions::default();
    let hand = frame(&m, "left_gripper");
    let goal = pose(&m, &m.neutral(), hand);
    let t = TargetSpec::new(hand, goal);
    let message = |e: Error| e.to_string();
    assert!(message(m.ik_targets(&[], &[], None, &o).unwrap_err()).contains("at least one target"));
    let both = m.ik_targets(&[t], &[FixedFrame::new(hand)], None, &o).unwrap_err();
    assert!(message(both).contains("both a target and fixed"));
    assert!(message(m.ik_targets(&[t, t], &[], None, &o).unwrap_err()).contains("twice"));
    let mut skew = goal;
    skew.rotation[(0, 1)] += 0.1;
    assert!(message(m.ik_targets(&[TargetSpec::new(hand, skew)], &[], None, &o).unwrap_err()).contains("orthonormal"));
    assert!(m.ik_targets(&[t.with_weight(0.0)], &[], None, &o).is_err());
    assert!(m.ik_targets(&[t.with_mask(Mask([false; 6]))], &[], None, &o).is_err());
    // A frame id of another model (Baxter has more frames than the Panda).
    let panda = diffik::robots::panda().unwrap();
    let foreign = panda.ik_targets(&[TargetSpec::new(hand, goal)], &[], None, &o).unwrap_err();
    assert!(message(foreign).contains("not a frame of this model"));
    let unknown = m.frame_id("no_such_frame").unwrap_err().to_string();
    assert!(unknown.contains("left_gripper") || unknown.contains("valid names"), "{unknown}");
    let mut q0 = m.neutral();
    q0[0] = 100.0;
    assert!(message(m.ik_targets(&[t], &[], Some(&q0), &o).unwrap_err()).contains("outside its limits"));
    let bad = MultiIkOptions { position_tolerance: -1.0, ..MultiIkOptions::default() };
    assert!(message(m.ik_targets(&[t], &[], None, &bad).unwrap_err()).contains("position_tolerance"));
    // An interrupted solve stops with an error.
    let far = SE3::new(goal.rotation, goal.translation * 10.0);
    let r = m.ik_targets_until(&[TargetSpec::new(hand, far)], &[], None, &o, &|| true);
    assert!(matches!(r, Err(Error::Interrupted)));
}
