//! Loading chains from URDF: trees, tips and bases, unsupported and invalid
//! joints, fixed frames; and the real Panda, UR5 and iiwa descriptions
//! against the built-in models.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::f64::consts::{FRAC_PI_2, PI};
use std::path::PathBuf;

use common::{assert_close, assert_pose_close, cases, exp_so3, fd_jacobian, random_q, Rng, SEED};
use diffik::{robots, Error, JointKind, Model, Reference, UrdfOptions, SE3};
use nalgebra::{Matrix3, Vector3};

// ---------------------------------------------------------------------------
// A URDF generated from a table, and its kinematics written out by hand.

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
}

struct J {
    name: &'static str,
    kind: Kind,
    parent: &'static str,
    child: &'static str,
    xyz: [f64; 3],
    rpy: [f64; 3],
    axis: [f64; 3],
    limits: Option<(f64, f64)>,
    mimic: Option<&'static str>,
}

#[allow(clippy::too_many_arguments)] // a table row, one argument per URDF attribute
const fn j(
    name: &'static str,
    kind: Kind,
    parent: &'static str,
    child: &'static str,
    xyz: [f64; 3],
    rpy: [f64; 3],
    axis: [f64; 3],
    limits: Option<(f64, f64)>,
) -> J {
    J { name, kind, parent, child, xyz, rpy, axis, limits, mimic: None }
}

/// Two arms on a yawing torso, a head, and a gripper with a mimic finger.
fn twin_arms() -> Vec<J> {
    use Kind::*;
    let z = [0.0; 3];
    vec![
        j("torso_yaw", Revolute, "base", "torso", [0.0, 0.0, 0.5], z, [0.0, 0.0, 1.0], Some((-2.0, 2.0))),
        j("head_mount", Fixed, "torso", "head", [0.0, 0.0, 0.4], [0.0, 0.0, 0.3], z, None),
        j(
            "l_shoulder",
            Revolute,
            "torso",
            "l1",
            [0.0, 0.25, 0.3],
            [-1.2, 0.0, 0.1],
            [0.0, 1.0, 0.0],
            Some((-1.5, 1.5)),
        ),
        j("l_flange_mount", Fixed, "l1", "l1_flange", [0.3, 0.0, 0.0], [0.2, -0.1, 0.4], z, None),
        j("l_elbow", Revolute, "l1_flange", "l2", [0.05, 0.0, 0.0], z, [0.6, 0.0, 0.8], Some((-2.5, 0.5))),
        j("l_tool_mount", Fixed, "l2", "l_tool", [0.25, 0.0, 0.0], [0.0, FRAC_PI_2, 0.0], z, None),
        j("l_finger_a", Prismatic, "l_tool", "l_finger1", [0.0, 0.02, 0.05], z, [0.0, 1.0, 0.0], Some((0.0, 0.04))),
        J {
            mimic: Some("l_finger_a"),
            ..j(
                "l_finger_b",
                Prismatic,
                "l_tool",
                "l_finger2",
                [0.0, -0.02, 0.05],
                z,
                [0.0, -1.0, 0.0],
                Some((0.0, 0.04)),
            )
        },
        j(
            "r_shoulder",
            Revolute,
            "torso",
            "r1",
            [0.0, -0.25, 0.3],
            [1.2, 0.0, -0.1],
            [0.0, 1.0, 0.0],
            Some((-1.5, 1.5)),
        ),
        j("r_elbow", Continuous, "r1", "r2", [0.3, 0.0, 0.0], z, [0.0, 0.0, 1.0], None),
        j("r_slide", Prismatic, "r2", "r_tool", [0.2, 0.0, 0.0], [0.0, 0.0, 0.5], [1.0, 0.0, 0.0], Some((-0.1, 0.2))),
    ]
}

fn links_of(joints: &[J]) -> Vec<&'static str> {
    let mut links = vec![joints[0].parent];
    links.extend(joints.iter().map(|j| j.child));
    links
}

