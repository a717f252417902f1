//! Forward kinematics and the model API: builder semantics (origins, axes in
//! any direction, fixed frames), every-frame queries, tips and tools, limits.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::f64::consts::PI;

use common::{assert_close, assert_pose_close, cases, exp_so3, random_q, Rng, SEED};
use diffik::{robots, JointKind, Limits, Model, ModelBuilder, Reference, SE3};
use nalgebra::{Matrix3, Vector3};

fn one_joint(kind: JointKind, origin: SE3, axis: Vector3<f64>) -> Model {
    let mut b = ModelBuilder::new("one", "base");
    b.joint("j", kind, "base", "link", origin, axis.into(), Limits::position(-4.0, 4.0)).unwrap();
    b.build("link").unwrap()
}

/// Axes in every direction, including within 1e-9 of -z and exactly on each axis.
fn axes(rng: &mut Rng) -> Vec<Vector3<f64>> {
    let mut out = vec![Vector3::x(), -Vector3::x(), Vector3::y(), -Vector3::y(), Vector3::z(), -Vector3::z()];
    for eps in [1e-3, 1e-5, 1e-6, 1e-7, 1e-9, 1e-13] {
        for sign in [1.0, -1.0] {
            out.push(Vector3::new(eps, -0.5 * eps, sign).normalize());
        }
    }
    out.extend((0..cases()).map(|_| rng.unit_vector3()));
    out
}

#[test]
fn a_joint_turns_about_its_axis_whatever_the_direction() {
    let mut rng = Rng::new(SEED);
    for axis in axes(&mut rng) {
        let origin = SE3::new(exp_so3(&rng.vector3(-2.0, 2.0)), rng.vector3(-1.0, 1.0));
        let revolute = one_joint(JointKind::Revolute, origin, axis);
        let prismatic = one_joint(JointKind::Prismatic, origin, axis * 2.5);
        let (mut dr, mut dp) = (revolute.data(), prismatic.data());
        for q in [-3.0, -0.4, 0.0, 1e-3, 2.2] {
            let t = revolute.fk(&mut dr, &[q]).unwrap();
            let want = origin.mul(&SE3::new(exp_so3(&(axis * q)), Vector3::zeros()));
            assert_pose_close(&t, &want, 1e-14, &format!("revolute about {axis:?} by {q}"));
            let orth = (t.rotation.transpose() * t.rotation - Matrix3::identity()).amax();
            // Three rounded rotation products (placement, alignment, Rz): a few
            // eps each. Seen: 5 eps in 2000 random axes, 10 eps in 20,000.
            assert!(orth < 16.0 * f64::EPSILON, "rotation about {axis:?} is not orthonormal: {orth:e}");
            let t = prismatic.fk(&mut dp, &[q]).unwrap();
            let want = origin.mul(&SE3::from_translation(axis * q));
            assert_pose_close(&t, &want, 1e-14, &format!("prismatic along {axis:?} by {q}"));
            // The Jacobian column: the axis in base axes.
            let j = revolute.jacobian(&mut dr, &[q], Reference::World).unwrap();
            assert_close(&j.fixed_view::<3, 1>(3, 0).into_owned(), &(origin.rotation * axis), 1e-15, "w column");
        }
        assert_close(&prismatic.joints()[0].axis, &axis, 1e-15, "stored unit axis");
    }
}

