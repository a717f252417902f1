//! Inputs built to break a loader or a kernel: deep XML, entity bombs, joint
//! cycles, overflowing axes and limits, huge counts, subnormal matrices,
//! non-rigid poses, endless names. Each ends in a clear error or a correct
//! answer, at once and in bounded memory.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::time::{Duration, Instant};

use diffik::analysis::{find_singularities, SearchOptions};
use diffik::{robots, Error, JointKind, Limits, Model, ModelBuilder, Reference, UrdfOptions, MAX_URDF_DEPTH, SE3};
use nalgebra::{Matrix3, Vector3};

fn load(text: &str, base: Option<&str>, tip: Option<&str>) -> diffik::Result<Model> {
    let options = UrdfOptions { base: base.map(str::to_string), tip: tip.map(str::to_string) };
    Model::from_urdf_str(text, &options)
}

/// The URDF error message of `text`, which must be refused within a second.
fn refused(text: &str, base: Option<&str>, tip: Option<&str>) -> String {
    let start = Instant::now();
    let err = load(text, base, tip).unwrap_err();
    assert!(start.elapsed() < Duration::from_secs(1), "took {:?}", start.elapsed());
    match err {
        Error::Urdf(m) => m,
        other => panic!("expected a URDF error, got {other:?}"),
    }
}

const LIMIT: &str = r#"<limit lower="-1" upper="1" effort="1" velocity="1"/>"#;

fn revolute(name: &str, parent: &str, child: &str, extra: &str) -> String {
    format!(
        r#"<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>{extra}{LIMIT}</joint>"#
    )
}