fn urdf(name: &str, joints: &[J]) -> String {
    let mut s = format!("<?xml version=\"1.0\"?>\n<robot name=\"{name}\">\n");
    for l in links_of(joints) {
        s += &format!("  <link name=\"{l}\"/>\n");
    }
    for j in joints {
        let kind = match j.kind {
            Kind::Revolute => "revolute",
            Kind::Continuous => "continuous",
            Kind::Prismatic => "prismatic",
            Kind::Fixed => "fixed",
        };
        s += &format!("  <joint name=\"{}\" type=\"{kind}\">\n", j.name);
        s += &format!("    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n", j.parent, j.child);
        let [x, y, z] = j.xyz;
        let [r, p, w] = j.rpy;
        s += &format!("    <origin xyz=\"{x} {y} {z}\" rpy=\"{r} {p} {w}\"/>\n");
        if j.kind != Kind::Fixed {
            let [a, b, c] = j.axis;
            s += &format!("    <axis xyz=\"{a} {b} {c}\"/>\n");
        }
        if let Some((lo, hi)) = j.limits {
            s += &format!("    <limit lower=\"{lo}\" upper=\"{hi}\" effort=\"10\" velocity=\"2\"/>\n");
        }
        if let Some(m) = j.mimic {
            s += &format!("    <mimic joint=\"{m}\" multiplier=\"1\" offset=\"0\"/>\n");
        }
        s += "  </joint>\n";
    }
    s + "</robot>\n"
}

fn rpy(r: [f64; 3]) -> Matrix3<f64> {
    exp_so3(&(Vector3::z() * r[2])) * exp_so3(&(Vector3::y() * r[1])) * exp_so3(&(Vector3::x() * r[0]))
}

/// Pose of `link` in `base` by URDF semantics: each joint is origin * motion(q).
fn hand_pose(joints: &[J], base: &str, link: &str, model: &Model, q: &[f64]) -> SE3 {
    let names = model.joint_names();
    let mut t = SE3::identity();
    let mut current = link;
    while current != base {
        let j = joints.iter().find(|j| j.child == current).expect("link has a parent joint");
        let origin = SE3::new(rpy(j.rpy), Vector3::from(j.xyz));
        let axis = Vector3::from(j.axis).normalize();
        let motion = match j.kind {
            Kind::Fixed => SE3::identity(),
            kind => {
                let i = names.iter().position(|n| n == j.name).expect("moving joint on the chain");
                if kind == Kind::Prismatic {
                    SE3::from_translation(axis * q[i])
                } else {
                    SE3::new(exp_so3(&(axis * q[i])), Vector3::zeros())
                }
            }
        };
        t = origin.mul(&motion).mul(&t);
        current = j.parent;
    }
    t
}

fn load(text: &str, base: Option<&str>, tip: Option<&str>) -> diffik::Result<Model> {
    Model::from_urdf_str(
        text,
        &UrdfOptions { base: base.map(String::from), tip: tip.map(String::from), ..Default::default() },
    )
}

#[test]
fn a_tree_loads_each_arm_by_its_tip() {
    let table = twin_arms();
    let text = urdf("twin", &table);
    let mut rng = Rng::new(SEED);
    let arms = [
        ("l_tool", vec!["torso_yaw", "l_shoulder", "l_elbow"]),
        ("r_tool", vec!["torso_yaw", "r_shoulder", "r_elbow", "r_slide"]),
    ];
    for (tip, joints) in arms {
        let model = load(&text, None, Some(tip)).unwrap();
        assert_eq!(model.name(), "twin");
        assert_eq!(model.joint_names(), joints);
        assert_eq!(model.tip_frame().name, tip);
        assert_eq!(model.base_frame().name, "base");
        let mut data = model.data();
        for _ in 0..cases() {
            let q = random_q(&model, &mut rng);
            // Every frame of the model (chain links and fixed frames) where URDF puts it.
            for frame in model.frames() {
                let id = model.frame_id(&frame.name).unwrap();
                let got = model.fk_frame(&mut data, &q, id).unwrap();
                let want = hand_pose(&table, "base", &frame.name, &model, &q);
                assert_pose_close(&got, &want, 1e-14, &format!("{tip}: frame {}", frame.name));
            }
            for reference in [Reference::World, Reference::Body, Reference::Space] {
                let jac = model.jacobian(&mut data, &q, reference).unwrap().clone();
                assert_close(&jac, &fd_jacobian(&model, &q, model.tip(), reference, 1e-6), 1e-8, tip);
            }
        }
    }
}

