//! Every bad input is an error whose message says what was expected and what
//! was given.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use diffik::spatial::EulerConvention;
use diffik::{robots, DhConvention, DhRow, Error, JointKind, Limits, Model, ModelBuilder, Reference, UrdfOptions, SE3};

fn msg<T: std::fmt::Debug>(r: diffik::Result<T>) -> String {
    r.unwrap_err().to_string()
}

#[test]
fn wrong_number_of_joint_values() {
    let panda = robots::panda().unwrap();
    let mut data = panda.data();
    let q6 = [0.0; 6];
    let want = "expected 7 joint values, got 6";
    assert_eq!(msg(panda.fk(&mut data, &q6)), want);
    assert_eq!(msg(panda.fk_frame(&mut data, &q6, panda.base())), want);
    assert_eq!(msg(panda.forward_kinematics(&mut data, &q6)), want);
    assert_eq!(msg(panda.jacobian(&mut data, &q6, Reference::World)), want);
    assert_eq!(msg(panda.frame_jacobian(&mut data, &q6, panda.tip(), Reference::Body)), want);
    assert_eq!(msg(panda.analytical_jacobian(&mut data, &q6, panda.tip(), EulerConvention::Rpy)), want);
    assert_eq!(msg(panda.fk_all(&mut data, &[0.0; 8], &mut Vec::new())), "expected 7 joint values, got 8");
    assert_eq!(
        panda.check_configuration(&[]).unwrap_err(),
        Error::SizeMismatch { what: "joint values".into(), expected: 7, got: 0 }
    );
}

#[test]
fn non_finite_joint_values_name_the_joint() {
    let panda = robots::panda().unwrap();
    let mut data = panda.data();
    let mut q = panda.neutral();
    q[2] = f64::NAN;
    let err = panda.fk(&mut data, &q).unwrap_err();
    assert_eq!(err.to_string(), "q (joint 'panda_joint3') must be finite, got NaN at index 2");
    assert!(matches!(err, Error::NonFinite { index: 2, .. }));
    q[2] = 0.0;
    q[6] = f64::NEG_INFINITY;
    assert_eq!(
        msg(panda.jacobian(&mut data, &q, Reference::Space)),
        "q (joint 'panda_joint7') must be finite, got -inf at index 6"
    );
}

#[test]
fn unknown_names_list_what_exists() {
    let panda = robots::panda().unwrap();
    let err = panda.frame_id("panda_gripper").unwrap_err();
    let text = err.to_string();
    assert!(text.starts_with("unknown frame 'panda_gripper'; valid names: panda_link0, panda_link1"), "{text}");
    for name in panda.frame_names() {
        assert!(text.contains(&name), "{name} missing from: {text}");
    }
    assert!(matches!(err, Error::UnknownName { kind: "frame", .. }));
    assert_eq!(msg(panda.with_tip("nowhere")), panda.frame_id("nowhere").unwrap_err().to_string());

    let text = msg(robots::by_name("kuka"));
    assert!(text.starts_with("unknown robot 'kuka'; valid names: planar2, planar3"), "{text}");
    for name in robots::NAMES {
        assert!(text.contains(name));
    }
    assert_eq!(
        msg(Reference::parse("tool")),
        "unknown reference 'tool'; valid names: world, body, space, local, local_world_aligned"
    );
    // Pinocchio's names where they mean the same; its WORLD (diffik's space) refused, not guessed
    assert_eq!(Reference::parse("LOCAL_WORLD_ALIGNED").unwrap(), Reference::World);
    assert_eq!(Reference::parse("LOCAL").unwrap(), Reference::Body);
    for ambiguous in ["WORLD", "World"] {
        let text = msg(Reference::parse(ambiguous));
        assert!(text.contains("Pinocchio's WORLD") && text.contains("Pass 'space' or 'world'"), "{text}");
    }
    assert_eq!(Reference::parse("BODY").unwrap(), Reference::Body);
    assert_eq!(msg(EulerConvention::parse("xyz")), "unknown Euler convention 'xyz'; valid names: zyz, rpy");
}

