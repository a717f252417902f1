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
    let options = UrdfOptions { base: base.map(str::to_string), tip: tip.map(str::to_string), ..Default::default() };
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

/// The error of `r`, which must be an `InvalidParameter` naming `name`.
fn invalid<T: std::fmt::Debug>(r: diffik::Result<T>, name: &str) -> String {
    match r {
        Err(Error::InvalidParameter { name: n, reason }) if n == name => reason,
        other => panic!("expected an invalid {name}, got {other:?}"),
    }
}

#[test]
fn trajectories_that_would_sample_nan_are_refused() {
    use diffik::control::{Path, TimeScaling, Trajectory, Waypoints};
    let start = SE3::from_translation(Vector3::new(0.4, 0.0, 0.5));
    let end = SE3::from_translation(Vector3::new(10.4, 0.0, 0.5));
    let line = Path::Line { start, end };
    let trapezoid = |v_max, a_max| TimeScaling::Trapezoidal { v_max, a_max, w_max: 1.0, alpha_max: 1.0 };
    // a subnormal acceleration or speed bound: a duration of inf, a NaN pose
    assert!(invalid(Trajectory::new(line, trapezoid(1.0, 5e-324)), "a_max").contains("never end"));
    assert!(invalid(Trajectory::new(line, trapezoid(5e-324, 1.0)), "v_max").contains("never end"));
    // a quintic so short that 1 / T^2 overflows
    let quick = TimeScaling::Quintic { duration: 1e-200 };
    assert!(invalid(Trajectory::new(line, quick), "duration").contains("overflows"));
    // a circle of 1e200 rad; one whose radius x angle^2 overflows
    let circle = |center: Vector3<f64>, angle| Path::Circle { start, center, axis: Vector3::z(), angle };
    let second = TimeScaling::Quintic { duration: 1.0 };
    let far = circle(Vector3::new(0.4, 0.1, 0.5), 1e200);
    assert!(invalid(Trajectory::new(far, second), "angle").contains("at most 1.00e+06 rad"));
    let wide = Path::Circle {
        start: SE3::from_translation(Vector3::new(1e300, 0.0, 0.0)),
        center: Vector3::new(-1e300, 0.0, 0.0),
        axis: Vector3::z(),
        angle: 6.0,
    };
    assert!(Trajectory::new(wide, second).is_err());
    // what is accepted samples finite values everywhere
    for (path, timing) in [(line, trapezoid(1e-3, 1e-300)), (circle(Vector3::new(0.4, 0.1, 0.5), 9e5), second)] {
        let t = Trajectory::new(path, timing).unwrap();
        assert!(t.duration().is_finite());
        for s in [0.0, 0.3, 0.5, 0.9, 1.0] {
            let x = t.sample(s * t.duration()).unwrap();
            let pose = x.pose.translation.iter().chain(x.pose.rotation.iter());
            assert!(pose.chain(x.twist.iter()).chain(x.acceleration.iter()).all(|v| v.is_finite()), "{x:?}");
        }
    }
    // waypoints whose durations add up to more than a double
    let slow = TimeScaling::Trapezoidal { v_max: 2e-298, a_max: 1.0, w_max: 1.0, alpha_max: 1.0 };
    let huge = SE3::from_translation(Vector3::new(1e10, 0.0, 0.0));
    assert!(Trajectory::new(Path::Line { start, end: huge }, slow).unwrap().duration().is_finite());
    assert!(invalid(Waypoints::new(&[start, huge, start, huge, start], slow), "poses").contains("add up"));
}

#[test]
fn shapes_whose_distances_would_overflow_are_refused() {
    use diffik::collision::Shape;
    let bound = "at most 1.00e+06 m";
    assert!(invalid(Shape::capsule(0.1, 1e150), "capsule length").contains(bound));
    assert!(invalid(Shape::capsule(1e7, 0.1), "capsule radius").contains(bound));
    assert!(invalid(Shape::sphere(1e300), "sphere radius").contains(bound));
    assert!(invalid(Shape::cuboid(Vector3::new(1.0, 1.0, 1e200)), "box half extent along z").contains(bound));
    let (a, b) = (Vector3::new(-8e5, 0.0, 0.0), Vector3::new(8e5, 0.0, 0.0));
    assert!(invalid(Shape::capsule_between(a, b, 0.1), "capsule length").contains(bound));
    assert!(Shape::capsule_between(Vector3::new(1e200, 0.0, 0.0), Vector3::zeros(), 0.1).is_err());
    assert!(Shape::half_space(Vector3::z(), 1e300).is_err());
    let corners: Vec<Vector3<f64>> =
        (0..8).map(|i| Vector3::new(f64::from(i & 1), f64::from((i >> 1) & 1), f64::from(i >> 2)) * 1e150).collect();
    assert!(Shape::convex_hull(&corners).is_err());
    // a huge normal is a direction: scaled before it is normalised
    match Shape::half_space(Vector3::new(1e200, 1e200, 0.0), 0.0).unwrap() {
        Shape::HalfSpace { normal, .. } => {
            assert!((normal - Vector3::new(1.0, 1.0, 0.0) / 2f64.sqrt()).amax() < 1e-15, "{normal}")
        }
        other => panic!("{other:?}"),
    }
    assert!(invalid(Shape::half_space(Vector3::zeros(), 0.0), "half-space normal").contains("length 0"));
}