#[test]
fn fixed_joints_fold_into_frames() {
    let text = urdf("twin", &twin_arms());
    let left = load(&text, None, Some("l_tool")).unwrap();
    let names = left.frame_names();
    for want in ["base", "torso", "head", "l1", "l1_flange", "l2", "l_tool"] {
        assert!(names.iter().any(|n| n == want), "frame '{want}' missing from {names:?}");
    }
    for absent in ["r1", "l_finger1", "l_finger2"] {
        assert!(!names.iter().any(|n| n == absent), "frame '{absent}' should not be on the left arm");
    }
    let parent = |n: &str| left.frame(left.frame_id(n).unwrap()).unwrap().parent_joint;
    assert_eq!(parent("base"), None);
    assert_eq!(parent("head"), Some(0));
    assert_eq!(parent("l1_flange"), Some(1));
    assert_eq!(parent("l_tool"), Some(2));
    // The fixed tool frame: pi/2 about y from l2, 0.25 m along l2's x.
    let mut data = left.data();
    let q = [0.3, -0.4, 0.2];
    let l2 = left.fk_frame(&mut data, &q, left.frame_id("l2").unwrap()).unwrap();
    let tool = left.fk(&mut data, &q).unwrap();
    let rel = l2.inverse().mul(&tool);
    #[rustfmt::skip]
    let ry = Matrix3::new(
        0.0, 0.0, 1.0,
        0.0, 1.0, 0.0,
        -1.0, 0.0, 0.0,
    );
    assert_close(&rel.rotation, &ry, 1e-15, "l_tool rotation in l2");
    assert_close(&rel.translation, &Vector3::new(0.25, 0.0, 0.0), 1e-15, "l_tool position in l2");
}

#[test]
fn no_tip_loads_the_whole_tree_in_pinocchios_joint_order() {
    let text = urdf("twin", &twin_arms());
    let tree = load(&text, None, None).unwrap();
    // Depth first from the root, a link's child joints by name (l_ before r_), the
    // mimic finger following its master (no entry of its own in q).
    assert_eq!(
        tree.joint_names(),
        ["torso_yaw", "l_shoulder", "l_elbow", "l_finger_a", "l_finger_b", "r_shoulder", "r_elbow", "r_slide"]
    );
    assert_eq!(tree.parents(), &[None, Some(0), Some(1), Some(2), Some(2), Some(0), Some(5), Some(6)]);
    assert_eq!((tree.nq(), tree.nv()), (7, 7));
    assert!(!tree.is_chain() && !tree.has_one_value_joints());
    assert_eq!(tree.idx_q(4), tree.idx_q(3));
    // The tip is the last leaf in joint order; every link is a frame.
    assert_eq!(tree.tip_frame().name, "r_tool");
    for link in ["head", "l1_flange", "l_tool", "l_finger1", "l_finger2", "r2"] {
        assert!(tree.frame_id(link).is_ok(), "{link}");
    }
    // Below r1 there is a single leaf, which becomes the tip.
    let right = load(&text, Some("r1"), None).unwrap();
    assert_eq!(right.tip_frame().name, "r_tool");
    assert_eq!(right.joint_names(), ["r_elbow", "r_slide"]);
    assert!(right.is_chain());
}

#[test]
fn a_chain_cut_from_the_tree_equals_the_chain_loaded_with_base_and_tip() {
    let text = urdf("twin", &twin_arms());
    let tree = load(&text, None, None).unwrap();
    for (base, tip) in [("base", "r_tool"), ("torso", "l_tool"), ("l1_flange", "l_tool"), ("base", "head")] {
        let loaded = load(&text, Some(base), Some(tip)).unwrap();
        let cut = tree.chain(base, tip).unwrap();
        assert_eq!(cut.joint_names(), loaded.joint_names(), "{base} -> {tip}");
        let joints = tree.chain_joints(base, tip).unwrap();
        let (mut dc, mut dl, mut dt) = (cut.data(), loaded.data(), tree.data());
        for q in tree.random_configurations(20, 5).unwrap().chunks(tree.nq()) {
            let qc: Vec<f64> = joints.iter().map(|&j| q[tree.idx_q(j).unwrap()]).collect();
            let a = cut.fk(&mut dc, &qc).unwrap();
            let b = loaded.fk(&mut dl, &qc).unwrap();
            assert!((a.to_matrix() - b.to_matrix()).amax() < 1e-14, "{base} -> {tip}");
            // and the cut chain's pose is the tree's, seen from the chain's base
            let from = tree.fk_frame(&mut dt, q, tree.frame_id(base).unwrap()).unwrap();
            let to = tree.fk_frame(&mut dt, q, tree.frame_id(tip).unwrap()).unwrap();
            assert!((from.inverse().mul(&to).to_matrix() - a.to_matrix()).amax() < 1e-14);
        }
    }
    let err = tree.chain_joints("l1", "r_tool").unwrap_err().to_string();
    assert!(err.contains("not on the path"), "{err}");
}