#[test]
fn builder_follows_urdf_semantics() {
    // base -j1-> l1 -fixed-> flange -j2-> l2 -fixed-> tool; child = parent * origin * motion(q).
    let o1 = SE3::from_xyz_rpy([0.1, 0.0, 0.3], [0.0, 0.2, 0.0]);
    let flange = SE3::from_xyz_rpy([0.0, 0.4, 0.0], [0.5, 0.0, -0.3]);
    let o2 = SE3::from_xyz_rpy([0.2, 0.0, 0.0], [0.0, 0.0, 1.0]);
    let tool = SE3::from_xyz_rpy([0.0, 0.0, 0.15], [PI, 0.0, 0.0]);
    let (a1, a2) = (Vector3::new(0.0, 1.0, 1.0).normalize(), Vector3::new(1.0, 0.0, 0.0));
    let mut b = ModelBuilder::new("arm", "base");
    b.joint("j1", JointKind::Revolute, "base", "l1", o1, [0.0, 2.0, 2.0], Limits::position(-2.0, 2.0)).unwrap();
    b.frame("flange", "l1", flange).unwrap();
    b.joint("j2", JointKind::Prismatic, "flange", "l2", o2, [3.0, 0.0, 0.0], Limits::position(0.0, 0.5)).unwrap();
    b.frame("tool", "l2", tool).unwrap();
    b.frame("marker", "base", SE3::from_translation(Vector3::new(1.0, 2.0, 3.0))).unwrap();
    let model = b.build("tool").unwrap();
    assert_eq!(model.frame_names(), ["base", "l1", "flange", "l2", "tool", "marker"]);
    assert_eq!(model.joints()[1].child_link, "l2");
    let mut data = model.data();
    let mut rng = Rng::new(SEED ^ 1);
    let mut all = Vec::new();
    for _ in 0..cases() {
        let q = random_q(&model, &mut rng);
        let l1 = o1.mul(&SE3::new(exp_so3(&(a1 * q[0])), Vector3::zeros()));
        let fl = l1.mul(&flange);
        let l2 = fl.mul(&o2).mul(&SE3::from_translation(a2 * q[1]));
        let tp = l2.mul(&tool);
        let marker = SE3::from_translation(Vector3::new(1.0, 2.0, 3.0));
        let want = [SE3::identity(), l1, fl, l2, tp, marker];
        model.fk_all(&mut data, &q, &mut all).unwrap();
        assert_eq!(all.len(), 6);
        model.forward_kinematics(&mut data, &q).unwrap();
        for (i, frame) in model.frames().iter().enumerate() {
            let id = model.frame_id(&frame.name).unwrap();
            assert_pose_close(&all[i], &want[i], 1e-14, &format!("fk_all {}", frame.name));
            assert_pose_close(&model.frame_pose(&data, id).unwrap(), &want[i], 1e-14, "frame_pose");
            assert_pose_close(&model.fk_frame(&mut data, &q, id).unwrap(), &want[i], 1e-14, "fk_frame");
        }
        assert_pose_close(&model.fk(&mut data, &q).unwrap(), &tp, 1e-14, "fk");
    }
}

#[test]
fn tips_and_tools() {
    let panda = robots::panda().unwrap();
    let mut rng = Rng::new(SEED ^ 2);
    let tcp = panda.with_tip("panda_hand_tcp").unwrap();
    assert_eq!(tcp.frame(tcp.tip()).unwrap().name, "panda_hand_tcp");
    assert_eq!(tcp.tip_frame().name, "panda_hand_tcp");
    // an id from a model with more frames is an error, not the last frame
    let planar = robots::planar2(1.0, 1.0).unwrap();
    let err = planar.frame(tcp.tip()).unwrap_err().to_string();
    assert!(err.contains("is not a frame of this model"), "{err}");
    let offset = SE3::from_xyz_rpy([0.01, 0.02, 0.2], [0.1, 0.2, 0.3]);
    let probe = panda.with_tool("probe", offset).unwrap();
    assert_eq!(probe.frames().len(), panda.frames().len() + 1);
    let (mut d, mut dt, mut dp) = (panda.data(), tcp.data(), probe.data());
    for _ in 0..cases() {
        let q = random_q(&panda, &mut rng);
        let flange = panda.fk(&mut d, &q).unwrap();
        let hand = panda.fk_frame(&mut d, &q, panda.frame_id("panda_hand_tcp").unwrap()).unwrap();
        assert_pose_close(&tcp.fk(&mut dt, &q).unwrap(), &hand, 0.0, "with_tip");
        // The Franka hand: -45 deg about the flange z, then 0.1034 m along it.
        let rel = flange.inverse().mul(&hand);
        let want = SE3::new(exp_so3(&(Vector3::z() * (-PI / 4.0))), Vector3::new(0.0, 0.0, 0.1034));
        assert_pose_close(&rel, &want, 1e-14, "panda_hand_tcp in panda_link8");
        assert_pose_close(&probe.fk(&mut dp, &q).unwrap(), &flange.mul(&offset), 1e-14, "with_tool");
    }
}