#[test]
fn deep_nesting_is_refused_at_the_depth_limit() {
    for depth in [20_000, 64_000] {
        let text =
            format!(r#"<robot name="r"><link name="a">{}{}</link></robot>"#, "<x>".repeat(depth), "</x>".repeat(depth));
        let m = refused(&text, None, None);
        assert!(m.contains(&format!("nested deeper than {MAX_URDF_DEPTH} levels")), "{m}");
    }
    let unclosed = format!(r#"<robot name="r"><link name="a">{}"#, "<x>".repeat(100_000));
    assert!(refused(&unclosed, None, None).contains("nested deeper"));
    // at the limit itself a document still loads (the extra elements are ignored)
    let inner = MAX_URDF_DEPTH - 2; // robot and link take two levels
    let ok =
        format!(r#"<robot name="r"><link name="a">{}{}</link></robot>"#, "<x>".repeat(inner), "</x>".repeat(inner));
    assert!(load(&ok, None, None).is_ok());
}

#[test]
fn entity_declarations_are_refused_unexpanded() {
    let e = "x".repeat(10_000);
    let uses = "&e;".repeat(10_000);
    let text = format!(
        r#"<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY e "{e}">]><robot name="{uses}"><link name="a"/></robot>"#
    );
    let m = refused(&text, None, None);
    assert!(m.contains("entity declarations"), "{m}");
}

#[test]
fn the_root_element_must_be_robot() {
    let m = refused(r#"<sdf><link name="a"/></sdf>"#, None, None);
    assert!(m.contains("root element is <sdf>"), "{m}");
}

#[test]
fn joint_cycles_off_the_root_are_refused() {
    let cycle = format!(
        r#"<robot name="c"><link name="r"/><link name="a"/><link name="b"/>{}{}</robot>"#,
        revolute("ab", "a", "b", ""),
        revolute("ba", "b", "a", "")
    );
    for (base, tip) in [(None, Some("a")), (Some("a"), None), (None, None), (Some("r"), Some("b"))] {
        let m = refused(&cycle, base, tip);
        assert!(m.contains("the joints form a cycle through links"), "{m}");
    }
    let self_loop =
        format!(r#"<robot name="c"><link name="r"/><link name="a"/>{}</robot>"#, revolute("aa", "a", "a", ""));
    assert!(refused(&self_loop, None, None).contains("cycle"));
}

#[test]
fn duplicate_names_and_empty_robots_are_refused() {
    let links = r#"<robot name="d"><link name="a"/><link name="a"/></robot>"#;
    assert!(refused(links, None, None).contains("link 'a' is defined twice"));
    let joints = format!(
        r#"<robot name="d"><link name="a"/><link name="b"/><link name="c"/>{}{}</robot>"#,
        revolute("j", "a", "b", ""),
        revolute("j", "b", "c", "")
    );
    assert!(refused(&joints, None, None).contains("joint 'j' is defined twice"));
    let empty = refused(r#"<robot name="e"/>"#, None, None);
    assert!(empty.contains("no links"), "{empty}");
}

#[test]
fn huge_axes_keep_their_direction() {
    let text = |axis: &str| {
        format!(
            r#"<robot name="h"><link name="r"/><link name="a"/>{}</robot>"#,
            revolute("j", "r", "a", &format!(r#"<axis xyz="{axis}"/>"#))
        )
    };
    let reference = load(&text("1 1 0"), None, None).unwrap();
    for axis in ["1e300 1e300 0", "1.7e308 1.7e308 0", "3 3 0"] {
        let m = load(&text(axis), None, None).unwrap();
        let (mut d, mut dr) = (m.data(), reference.data());
        let j = m.jacobian(&mut d, &[0.3], Reference::World).unwrap().clone();
        let jr = reference.jacobian(&mut dr, &[0.3], Reference::World).unwrap();
        assert!((j - jr).amax() < 1e-15, "{axis}");
    }
    let mut b = ModelBuilder::new("h", "r");
    let e =
        b.joint("j", JointKind::Revolute, "r", "a", SE3::identity(), [1e-13, 0.0, 0.0], Limits::position(-1.0, 1.0));
    assert!(e.unwrap_err().to_string().contains("zero axis"));
}

#[test]
fn random_configurations_within_extreme_limits_and_counts() {
    let mut b = ModelBuilder::new("wide", "r");
    b.joint("j", JointKind::Prismatic, "r", "a", SE3::identity(), [0.0, 0.0, 1.0], Limits::position(-1e308, 1e308))
        .unwrap();
    let m = b.build("a").unwrap();
    let qs = m.random_configurations(1000, 1).unwrap();
    assert!(qs.iter().all(|q| q.is_finite() && m.within_limits(&[*q])));
    assert!(qs.iter().any(|&q| q < -1e307) && qs.iter().any(|&q| q > 1e307));
    let panda = robots::panda().unwrap();
    for count in [usize::MAX, 1 << 61, 1 << 40] {
        match panda.random_configurations(count, 0) {
            Err(Error::OutOfMemory { count: c, .. }) => assert_eq!(c, count as u128),
            other => panic!("expected OutOfMemory, got {:?}", other.map(|v| v.len())),
        }
    }
    let options = SearchOptions { starts: 1 << 62, ..SearchOptions::default() };
    let err = find_singularities(&panda, &options).unwrap_err().to_string();
    assert!(err.contains("expected 1 to 1000000 starts"), "{err}");
}

#[test]
fn poses_must_be_rigid_transforms() {
    let panda = robots::panda().unwrap();
    let doubled = SE3::new(Matrix3::identity() * 2.0, Vector3::zeros());
    for err in [
        panda.with_tool("t", doubled).unwrap_err(),
        Model::from_space_screws("s", doubled, &[]).unwrap_err(),
        Model::from_body_screws("s", doubled, &[]).unwrap_err(),
    ] {
        assert!(err.to_string().contains("rotation is not orthonormal"), "{err}");
    }
    // single-precision rounding of a rotation is accepted and made exact
    let r = diffik::spatial::rpy_matrix(0.3, -0.2, 1.1).map(|v| v as f32 as f64);
    let tool = panda.with_tool("t", SE3::new(r, Vector3::new(0.0, 0.0, 0.1))).unwrap();
    let mut d = tool.data();
    let pose = tool.fk(&mut d, &tool.neutral()).unwrap();
    assert!((pose.rotation.transpose() * pose.rotation - Matrix3::identity()).amax() < 1e-14);
}

#[test]
fn long_names_are_cut_in_messages() {
    let panda = robots::panda().unwrap();
    let name = "x".repeat(1_000_000);
    let err = panda.frame_id(&name).unwrap_err().to_string();
    assert!(err.len() < 2_000 && err.contains("(1000000 characters)"), "{}", err.len());
}

#[test]
fn long_work_stops_when_asked() {
    use diffik::analysis::find_singularities_until;
    use diffik::ik::IkOptions;
    let panda = robots::panda().unwrap();
    let options = SearchOptions { starts: 1_000_000, ..SearchOptions::default() };
    let start = Instant::now();
    assert_eq!(find_singularities_until(&panda, &options, &|| true).unwrap_err(), Error::Interrupted);
    assert!(start.elapsed() < Duration::from_secs(1));
    // an unreachable target with a budget of a million restarts
    let far = SE3::from_translation(Vector3::new(5.0, 0.0, 0.0));
    let budget = IkOptions { max_restarts: 1_000_000, max_time: None, ..IkOptions::default() };
    let asked = std::cell::Cell::new(0);
    let stop_after_three = || {
        asked.set(asked.get() + 1);
        asked.get() > 3
    };
    assert_eq!(panda.ik_until(&far, None, &budget, &stop_after_three).unwrap_err(), Error::Interrupted);
    // not asked: the same call with a small budget is a status, not an error
    let small = IkOptions { max_restarts: 3, ..budget };
    let r = panda.ik_until(&far, None, &small, &|| false).unwrap();
    assert!(!r.success);
}