#[test]
fn unknown_tip_or_base_lists_the_links() {
    let text = urdf("twin", &twin_arms());
    let cases = [(None, Some("hand"), "tip link", "hand"), (Some("pelvis"), Some("l_tool"), "base link", "pelvis")];
    for (base, tip, kind, unknown) in cases {
        let err = load(&text, base, tip).unwrap_err();
        match &err {
            Error::UnknownName { kind: k, name, available } => {
                assert_eq!(*k, kind);
                assert_eq!(name, unknown);
                assert_eq!(available.len(), 12);
                assert!(available.iter().any(|l| l == "l_tool") && available.iter().any(|l| l == "torso"));
            }
            other => panic!("expected UnknownName, got {other:?}"),
        }
        assert!(err.to_string().contains("valid names: base, torso"), "{err}");
    }
}

#[test]
fn tip_must_be_below_base() {
    let text = urdf("twin", &twin_arms());
    let err = load(&text, Some("l1"), Some("r_tool")).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("'r_tool' is not below base 'l1'"), "{msg}");
    assert!(msg.contains("l1_flange") && msg.contains("l_tool"), "links below l1 should be listed: {msg}");
    // Nor may the tip sit above the base.
    let err = load(&text, Some("l2"), Some("torso")).unwrap_err();
    assert!(err.to_string().contains("not below base"), "{err}");
}

#[test]
fn mimic_joints_follow_their_master_or_stand_alone() {
    let text = urdf("twin", &twin_arms());
    // On a chain without its master, a mimic joint is refused, saying what to do.
    let err = load(&text, None, Some("l_finger2")).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, Error::Urdf(_)), "{msg}");
    assert!(msg.contains("l_finger_b") && msg.contains("mimics 'l_finger_a'") && msg.contains("mimic=False"), "{msg}");
    // Loaded as joints of their own, it is an ordinary prismatic joint.
    let own =
        Model::from_urdf_str(&text, &UrdfOptions { tip: Some("l_finger2".into()), mimic: false, ..Default::default() })
            .unwrap();
    assert_eq!(own.nq(), 4);
    let finger = load(&text, None, Some("l_finger1")).unwrap();
    assert_eq!(finger.nq(), 4);
    assert_eq!(finger.joints()[3].kind, JointKind::Prismatic);
    assert_eq!((finger.joints()[3].lower, finger.joints()[3].upper), (0.0, 0.04));
    // In the tree, the mimic finger moves with its master: its column of the
    // Jacobian is the master's, and moving the master moves it.
    let tree = load(&text, None, None).unwrap();
    let f2 = tree.frame_id("l_finger2").unwrap();
    let a = tree.joint_id("l_finger_a").unwrap();
    let col = tree.idx_v(a).unwrap();
    let mut data = tree.data();
    let mut q = tree.neutral();
    let p0 = tree.fk_frame(&mut data, &q, f2).unwrap().translation;
    q[tree.idx_q(a).unwrap()] += 0.01;
    let p1 = tree.fk_frame(&mut data, &q, f2).unwrap().translation;
    let j = tree.frame_jacobian(&mut data, &q, f2, Reference::World).unwrap();
    let predicted = Vector3::new(j[(0, col)], j[(1, col)], j[(2, col)]) * 0.01;
    assert!(((p1 - p0) - predicted).amax() < 1e-12, "{} vs {predicted}", p1 - p0);
    assert!((p1 - p0).norm() > 9e-3);
    // The right arm does not touch the mimic finger.
    assert!(load(&text, None, Some("r_tool")).is_ok());
}

/// A one-joint robot with the given joint element body.
fn one_joint(kind: &str, inner: &str) -> String {
    format!(
        "<robot name=\"one\"><link name=\"a\"/><link name=\"b\"/>\
         <joint name=\"j\" type=\"{kind}\"><parent link=\"a\"/><child link=\"b\"/>{inner}</joint></robot>"
    )
}