#[test]
fn neutral_configuration_and_limits() {
    let panda = robots::panda().unwrap();
    let q = panda.neutral();
    // 0 where the limits contain it; joint 4 is all negative, so its middle.
    assert_eq!(q[..3], [0.0; 3]);
    assert!((q[3] - 0.5 * (-3.0718 - 0.0698)).abs() < 1e-15);
    assert_eq!(q[4], 0.0);
    assert!(panda.within_limits(&q));
    let mut outside = q.clone();
    outside[5] = 3.8;
    assert!(!panda.within_limits(&outside));
    assert!(!panda.within_limits(&q[..6]));
    assert_eq!(panda.velocity_limit()[0], 2.175);
    assert_eq!(panda.effort_limit()[6], 12.0);
    let planar = robots::planar2(1.0, 1.0).unwrap();
    assert!(planar.within_limits(&[1e6, -1e6]));
    assert!(planar.joints().iter().all(|j| j.kind == JointKind::Continuous && !j.is_bounded()));
}

#[test]
fn a_model_without_joints() {
    let mut b = ModelBuilder::new("rigid", "base");
    b.frame("tool", "base", SE3::from_translation(Vector3::new(0.0, 0.0, 1.0))).unwrap();
    let model = b.build("tool").unwrap();
    assert_eq!((model.nq(), model.nv()), (0, 0));
    let mut data = model.data();
    assert_eq!(model.fk(&mut data, &[]).unwrap().translation, Vector3::new(0.0, 0.0, 1.0));
    assert_eq!(model.jacobian(&mut data, &[], Reference::World).unwrap().ncols(), 0);
    assert!(model.neutral().is_empty());
}

#[test]
fn built_in_robots_at_zero() {
    let mut data;
    // UR5 at zero (ROS-Industrial layout): shoulder_lift's Ry(pi/2) lays the upper arm and
    // forearm along +x; wrist_1's second Ry(pi/2) turns the wrist z down; the y offsets
    // 0.13585 - 0.1197 + 0.093 + 0.0823 add up beside the arm.
    let ur5 = robots::ur5().unwrap();
    data = ur5.data();
    let p = ur5.fk(&mut data, &[0.0; 6]).unwrap().translation;
    let want = Vector3::new(0.425 + 0.39225, 0.13585 - 0.1197 + 0.093 + 0.0823, 0.089159 - 0.09465);
    assert_close(&p, &want, 1e-14, "ur5 tool0 at zero");
    // iiwa14 at zero: straight up, 0.36 + 0.42 + 0.40 + 0.081 (link 7 origin).
    let iiwa = robots::iiwa14().unwrap();
    data = iiwa.data();
    let t = iiwa.fk(&mut data, &[0.0; 7]).unwrap();
    assert_close(&t.translation, &Vector3::new(0.0, 0.0, 0.36 + 0.42 + 0.4 + 0.081), 1e-14, "iiwa at zero");
    // Panda at zero: flange at x = 0.088, z = 0.333 + 0.316 + 0.384 - 0.107, pointing down.
    let panda = robots::panda().unwrap();
    data = panda.data();
    let t = panda.fk(&mut data, &[0.0; 7]).unwrap();
    assert_close(&t.translation, &Vector3::new(0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107), 1e-14, "panda at zero");
    assert_close(&t.rotation, &Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0)), 1e-15, "panda at zero");
}

