//! The built-in capsule sets, the query (broad phase, obstacle poses) and
//! the errors.

use super::*;

// built-in capsule sets

#[test]
fn builtin_capsules_are_apart_at_the_neutral_pose_and_hold_the_joint_origins() {
    for robot in [robots::panda().unwrap(), robots::ur5().unwrap(), robots::iiwa14().unwrap()] {
        let cm = CollisionModel::builtin(&robot).unwrap();
        let mut data = robot.data();
        let mut cdata = cm.data(&robot);
        let q = robot.neutral();
        robot.forward_kinematics(&mut data, &q).unwrap();
        cm.compute(&robot, &data, &mut cdata, f64::INFINITY).unwrap();
        assert!(!cdata.in_collision(), "{}: in collision at neutral", robot.name());
        assert!(cdata.min_distance() >= collision::NEUTRAL_EXCLUSION_DISTANCE);
        assert!(cm.pairs().len() >= 10, "{}: {} pairs", robot.name(), cm.pairs().len());
        // Every moving frame's origin (a joint, which connects two links) lies inside a
        // capsule of its own body, its parent's or its child's. franka_description's
        // capsules are cut tight: the origin of link 3 lies 1 cm outside them.
        let slack = if robot.name() == "panda" { 0.012 } else { 0.0 };
        let poses = cdata.geometry_poses();
        for frame in robot.frames() {
            let Some(j) = frame.parent_joint else { continue };
            let origin = robot.frame_pose(&data, robot.frame_id(&frame.name).unwrap()).unwrap().translation;
            let point = Shape::sphere(1e-9).unwrap();
            let nearest = cm
                .geometries()
                .iter()
                .zip(poses)
                .filter(|(g, _)| {
                    let body = robot.frames()[g.frame.index()].parent_joint;
                    body == Some(j) || body == Some(j + 1) || body == j.checked_sub(1) || (j == 0 && body.is_none())
                })
                .map(|(g, pose)| {
                    collision::distance(&point, &SE3::from_translation(origin), &g.shape, pose).unwrap().distance
                })
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest < slack,
                "{}: the origin of {} is {nearest} m outside the capsules of its link and its neighbours",
                robot.name(),
                frame.name
            );
        }
    }
}

#[test]
fn builtin_for_another_robot_lists_those_with_capsules() {
    let err = CollisionModel::builtin(&robots::planar2(1.0, 1.0).unwrap()).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("panda") && msg.contains("ur5") && msg.contains("iiwa14"), "{msg}");
}

// the query

#[test]
fn the_broad_phase_skips_only_pairs_beyond_max_distance() {
    let (robot, cm) = every_kind_on_panda();
    let mut rng = Rng::new(SEED ^ 17);
    let mut data = robot.data();
    let (mut all, mut near) = (cm.data(&robot), cm.data(&robot));
    let mut skipped = 0;
    for _ in 0..cases() {
        let q = common::random_q(&robot, &mut rng);
        robot.forward_kinematics(&mut data, &q).unwrap();
        cm.compute(&robot, &data, &mut all, f64::INFINITY).unwrap();
        cm.compute(&robot, &data, &mut near, 0.1).unwrap();
        for (pi, (a, n)) in all.results().iter().zip(near.results()).enumerate() {
            assert!(a.computed);
            if n.computed {
                assert_eq!(a, n);
            } else {
                skipped += 1;
                assert!(
                    n.distance > 0.1 && n.distance <= a.distance + 1e-12,
                    "{:?}: bound {} vs {}",
                    cm.pair_names(pi),
                    n.distance,
                    a.distance
                );
            }
        }
        assert_eq!(all.in_collision(), near.in_collision());
        assert!((all.min_distance() - near.min_distance()).abs() < 1e-15 || all.min_distance() > 0.1);
    }
    assert!(skipped > 0);
}

#[test]
fn obstacle_poses_move_between_queries() {
    let robot = robots::panda().unwrap();
    let mut cm = CollisionModel::builtin(&robot).unwrap();
    let far = SE3::from_translation(Vector3::new(3.0, 0.0, 0.0));
    cm.add_obstacle("ball", Shape::sphere(0.1).unwrap(), far).unwrap();
    let mut data = robot.data();
    let mut cdata = cm.data(&robot);
    robot.forward_kinematics(&mut data, &robot.neutral()).unwrap();
    cm.compute(&robot, &data, &mut cdata, f64::INFINITY).unwrap();
    assert!(!cdata.in_collision());
    let tip = robot.frame_pose(&data, robot.frame_id("panda_hand").unwrap()).unwrap();
    cm.set_obstacle_pose("ball", SE3::from_translation(tip.translation)).unwrap();
    cm.compute(&robot, &data, &mut cdata, f64::INFINITY).unwrap();
    assert!(cdata.in_collision());
    let closest = cdata.closest_pair().unwrap();
    assert_eq!(cm.pair_names(closest).unwrap().1, "ball");
}

// errors