#[test]
fn data_of_another_model_is_refused() {
    let panda = robots::panda().unwrap();
    let ur5 = robots::ur5().unwrap();
    let mut ur5_data = ur5.data();
    let q = panda.neutral();
    let want = "invalid data: this Data was made for a model with 6 joints, not this one with 7; use model.data()";
    assert_eq!(msg(panda.fk(&mut ur5_data, &q)), want);
    assert_eq!(msg(panda.jacobian(&mut ur5_data, &q, Reference::World)), want);
    assert_eq!(msg(panda.forward_kinematics(&mut ur5_data, &q)), want);
    assert_eq!(msg(panda.frame_pose(&ur5_data, panda.tip())), want);
}

#[test]
fn frame_ids_of_a_bigger_model_are_refused() {
    let panda = robots::panda().unwrap();
    let planar = robots::planar2(1.0, 1.0).unwrap();
    let hand = panda.frame_id("panda_hand_tcp").unwrap();
    let mut data = planar.data();
    let text = msg(planar.fk_frame(&mut data, &[0.0, 0.0], hand));
    assert_eq!(
        text,
        format!(
            "invalid frame id: {} is not a frame of this model, which has 3; resolve names with this model's frame_id",
            hand.index()
        )
    );
    assert!(planar.frame(hand).is_err());
    assert!(planar.frame_jacobian(&mut data, &[0.0, 0.0], hand, Reference::World).is_err());
    assert!(planar.fk_batch(&[0.0, 0.0], hand, &mut [0.0; 16]).is_err());
}

#[test]
fn dh_tables_are_checked() {
    let ok = DhRow::revolute(1.0, 0.0, 0.0);
    let text = msg(Model::from_dh("arm", &[ok, ok.with_limits(1.0, -1.0)], DhConvention::Standard, None));
    assert_eq!(text, "invalid DH limits: row 2 has lower = 1 > upper = -1");
    let nan_limit = ok.with_limits(f64::NAN, 1.0);
    assert!(msg(Model::from_dh("arm", &[nan_limit], DhConvention::Modified, None)).contains("row 1 has lower = NaN"));
    let text = msg(Model::from_dh("arm", &[], DhConvention::Standard, None));
    assert_eq!(text, "invalid DH table: it has no rows; give one row per joint");
    let bad = DhRow { a: f64::INFINITY, ..ok };
    assert_eq!(
        msg(Model::from_dh("arm", &[ok, bad], DhConvention::Standard, None)),
        "DH row 2 must be finite, got inf at index 0"
    );
    let helical = DhRow { kind: JointKind::Helical { pitch: 0.1 }, ..ok };
    assert!(msg(Model::from_dh("arm", &[helical], DhConvention::Standard, None))
        .contains("revolute, continuous or prismatic"));
    // A continuous row ignores its limits.
    let cont = DhRow { kind: JointKind::Continuous, ..ok.with_limits(3.0, -3.0) };
    let m = Model::from_dh("arm", &[cont], DhConvention::Standard, None).unwrap();
    assert_eq!((m.lower()[0], m.upper()[0]), (f64::NEG_INFINITY, f64::INFINITY));
}