const LIMIT: &str = "<limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>";

#[test]
fn a_zero_axis_is_an_error() {
    let err = load(&one_joint("revolute", &format!("<axis xyz=\"0 0 0\"/>{LIMIT}")), None, None).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, Error::Urdf(_)), "{msg}");
    assert!(msg.contains("joint 'j'") && msg.contains("zero axis"), "{msg}");
}

#[test]
fn a_revolute_or_prismatic_joint_needs_limits() {
    for kind in ["revolute", "prismatic"] {
        let err = load(&one_joint(kind, "<axis xyz=\"0 0 1\"/>"), None, None).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, Error::Urdf(_)), "{msg}");
        assert!(msg.contains("joint 'j'") && msg.contains("lower < upper") && msg.contains("continuous"), "{msg}");
    }
    let reversed = "<axis xyz=\"0 0 1\"/><limit lower=\"1\" upper=\"-1\" effort=\"1\" velocity=\"1\"/>";
    assert!(load(&one_joint("revolute", reversed), None, None).is_err());
}

#[test]
fn an_unsupported_joint_type_on_the_chain_is_an_error() {
    for kind in ["floating", "planar"] {
        let err = load(&one_joint(kind, ""), None, None).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("joint 'j'") && msg.contains("supported: revolute, continuous, prismatic, fixed"),
            "{msg}"
        );
    }
}

#[test]
fn a_non_normalised_axis_is_normalised() {
    let scaled =
        load(&one_joint("revolute", &format!("<axis xyz=\"0 3 4\"/>{LIMIT}<origin xyz=\"1 0 0\"/>")), None, None)
            .unwrap();
    let unit = Vector3::new(0.0, 0.6, 0.8);
    assert_close(&scaled.joints()[0].axis, &unit, 1e-15, "stored axis");
    let mut data = scaled.data();
    for q in [-0.9, 0.1, 0.7] {
        let t = scaled.fk(&mut data, &[q]).unwrap();
        // A rotation by q (not 5 q) about the unit axis.
        assert_close(&t.rotation, &exp_so3(&(unit * q)), 1e-15, "rotation");
        assert_close(&t.translation, &Vector3::new(1.0, 0.0, 0.0), 1e-15, "translation");
    }
}

#[test]
fn a_continuous_joint_has_no_limits_and_samples_in_minus_pi_pi() {
    let text = urdf("twin", &twin_arms());
    let right = load(&text, None, Some("r_tool")).unwrap();
    let elbow = &right.joints()[2];
    assert_eq!(elbow.kind, JointKind::Continuous);
    assert_eq!((elbow.lower, elbow.upper), (f64::NEG_INFINITY, f64::INFINITY));
    assert!(!elbow.is_bounded());
    let n = 400;
    let qs = right.random_configurations(n, 7).unwrap();
    assert_eq!(qs.len(), n * 4);
    let elbows: Vec<f64> = qs.chunks(4).map(|q| q[2]).collect();
    assert!(elbows.iter().all(|q| (-PI..=PI).contains(q)));
    let (lo, hi) = elbows.iter().fold((f64::MAX, f64::MIN), |(a, b), &q| (a.min(q), b.max(q)));
    assert!(lo < -3.0 && hi > 3.0, "samples should fill [-pi, pi], got [{lo}, {hi}]");
    assert!(qs.chunks(4).all(|q| right.within_limits(q)));
    // A continuous joint with a limit element still has no limits.
    let m = load(&one_joint("continuous", &format!("<axis xyz=\"0 0 1\"/>{LIMIT}")), None, None).unwrap();
    assert_eq!((m.lower()[0], m.upper()[0]), (f64::NEG_INFINITY, f64::INFINITY));
}

#[test]
fn malformed_xml_gives_the_xml_readers_message_and_position() {
    for (bad, says) in [
        ("<robot name=\"x\"><link name=\"a\"></robot>", "(line 1, column 32): Unexpected closing tag"),
        ("not xml at all", "(line 1, column 1): Unexpected characters outside the root element"),
        ("", "no root element found"),
    ] {
        // the URDF reader refuses each too; the guard refuses it first, with a position
        assert!(urdf_rs::read_from_string(bad).is_err());
        match load(bad, None, None).unwrap_err() {
            Error::Urdf(msg) => assert!(msg.contains("cannot parse the XML") && msg.contains(says), "{msg}"),
            other => panic!("expected Error::Urdf, got {other:?}"),
        }
    }
}