/// A binary STL of one tetrahedron.
fn tetrahedron_stl() -> Vec<u8> {
    let p = [[0.0f32, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]];
    let faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
    let mut out = vec![0u8; 80];
    out.extend_from_slice(&4u32.to_le_bytes());
    for f in faces {
        out.extend_from_slice(&[0u8; 12]);
        for v in f {
            for c in p[v] {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
        out.extend_from_slice(&[0u8; 2]);
    }
    out
}

#[test]
fn package_meshes_outside_the_package_directories_are_refused() {
    use diffik::collision::{CollisionModel, CollisionUrdfOptions};
    let root = std::env::temp_dir().join(format!("diffik-hostile-package-{}", std::process::id()));
    let package = root.join("pkg");
    std::fs::create_dir_all(package.join("meshes")).unwrap();
    std::fs::write(root.join("x.stl"), tetrahedron_stl()).unwrap();
    std::fs::write(package.join("meshes").join("m.stl"), tetrahedron_stl()).unwrap();
    let panda = robots::panda().unwrap();
    let urdf = |file: &str| {
        format!(
            r#"<robot name="p"><link name="panda_link0"/><link name="panda_link1">
               <collision><geometry><mesh filename="{file}"/></geometry></collision></link>
               <joint name="j" type="revolute"><parent link="panda_link0"/><child link="panda_link1"/>{LIMIT}</joint></robot>"#
        )
    };
    let options = CollisionUrdfOptions { package_dirs: vec![package.clone()], ..CollisionUrdfOptions::default() };
    // the package directory itself is named pkg, so package://pkg/meshes/m.stl is DIR/meshes/m.stl
    assert!(CollisionModel::from_urdf_str(&panda, &urdf("package://pkg/meshes/m.stl"), &options).is_ok());
    for escape in [
        "package://../x.stl",
        "package://pkg/../../x.stl",
        "package://pkg/meshes/../../x.stl",
        "package://pkg//etc/passwd",
    ] {
        match CollisionModel::from_urdf_str(&panda, &urdf(escape), &options) {
            Err(Error::Urdf(m)) => assert!(m.contains("leaves its package"), "{escape}: {m}"),
            other => panic!("{escape}: expected a URDF error, got {other:?}"),
        }
    }
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn controllers_refuse_what_they_cannot_run() {
    use diffik::control::{CartesianController, ControlOptions, Controller, Inverse, Law, MpcController, MpcOptions};
    use std::sync::Arc;
    // a model without joints
    let rigid = Arc::new(ModelBuilder::new("rigid", "base").build("base").unwrap());
    let clik = CartesianController::new(rigid.clone(), Law::Clik, ControlOptions::default());
    assert!(invalid(clik, "model").contains("no joints"));
    assert!(invalid(MpcController::new(rigid.clone(), MpcOptions::defaults(&rigid).unwrap()), "model")
        .contains("no joints"));
    // no screw axes
    assert!(invalid(Model::from_space_screws("s", SE3::identity(), &[]), "screw axes").contains("none"));
    // damping beyond any use
    let panda = Arc::new(robots::panda().unwrap());
    let damped = ControlOptions { inverse: Inverse::Dls { damping: 1e300 }, ..ControlOptions::default() };
    let reason = invalid(CartesianController::new(panda.clone(), Law::Clik, damped), "damping");
    assert!(reason.contains("at most 1.00e+06") && reason.contains("1.00e+300") && reason.len() < 200, "{reason}");
    // an MPC step so long that the costs overflow; costs that do
    let mut long = MpcOptions::defaults(&panda).unwrap();
    long.dt = 1e300;
    assert!(invalid(MpcController::new(panda.clone(), long), "dt").contains("at most 10 s"));
    let mut costly = MpcOptions::defaults(&panda).unwrap();
    costly.input_cost = 1e300;
    assert!(invalid(MpcController::new(panda.clone(), costly), "costs").contains("at most 1.00e+100"));
    // a NaN twist: an error naming it, not NaN rates with status ok
    let q = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8];
    let mut c =
        CartesianController::new(panda.clone(), Law::Transpose { alpha: None }, ControlOptions::default()).unwrap();
    let target = panda.fk(&mut panda.data(), &q).unwrap();
    c.set_target(target, nalgebra::Vector6::repeat(f64::NAN));
    match c.solve(&q, 0.01) {
        Err(Error::NonFinite { what, .. }) => assert_eq!(what, "target twist"),
        other => panic!("expected a NonFinite error, got {other:?}"),
    }
}

#[test]
fn track_asks_for_interrupts_by_time() {
    use diffik::control::{track, CartesianController, ControlOptions, Law, Sample, Timed};
    use std::sync::Arc;
    /// A trajectory whose every sample takes 10 ms: 1,024 steps would take 10 s.
    struct Slow(SE3);
    impl Timed for Slow {
        fn duration(&self) -> f64 {
            100.0
        }
        fn sample(&self, t: f64) -> diffik::Result<Sample> {
            std::thread::sleep(Duration::from_millis(10));
            Ok(Sample { t, pose: self.0, twist: nalgebra::Vector6::zeros(), acceleration: nalgebra::Vector6::zeros() })
        }
    }
    let panda = Arc::new(robots::panda().unwrap());
    let q = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8];
    let target = panda.fk(&mut panda.data(), &q).unwrap();
    let mut c = CartesianController::new(panda, Law::Clik, ControlOptions::default()).unwrap();
    let asked = std::cell::Cell::new(0);
    let second_time = || {
        asked.set(asked.get() + 1);
        asked.get() > 1
    };
    let start = Instant::now();
    let r = track(&mut c, &Slow(target), 0.01, &q, &second_time, &mut |_, _| {});
    assert_eq!(r.unwrap_err(), Error::Interrupted);
    assert!(start.elapsed() < Duration::from_secs(2), "stopped after {:?}", start.elapsed());
}