#[test]
fn builder_errors() {
    let lim = Limits::position(-1.0, 1.0);
    let o = SE3::identity();
    let z = [0.0, 0.0, 1.0];
    let mut b = ModelBuilder::new("arm", "base");
    b.joint("j1", JointKind::Revolute, "base", "l1", o, z, lim).unwrap();
    b.frame("l1_tool", "l1", o).unwrap();

    let text = msg(b.clone().joint("j1", JointKind::Revolute, "l1", "l2", o, z, lim).map(|_| ()));
    assert_eq!(text, "invalid joint name: 'j1' is used twice; names must be unique");
    let text = msg(b.clone().joint("j2", JointKind::Revolute, "l1", "l1_tool", o, z, lim).map(|_| ()));
    assert_eq!(text, "invalid frame name: 'l1_tool' is used twice; names must be unique");
    let text = msg(b.clone().joint("j2", JointKind::Revolute, "elbow", "l2", o, z, lim).map(|_| ()));
    assert_eq!(text, "unknown link 'elbow'; valid names: base, l1, l1_tool");
    // A joint on an earlier link starts a branch: the model is a tree.
    let tree = b.clone().joint("j2", JointKind::Revolute, "base", "l2", o, z, lim).unwrap().build("l2").unwrap();
    assert_eq!(tree.parents(), &[None, None]);
    assert!(!tree.is_chain());
    let text = msg(b.clone().joint("j2", JointKind::Prismatic, "l1", "l2", o, [0.0; 3], lim).map(|_| ()));
    assert!(text.contains("joint 'j2' has a zero axis"), "{text}");
    let text = msg(b.clone().joint("j2", JointKind::Prismatic, "l1", "l2", o, [0.0, f64::NAN, 1.0], lim).map(|_| ()));
    assert_eq!(text, "axis of joint 'j2' must be finite, got NaN at index 1");
    let far = SE3::from_translation([f64::INFINITY, 0.0, 0.0].into());
    let text = msg(b.clone().joint("j2", JointKind::Revolute, "l1", "l2", far, z, lim).map(|_| ()));
    // the index is that of the 4 x 4 matrix, row-major: translation x is entry 3
    assert_eq!(text, "origin of joint 'j2' must be finite, got inf at index 3");
    let text =
        msg(b.clone().joint("j2", JointKind::Revolute, "l1", "l2", o, z, Limits::position(2.0, 1.0)).map(|_| ()));
    assert!(
        text.starts_with("invalid joint limits: joint 'j2' has lower = 2 and upper = 1; lower must be below upper"),
        "{text}"
    );
    for (lower, upper) in [(1.0, 1.0), (f64::NEG_INFINITY, f64::NEG_INFINITY)] {
        let text = msg(b
            .clone()
            .joint("j2", JointKind::Revolute, "l1", "l2", o, z, Limits::position(lower, upper))
            .map(|_| ()));
        assert!(text.contains("lower must be below upper"), "{text}");
    }
    for (velocity, effort) in [(f64::NAN, 1.0), (0.0, 1.0), (1.0, -1.0), (1.0, f64::NAN)] {
        let limits = Limits { velocity, effort, ..lim };
        let text = msg(b.clone().joint("j2", JointKind::Revolute, "l1", "l2", o, z, limits).map(|_| ()));
        assert!(text.contains("limit") && text.contains("must be positive"), "{text}");
    }
    // a rotation that is not one, and a huge axis that must not overflow
    let sheared = SE3::new(nalgebra::Matrix3::new(1.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), [0.0; 3].into());
    let text = msg(b.clone().joint("j2", JointKind::Revolute, "l1", "l2", sheared, z, lim).map(|_| ()));
    assert!(text.contains("rotation is not orthonormal"), "{text}");
    let text = msg(b.clone().frame("cam", "l1", sheared).map(|_| ()));
    assert!(text.contains("rotation is not orthonormal"), "{text}");
    let nan = Limits::position(f64::NAN, 1.0);
    assert!(b.clone().joint("j2", JointKind::Revolute, "l1", "l2", o, z, nan).is_err());
    let helical = JointKind::Helical { pitch: f64::INFINITY };
    let text = msg(b.clone().joint("j2", helical, "l1", "l2", o, z, lim).map(|_| ()));
    assert_eq!(text, "invalid pitch: joint 'j2' has pitch inf; it must be finite");

    let text = msg(b.clone().frame("l1", "base", o).map(|_| ()));
    assert_eq!(text, "invalid frame name: 'l1' is used twice; names must be unique");
    let text = msg(b.clone().frame("cam", "head", o).map(|_| ()));
    assert_eq!(text, "unknown link 'head'; valid names: base, l1, l1_tool");
    let nan_offset = SE3::from_translation([0.0, f64::NAN, 0.0].into());
    assert_eq!(
        msg(b.clone().frame("cam", "l1", nan_offset).map(|_| ())),
        "offset of frame 'cam' must be finite, got NaN at index 7"
    );

    let text = msg(b.build("flange"));
    assert_eq!(text, "unknown tip 'flange'; valid names: base, l1, l1_tool");
    // The failed calls left the builder as it was.
    let model = b.build("l1_tool").unwrap();
    assert_eq!(model.nq(), 1);
    assert_eq!(model.frame_names(), ["base", "l1", "l1_tool"]);
}