#[test]
fn bad_input_is_an_error_that_says_how_to_fix_it() {
    let robot = robots::panda().unwrap();
    let mut cm = CollisionModel::builtin(&robot).unwrap();
    assert!(Shape::sphere(-1.0).unwrap_err().to_string().contains("positive"));
    assert!(Shape::sphere(f64::NAN).is_err());
    assert!(Shape::half_space(Vector3::zeros(), 0.0).unwrap_err().to_string().contains("normal"));
    assert!(Shape::capsule(0.1, -1.0).is_err());
    assert!(Shape::cuboid(Vector3::new(1.0, 0.0, 1.0)).is_err());
    cm.add_obstacle("a", Shape::sphere(0.1).unwrap(), SE3::identity()).unwrap();
    let err = cm.set_obstacle_pose("b", SE3::identity()).unwrap_err();
    assert!(matches!(&err, Error::UnknownName { available, .. } if available == &["a".to_string()]), "{err}");
    assert!(cm.add_obstacle("a", Shape::sphere(0.1).unwrap(), SE3::identity()).is_err());
    let mut bad = SE3::identity();
    bad.rotation[(0, 0)] = 2.0;
    assert!(cm.set_obstacle_pose("a", bad).is_err());
    let floor = Geometry {
        name: "f".into(),
        frame: robot.base(),
        placement: SE3::identity(),
        shape: Shape::half_space(Vector3::z(), 0.0).unwrap(),
    };
    assert!(CollisionModel::new(&robot, vec![floor], None).unwrap_err().to_string().contains("obstacle"));
    let pairs = [("panda_link1_0".to_string(), "nope".to_string())];
    let err = CollisionModel::builtin(&robot)
        .map(|b| b.geometries().to_vec())
        .and_then(|g| CollisionModel::new(&robot, g, Some(&pairs)))
        .unwrap_err();
    assert!(err.to_string().contains("panda_hand_1"), "lists the geometries: {err}");

    // Data made before an obstacle was added; another robot; NaN bound.
    let mut data = robot.data();
    let mut stale = cm.data(&robot);
    cm.add_obstacle("c", Shape::sphere(0.1).unwrap(), SE3::identity()).unwrap();
    robot.forward_kinematics(&mut data, &robot.neutral()).unwrap();
    assert!(cm.compute(&robot, &data, &mut stale, 1.0).unwrap_err().to_string().contains("data("));
    let mut cdata = cm.data(&robot);
    assert!(cm.compute(&robot, &data, &mut cdata, f64::NAN).is_err());
    let ur5 = robots::ur5().unwrap();
    assert!(cm.compute(&ur5, &ur5.data(), &mut cdata, 1.0).unwrap_err().to_string().contains("made for 'panda'"));
    cm.compute(&robot, &data, &mut cdata, 0.0).unwrap();
    let far = cdata.results().iter().position(|r| !r.computed).unwrap();
    let mut row = vec![0.0; 7];
    assert!(cm
        .distance_jacobian(&robot, &data, &mut cdata, far, &mut row)
        .unwrap_err()
        .to_string()
        .contains("max_distance"));
    assert!(cm.distance_jacobian(&robot, &data, &mut cdata, 10_000, &mut row).is_err());
    assert!(cm.distance_jacobian(&robot, &data, &mut cdata, 0, &mut row[..3]).is_err());
}

#[test]
fn pairs_the_joints_cannot_separate_are_left_out_and_listed() {
    let robot = robots::panda().unwrap();
    let cm = CollisionModel::builtin(&robot).unwrap();
    let name = |i: usize| cm.geometries()[i].name.clone();
    let excluded: Vec<(String, String, f64)> =
        cm.excluded_pairs().iter().map(|e| (name(e.a), name(e.b), e.distance)).collect();
    // the Panda's link 1 and link 3 stay within 26 mm whatever joint 2 does
    let link13 = excluded.iter().find(|(a, b, _)| a.starts_with("panda_link1") && b.starts_with("panda_link3"));
    let (_, _, widest) = link13.unwrap_or_else(|| panic!("link1-link3 should be excluded: {excluded:?}"));
    assert!(*widest < collision::PERMANENT_PROXIMITY_DISTANCE);
    // and no kept self pair is that close at every sample: some sample puts each farther apart
    let mut draws_far = vec![false; cm.pairs().len()];
    let mut rng = Rng::new(SEED ^ 99);
    let (mut data, mut cdata) = (robot.data(), cm.data(&robot));
    for _ in 0..200 {
        robot.forward_kinematics(&mut data, &common::random_q(&robot, &mut rng)).unwrap();
        cm.compute(&robot, &data, &mut cdata, f64::INFINITY).unwrap();
        for (far, r) in draws_far.iter_mut().zip(cdata.results()) {
            *far |= r.distance >= collision::PERMANENT_PROXIMITY_DISTANCE;
        }
    }
    assert!(draws_far.iter().all(|f| *f), "a kept pair never separated");
}