#[test]
fn parse_errors_name_the_line() {
    let unclosed = "<robot name=\"x\">\n<link name=\"a\">\n</robot>";
    let err = load(unclosed, None, None).unwrap_err().to_string();
    assert!(err.contains("(line 3, column "), "{err}");
    let two = "<robot name=\"x\"><link name=\"a\"/><link name=\"b\"/>\n";
    let kind = format!("{two}<joint name=\"j\" type=\"hinge\"><parent link=\"a\"/><child link=\"b\"/></joint></robot>");
    let err = load(&kind, None, None).unwrap_err().to_string();
    assert!(err.contains("(line 2)") && err.contains("hinge"), "{err}");
    let xyz = format!(
        "{two}\n\n<joint name=\"j\" type=\"fixed\"><origin xyz=\"1 2\"/><parent link=\"a\"/>\
         <child link=\"b\"/></joint></robot>"
    );
    let err = load(&xyz, None, None).unwrap_err().to_string();
    assert!(err.contains("(line 4)") && err.contains("expected 3"), "{err}");
}

#[test]
fn broken_trees_are_errors() {
    let missing = "<robot name=\"x\"><link name=\"a\"/><joint name=\"j\" type=\"fixed\">\
                   <parent link=\"a\"/><child link=\"ghost\"/></joint></robot>";
    let err = load(missing, None, None).unwrap_err();
    assert!(err.to_string().contains("'ghost', which is not defined"), "{err}");
    let two_roots = "<robot name=\"x\"><link name=\"a\"/><link name=\"b\"/></robot>";
    let err = load(two_roots, None, None).unwrap_err();
    assert!(err.to_string().contains("several root links (a, b)"), "{err}");
    // With a base given, the other root does not matter.
    let only_base = load(two_roots, Some("b"), None).unwrap();
    assert_eq!(only_base.nq(), 0);
}

#[test]
fn a_missing_file_is_an_error_naming_it() {
    let err = Model::from_urdf_file("/nonexistent/robot.urdf", &UrdfOptions::default()).unwrap_err();
    assert!(matches!(&err, Error::Urdf(m) if m.contains("/nonexistent/robot.urdf")), "{err}");
}

// ---------------------------------------------------------------------------
// Real robot descriptions, when installed (example-robot-data, pybullet).

/// Directories that may hold `cmeel.prefix/...` and `pybullet_data/...`:
/// `DIFFIK_ROBOT_DATA` (a path list), then Python's site-packages.
fn data_roots() -> Vec<PathBuf> {
    let mut roots: Vec<PathBuf> =
        std::env::var_os("DIFFIK_ROBOT_DATA").map(|v| std::env::split_paths(&v).collect()).unwrap_or_default();
    let script = "import site, sys; print('\\n'.join(site.getsitepackages() + [site.getusersitepackages()]))";
    for python in ["python3", "python"] {
        if let Ok(out) = std::process::Command::new(python).args(["-c", script]).output() {
            if out.status.success() {
                roots.extend(String::from_utf8_lossy(&out.stdout).lines().map(PathBuf::from));
                break;
            }
        }
    }
    roots
}

fn find_robot_file(relative: &str) -> Option<PathBuf> {
    let found = data_roots().into_iter().map(|r| r.join(relative)).find(|p| p.is_file());
    if found.is_none() {
        println!("skipped: {relative} not found (set DIFFIK_ROBOT_DATA to the directory that holds it)");
    }
    found
}

/// Replaces the 12-digit multiples of pi that some URDF files carry with full precision.
fn full_precision_pi(text: &str) -> String {
    let mut s = text.to_string();
    for (short, exact) in [("6.28318530718", 2.0 * PI), ("3.14159265359", PI), ("1.57079632679", FRAC_PI_2)] {
        s = s.replace(short, &format!("{exact}"));
    }
    s
}