#[test]
fn model_copies_check_names() {
    let panda = robots::panda().unwrap();
    assert_eq!(
        msg(panda.with_tool("panda_hand", SE3::identity())),
        "invalid tool name: a frame named 'panda_hand' exists already; choose another name"
    );
    let text = msg(robots::planar2(1.0, -0.5));
    assert_eq!(text, "invalid link length: l2 = -0.5; link lengths must be positive and finite");
    assert!(robots::three_link(f64::NAN, 1.0, 1.0).is_err());
}

#[test]
fn batch_inputs_are_checked() {
    let panda = robots::panda().unwrap();
    let tip = panda.tip();
    let mut qs = panda.random_configurations(5, 1).unwrap();
    let mut poses = vec![0.0; 5 * 16];
    let mut jacs = vec![0.0; 5 * 42];

    let text = msg(panda.fk_batch(&qs[..34], tip, &mut poses));
    assert_eq!(text, "expected 35 values in a batch of 7-joint configurations (a multiple of 7), got 34");
    assert!(panda.jacobian_batch(&qs[..1], tip, Reference::World, &mut jacs).is_err());
    assert!(panda.fk_jacobian_batch(&qs[..8], tip, Reference::World, &mut poses, &mut jacs).is_err());

    qs[3 * 7 + 4] = f64::NAN;
    let want = "q[3] (joint 'panda_joint5') must be finite, got NaN at index 4";
    assert_eq!(msg(panda.fk_batch(&qs, tip, &mut poses)), want);
    assert_eq!(msg(panda.jacobian_batch(&qs, tip, Reference::Body, &mut jacs)), want);
    assert_eq!(msg(panda.fk_jacobian_batch(&qs, tip, Reference::Space, &mut poses, &mut jacs)), want);
    assert_eq!(msg(panda.check_batch(&qs)), want);
    qs[3 * 7 + 4] = 0.0;

    assert_eq!(msg(panda.fk_batch(&qs, tip, &mut poses[..16])), "expected 80 pose output values, got 16");
    assert_eq!(
        msg(panda.jacobian_batch(&qs, tip, Reference::World, &mut jacs[..41])),
        "expected 210 Jacobian output values, got 41"
    );
    let mut short = vec![0.0; 5 * 42 - 1];
    assert!(panda.fk_jacobian_batch(&qs, tip, Reference::World, &mut poses, &mut short).is_err());

    let fixed = ModelBuilder::new("rigid", "base").build("base").unwrap();
    assert!(msg(fixed.check_batch(&[])).contains("no joints"));
}

#[test]
fn urdf_errors_are_urdf_errors() {
    let err = Model::from_urdf_str("<robot", &UrdfOptions::default()).unwrap_err();
    assert!(matches!(&err, Error::Urdf(m) if m.starts_with("cannot parse the XML (line 1, column ")), "{err}");
    assert!(err.to_string().starts_with("URDF error: cannot parse the XML"));
}

#[test]
fn errors_are_comparable_and_cloneable() {
    let e = Error::Singular("gimbal lock".into());
    assert_eq!(e.clone(), e);
    assert_eq!(e.to_string(), "singular: gimbal lock");
}