#[test]
fn wrist_point_is_the_last_joint_origin_and_stays_in_its_sphere() {
    for model in
        [robots::panda().unwrap(), robots::ur5().unwrap(), robots::puma560().unwrap(), robots::iiwa14().unwrap()]
    {
        let tip = model.tip();
        let (offset, centre, radius) = model.wrist_reach(tip).unwrap();
        let (_, tip_radius) = model.reach(tip).unwrap();
        assert!(radius <= tip_radius && radius + offset.norm() <= tip_radius * (1.0 + 1e-12), "{}", model.name());
        let last = model.tip_frame().parent_joint.unwrap();
        let link = model.frame_id(&model.joints()[last].child_link).unwrap();
        let mut data = model.data();
        for q in model.random_configurations(2000, 5).unwrap().chunks(model.nq()) {
            let t = model.fk(&mut data, q).unwrap();
            let wrist = t.translation + t.rotation * offset;
            // the child link's frame of the last joint has its origin on the joint
            let joint_origin = model.fk_frame(&mut data, q, link).unwrap().translation;
            assert_close(&wrist, &joint_origin, 1e-12, model.name());
            assert!((wrist - centre).norm() <= radius * (1.0 + 1e-12), "{}", model.name());
        }
    }
    // the joint before the last one: on the circle the tip pose fixes, within its own sphere
    for model in [robots::panda().unwrap(), robots::ur5().unwrap(), robots::iiwa14().unwrap()] {
        let tip = model.tip();
        let (offset, centre, _) = model.wrist_reach(tip).unwrap();
        let (axis, along, rho, radius) = model.elbow_reach(tip).unwrap().unwrap();
        let last = model.tip_frame().parent_joint.unwrap();
        let link = model.frame_id(&model.joints()[last - 1].child_link).unwrap();
        let mut data = model.data();
        for q in model.random_configurations(500, 6).unwrap().chunks(model.nq()) {
            let t = model.fk(&mut data, q).unwrap();
            let origin = model.fk_frame(&mut data, q, link).unwrap().translation;
            let a = t.rotation * axis;
            let circle_centre = t.translation + t.rotation * offset + along * a;
            let d = origin - circle_centre;
            assert!(d.dot(&a).abs() < 1e-12, "{}: off the circle's plane", model.name());
            assert!((d.norm() - rho).abs() < 1e-12, "{}: off the circle", model.name());
            assert!((origin - centre).norm() <= radius * (1.0 + 1e-12), "{}", model.name());
        }
    }
    // a frame on the base: no offset, radius 0 at its own position
    let arm = robots::planar2(1.0, 0.5).unwrap();
    let (offset, _, radius) = arm.wrist_reach(arm.base()).unwrap();
    assert!(offset.norm() == 0.0 && radius == 0.0);
}

#[test]
fn reach_sphere_holds_every_position_and_is_tight_for_a_planar_arm() {
    for model in [robots::panda().unwrap(), robots::ur5().unwrap(), robots::puma560().unwrap()] {
        let (centre, radius) = model.reach(model.tip()).unwrap();
        let mut data = model.data();
        for q in model.random_configurations(2000, 3).unwrap().chunks(model.nq()) {
            let p = model.fk(&mut data, q).unwrap().translation;
            assert!((p - centre).norm() <= radius * (1.0 + 1e-12), "{}", model.name());
        }
    }
    // the planar 2-link arm stretched out reaches exactly l1 + l2
    let arm = robots::planar2(1.0, 0.5).unwrap();
    let (centre, radius) = arm.reach(arm.tip()).unwrap();
    assert!((radius - 1.5).abs() < 1e-15 && centre.norm() < 1e-15);
    // an unlimited prismatic joint has no bounded reach
    let mut b = ModelBuilder::new("slide", "base");
    b.joint("j", JointKind::Prismatic, "base", "l", SE3::identity(), [1.0, 0.0, 0.0], Limits::none()).unwrap();
    let slide = b.build("l").unwrap();
    assert!(slide.reach(slide.base()).is_ok());
    assert!(slide.reach(slide.tip()).is_err());
}