/// FK of every common frame and the three tip Jacobians agree within `tol`.
fn assert_same_kinematics(builtin: &Model, loaded: &Model, tol: f64, what: &str) {
    assert_eq!(builtin.joint_names(), loaded.joint_names(), "{what}: joint names");
    assert_eq!(builtin.tip_frame().name, loaded.tip_frame().name, "{what}: tip");
    let mut rng = Rng::new(SEED ^ 0xF11E);
    let (mut d1, mut d2) = (builtin.data(), loaded.data());
    let common: Vec<String> = builtin.frame_names().into_iter().filter(|n| loaded.frame_names().contains(n)).collect();
    assert_eq!(common.len(), builtin.frames().len(), "{what}: every built-in frame is in the URDF");
    for _ in 0..cases() {
        let q = random_q(builtin, &mut rng);
        for name in &common {
            let a = builtin.fk_frame(&mut d1, &q, builtin.frame_id(name).unwrap()).unwrap();
            let b = loaded.fk_frame(&mut d2, &q, loaded.frame_id(name).unwrap()).unwrap();
            assert_pose_close(&a, &b, tol, &format!("{what}: frame {name}"));
        }
        for reference in [Reference::World, Reference::Body, Reference::Space] {
            let a = builtin.jacobian(&mut d1, &q, reference).unwrap();
            let b = loaded.jacobian(&mut d2, &q, reference).unwrap();
            assert_close(a, b, tol, &format!("{what}: {reference:?} Jacobian"));
        }
    }
}

#[test]
fn panda_builtin_matches_its_urdf() {
    let Some(path) = find_robot_file("cmeel.prefix/share/example-robot-data/robots/panda_description/urdf/panda.urdf")
    else {
        return;
    };
    let options = UrdfOptions { base: None, tip: Some("panda_link8".into()), ..Default::default() };
    let loaded = Model::from_urdf_file(&path, &options).unwrap();
    let builtin = robots::panda().unwrap();
    assert_same_kinematics(&builtin, &loaded, 1e-12, "panda");
    for (a, b) in builtin.joints().iter().zip(loaded.joints()) {
        assert_eq!((a.lower, a.upper, a.velocity, a.effort), (b.lower, b.upper, b.velocity, b.effort), "{}", a.name);
    }
}

#[test]
fn ur5_builtin_matches_its_urdf() {
    let Some(path) = find_robot_file("cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf")
    else {
        return;
    };
    let options = UrdfOptions { base: Some("base_link".into()), tip: Some("tool0".into()), ..Default::default() };
    let text = std::fs::read_to_string(&path).unwrap();
    let builtin = robots::ur5().unwrap();
    // The file writes pi with 12 digits (1.57079632679 is 4.9e-12 short of pi/2).
    let as_written = Model::from_urdf_str(&text, &options).unwrap();
    assert_same_kinematics(&builtin, &as_written, 1e-10, "ur5 (as written)");
    let exact = Model::from_urdf_str(&full_precision_pi(&text), &options).unwrap();
    assert_same_kinematics(&builtin, &exact, 1e-12, "ur5 (full-precision pi)");
    for (a, b) in builtin.joints().iter().zip(exact.joints()) {
        assert_eq!((a.lower, a.upper, a.velocity, a.effort), (b.lower, b.upper, b.velocity, b.effort), "{}", a.name);
    }
}

#[test]
fn iiwa14_builtin_matches_its_urdf() {
    let Some(path) = find_robot_file("pybullet_data/kuka_iiwa/model.urdf") else {
        return;
    };
    let options = UrdfOptions { base: None, tip: Some("lbr_iiwa_link_7".into()), ..Default::default() };
    let text = std::fs::read_to_string(&path).unwrap();
    let builtin = robots::iiwa14().unwrap();
    let as_written = Model::from_urdf_str(&text, &options).unwrap();
    assert_same_kinematics(&builtin, &as_written, 1e-10, "iiwa14 (as written)");
    let exact = Model::from_urdf_str(&full_precision_pi(&text), &options).unwrap();
    assert_same_kinematics(&builtin, &exact, 1e-12, "iiwa14 (full-precision pi)");
    // Position limits as in the file (12 significant digits); the file's
    // velocity and effort limits are placeholders, the built-in's come from KUKA's data sheet.
    for (a, b) in builtin.joints().iter().zip(exact.joints()) {
        assert!((a.lower - b.lower).abs() < 1e-11 && (a.upper - b.upper).abs() < 1e-11, "{}", a.name);
    }
}
