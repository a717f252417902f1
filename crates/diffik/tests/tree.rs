//! Kinematic trees with every joint kind: forward kinematics by the
//! definition (products along each support path), Jacobians against finite
//! differences through `integrate`, the configuration space's `integrate`/
//! `difference` pair, and the byte form. Pinocchio's figures for the same
//! URDFs are checked in python/tests/test_tree_pinocchio.py.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{assert_close, cases, fd_jacobian, Rng, SEED};
use diffik::{JointKind, Limits, Model, ModelBuilder, Reference, SE3};
use nalgebra::{Matrix3xX, Matrix6xX, Vector3};

/// A tree with one joint of each kind: a free-flyer body with two branches,
/// one arm (revolute, prismatic, a spherical wrist, a helical tool and a
/// mimic finger) and one leg on a planar joint then a continuous one.
fn every_kind() -> Model {
    let p = |xyz: [f64; 3], rpy: [f64; 3]| SE3::from_xyz_rpy(xyz, rpy);
    let lim = Limits::position(-2.0, 2.0);
    let mut b = ModelBuilder::new("every_kind", "world");
    b.base_joint("root", JointKind::FreeFlyer, "world", "body", p([0.1, -0.2, 0.3], [0.2, 0.1, -0.3]), Limits::none())
        .unwrap();
    b.joint(
        "shoulder",
        JointKind::Revolute,
        "body",
        "upper",
        p([0.0, 0.2, 0.1], [0.3, 0.0, 0.0]),
        [0.0, 1.0, 0.0],
        lim,
    )
    .unwrap();
    b.joint("slide", JointKind::Prismatic, "upper", "fore", p([0.3, 0.0, 0.0], [0.0, 0.2, 0.0]), [1.0, 0.0, 0.2], lim)
        .unwrap();
    b.base_joint("wrist", JointKind::Spherical, "fore", "hand", p([0.2, 0.0, 0.05], [0.0, 0.0, 0.4]), Limits::none())
        .unwrap();
    let helical = JointKind::Helical { pitch: 0.02 };
    b.joint("screw", helical, "hand", "tool", p([0.05, 0.01, 0.0], [0.1, 0.0, 0.0]), [0.0, 0.6, 0.8], lim).unwrap();
    b.joint("finger", JointKind::Prismatic, "hand", "finger_link", p([0.0, 0.03, 0.0], [0.0; 3]), [0.0, 1.0, 0.0], lim)
        .unwrap();
    b.mimic("finger", "slide", -0.5, 0.01);
    b.frame("tcp", "tool", p([0.0, 0.0, 0.1], [0.0, 0.5, 0.0])).unwrap();
    b.base_joint("hip", JointKind::Planar, "body", "thigh", p([0.0, -0.2, -0.1], [0.5, 0.0, 0.2]), Limits::none())
        .unwrap();
    b.joint(
        "knee",
        JointKind::Continuous,
        "thigh",
        "shin",
        p([0.0, 0.0, -0.3], [0.0; 3]),
        [0.0, 1.0, 0.0],
        Limits::none(),
    )
    .unwrap();
    b.frame("foot", "shin", p([0.0, 0.0, -0.3], [0.0; 3])).unwrap();
    for (link, mass, com) in [
        ("body", 8.0, [0.02, 0.0, -0.01]),
        ("upper", 1.5, [0.1, 0.0, 0.02]),
        ("hand", 0.6, [0.0, 0.01, 0.03]),
        ("finger_link", 0.05, [0.0, 0.01, 0.0]),
        ("tool", 0.2, [0.0, 0.0, 0.05]),
        ("shin", 1.1, [0.0, 0.0, -0.15]),
    ] {
        b.inertial(link, mass, com).unwrap();
    }
    b.build("tcp").unwrap()
}

#[test]
fn layout_follows_pinocchio() {
    let m = every_kind();
    // free-flyer 7/6, revolute, prismatic, spherical 4/3, helical, mimic 0/0, planar 3/3, continuous
    assert_eq!((m.nq(), m.nv()), (7 + 1 + 1 + 4 + 1 + 3 + 1, 6 + 1 + 1 + 3 + 1 + 3 + 1));
    let names = m.joint_names();
    let at = |n: &str| names.iter().position(|x| x == n).unwrap();
    assert_eq!(m.idx_q(at("shoulder")), Some(7));
    assert_eq!(m.idx_v(at("shoulder")), Some(6));
    assert_eq!(m.idx_q(at("finger")), m.idx_q(at("slide")));
    assert_eq!(m.idx_q(at("hip")), Some(14));
    assert_eq!(m.idx_v(at("hip")), Some(12));
    assert_eq!(m.parents()[at("hip")], Some(at("root")));
    assert_eq!(m.neutral()[3..7], [0.0, 0.0, 0.0, 1.0]);
    assert!(!m.has_one_value_joints() && !m.is_chain());
}

#[test]
fn jacobians_of_every_frame_match_finite_differences() {
    let m = every_kind();
    let mut data = m.data();
    let draws = m.random_configurations(cases(), SEED).unwrap();
    for q in draws.chunks(m.nq()) {
        for (f, frame) in m.frames().iter().enumerate() {
            let id = m.frame_id(&frame.name).unwrap();
            for reference in [Reference::World, Reference::Body, Reference::Space] {
                let j = m.frame_jacobian(&mut data, q, id, reference).unwrap().clone();
                let fd = fd_jacobian(&m, q, id, reference, 1e-6);
                assert_close(&j, &fd, 1e-7, &format!("frame {f} '{}' {reference:?}", frame.name));
                // columns of joints off the frame's support are exactly zero
                let support = m.frame_support(id);
                for (i, joint) in m.joints().iter().enumerate() {
                    if support.contains(&i) || joint.mimic.is_some() {
                        continue;
                    }
                    let (a, n) = (m.idx_v(i).unwrap(), joint.kind.nv());
                    assert!(j.columns(a, n).iter().all(|&x| x == 0.0), "'{}' moves '{}'", joint.name, frame.name);
                }
            }
        }
    }
}

#[test]
fn point_jacobian_is_the_world_jacobian_at_the_point() {
    let m = every_kind();
    let mut data = m.data();
    let mut rng = Rng::new(SEED);
    let draws = m.random_configurations(cases(), SEED ^ 7).unwrap();
    for q in draws.chunks(m.nq()) {
        for frame in m.frames() {
            let id = m.frame_id(&frame.name).unwrap();
            let pose = m.fk_frame(&mut data, q, id).unwrap();
            let offset = rng.vector3(-0.2, 0.2);
            let point = pose.translation + offset;
            let mut out = nalgebra::Matrix3xX::zeros(m.nv());
            m.point_jacobian(&data, id, &point, &mut out).unwrap();
            let j = m.frame_jacobian(&mut data, q, id, Reference::World).unwrap();
            for c in 0..m.nv() {
                let v = Vector3::new(j[(0, c)], j[(1, c)], j[(2, c)]);
                let w = Vector3::new(j[(3, c)], j[(4, c)], j[(5, c)]);
                let want = v + w.cross(&offset);
                assert!((out.column(c) - want).amax() < 1e-13, "'{}' column {c}", frame.name);
            }
        }
    }
}

#[test]
fn integrate_and_difference_are_inverse() {
    let m = every_kind();
    let mut rng = Rng::new(SEED);
    let draws = m.random_configurations(2 * cases(), SEED ^ 3).unwrap();
    for pair in draws.chunks(2 * m.nq()) {
        let (q0, q1) = pair.split_at(m.nq());
        // integrate(q0, difference(q0, q1)) == q1, quaternion sign free
        let v = m.difference(q0, q1).unwrap();
        let back = m.integrate(q0, &v).unwrap();
        let d = m.difference(q1, &back).unwrap();
        assert!(d.iter().all(|x| x.abs() < 1e-9), "{d:?}");
        // difference(q0, integrate(q0, v)) == v for velocities of moderate size
        let v: Vec<f64> = (0..m.nv()).map(|_| rng.uniform(-0.8, 0.8)).collect();
        let q = m.integrate(q0, &v).unwrap();
        let again = m.difference(q0, &q).unwrap();
        for (a, b) in v.iter().zip(&again) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
        // quaternions stay unit
        assert!(m.check_configuration(&q).is_ok());
        // the midpoint is halfway
        let mid = m.interpolate(q0, q1, 0.5).unwrap();
        let (a, b) = (m.difference(q0, &mid).unwrap(), m.difference(&mid, q1).unwrap());
        assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-9), "{a:?} {b:?}");
    }
}

#[test]
fn the_free_flyer_places_its_body_at_its_pose() {
    let m = every_kind();
    let mut data = m.data();
    let mut q = m.neutral();
    q[..3].copy_from_slice(&[1.0, -2.0, 0.5]);
    let s = 0.5f64.sqrt();
    q[3..7].copy_from_slice(&[0.0, 0.0, s, s]); // a quarter turn about z
    let body = m.fk_frame(&mut data, &q, m.frame_id("body").unwrap()).unwrap();
    let origin = m.joint_placements()[0];
    let want =
        origin.mul(&SE3::new(diffik::spatial::Quaternion::new(0.0, 0.0, s, s).to_matrix(), [1.0, -2.0, 0.5].into()));
    assert!((body.to_matrix() - want.to_matrix()).amax() < 1e-15);
    // a quaternion of the wrong length is refused, saying how to fix it
    q[6] = 2.0;
    let err = m.fk(&mut data, &q).unwrap_err().to_string();
    assert!(err.contains("unit") && err.contains("normalize"), "{err}");
    let fixed = m.normalize(&q).unwrap();
    assert!(m.fk(&mut data, &fixed).is_ok());
}

#[test]
fn bytes_rebuild_the_tree_exactly() {
    let m = every_kind();
    let copy = Model::from_bytes(&m.to_bytes()).unwrap();
    assert_eq!(copy.to_bytes(), m.to_bytes());
    assert_eq!(copy.parents(), m.parents());
    let (mut a, mut b) = (m.data(), copy.data());
    for q in m.random_configurations(5, 1).unwrap().chunks(m.nq()) {
        for f in 0..m.frames().len() {
            let id = m.frame_id(&m.frames()[f].name).unwrap();
            assert_eq!(m.fk_frame(&mut a, q, id).unwrap(), copy.fk_frame(&mut b, q, id).unwrap());
        }
    }
}

#[test]
fn com_jacobian_matches_finite_differences_and_com_is_the_mass_average() {
    let m = every_kind();
    let mut data = m.data();
    assert!((m.mass() - 11.45).abs() < 1e-12);
    let mut j = Matrix3xX::zeros(m.nv());
    let h = 1e-6;
    for q in m.random_configurations(cases(), SEED ^ 11).unwrap().chunks(m.nq()) {
        let c = m.com_jacobian(&mut data, q, &mut j).unwrap();
        // the definition: sum m_b p_b / M, each link's centre placed by FK
        let mut sum = Vector3::zeros();
        for b in m.bodies() {
            let pose = m.fk_frame(&mut data, q, b.frame).unwrap();
            sum += pose.transform_point(&b.com) * b.mass;
        }
        assert!((c - sum / m.mass()).amax() < 1e-14);
        for k in 0..m.nv() {
            let mut e = vec![0.0; m.nv()];
            e[k] = h;
            let plus = m.com(&mut data, &m.integrate(q, &e).unwrap()).unwrap();
            e[k] = -h;
            let minus = m.com(&mut data, &m.integrate(q, &e).unwrap()).unwrap();
            let fd = (plus - minus) / (2.0 * h);
            assert!((j.column(k) - fd).amax() < 1e-8, "column {k}: {} vs {fd}", j.column(k));
        }
    }
}

#[test]
fn relative_jacobian_matches_finite_differences_of_the_relative_pose() {
    let m = every_kind();
    let mut data = m.data();
    let (tcp, foot) = (m.frame_id("tcp").unwrap(), m.frame_id("foot").unwrap());
    let mut j = Matrix6xX::zeros(m.nv());
    let mut scratch = Matrix6xX::zeros(m.nv());
    let h = 1e-6;
    for q in m.random_configurations(cases(), SEED ^ 13).unwrap().chunks(m.nq()) {
        let pose = m.relative_jacobian(&mut data, q, tcp, foot, &mut j).unwrap();
        let (a, b) = (m.fk_frame(&mut data, q, foot).unwrap(), m.fk_frame(&mut data, q, tcp).unwrap());
        assert!((pose.to_matrix() - a.inverse().mul(&b).to_matrix()).amax() < 1e-13);
        for k in 0..m.nv() {
            let mut e = vec![0.0; m.nv()];
            e[k] = h;
            let plus = m.relative_jacobian(&mut data, &m.integrate(q, &e).unwrap(), tcp, foot, &mut scratch).unwrap();
            e[k] = -h;
            let minus = m.relative_jacobian(&mut data, &m.integrate(q, &e).unwrap(), tcp, foot, &mut scratch).unwrap();
            let v = (plus.translation - minus.translation) / (2.0 * h);
            // w in the root's axes: dR/dt = [w]x R
            let dr = plus.rotation * minus.rotation.transpose();
            let w = diffik::spatial::log_so3(&dr) / (2.0 * h);
            let fd = [v.x, v.y, v.z, w.x, w.y, w.z];
            for (r, want) in fd.iter().enumerate() {
                assert!((j[(r, k)] - want).abs() < 1e-7, "row {r} column {k}: {} vs {want}", j[(r, k)]);
            }
        }
        // the base moves both frames alike
        assert!(j.columns(0, 6).amax() < 1e-12);
    }
}

#[test]
fn a_reduced_model_keeps_every_frame_where_the_full_model_puts_it() {
    let m = every_kind();
    let (mut full, q_lock) = (m.data(), m.random_configurations(1, SEED ^ 17).unwrap());
    let small = m.reduced(&["wrist", "knee", "slide"], &q_lock).unwrap();
    // the mimic finger goes with its master
    assert_eq!(small.nv(), m.nv() - 3 - 1 - 1);
    let mut data = small.data();
    let names = m.joint_names();
    for q in small.random_configurations(cases(), SEED ^ 19).unwrap().chunks(small.nq()) {
        let mut q_full = q_lock.clone();
        for (i, name) in small.joint_names().iter().enumerate() {
            let (Some(a), n) = (small.idx_q(i), small.joints()[i].kind.nq()) else { continue };
            let b = m.idx_q(names.iter().position(|x| x == name).unwrap()).unwrap();
            q_full[b..b + n].copy_from_slice(&q[a..a + n]);
        }
        for frame in m.frames() {
            let (id, small_id) = (m.frame_id(&frame.name).unwrap(), small.frame_id(&frame.name).unwrap());
            let want = m.fk_frame(&mut full, &q_full, id).unwrap().to_matrix();
            let got = small.fk_frame(&mut data, q, small_id).unwrap().to_matrix();
            assert!((want - got).amax() < 1e-13, "'{}'", frame.name);
        }
    }
    let err = m.reduced(&["finger"], &q_lock).unwrap_err().to_string();
    assert!(err.contains("lock its master"), "{err}");
}

#[test]
fn a_floating_base_is_drawn_within_the_limits_it_is_given() {
    let m = every_kind();
    assert!(m.lower()[..3].iter().all(|x| x.is_infinite()));
    let limited = m.with_joint_limits("root", -0.5, 2.0).unwrap().with_joint_limits("hip", 0.25, 0.5).unwrap();
    let (lower, upper) = (limited.lower(), limited.upper());
    assert_eq!((&lower[..3], &upper[..3]), (&[-0.5; 3][..], &[2.0; 3][..]));
    let hip = limited.idx_q(limited.joint_id("hip").unwrap()).unwrap();
    assert_eq!((lower[hip], upper[hip + 1]), (0.25, 0.5));
    let draws = limited.random_configurations(200, SEED).unwrap();
    for q in draws.chunks(limited.nq()) {
        assert!(limited.within_limits(q), "{q:?}");
        assert!(limited.check_configuration(q).is_ok());
    }
    // spread over the box, not at one corner
    let xs: Vec<f64> = draws.chunks(limited.nq()).map(|q| q[0]).collect();
    assert!(xs.iter().any(|&x| x < 0.0) && xs.iter().any(|&x| x > 1.5));
    let mut outside = limited.neutral();
    outside[1] = 2.5;
    assert!(!limited.within_limits(&outside));
    for (joint, lo, hi, says) in [
        ("root", 1.0, 1.0, "lower < upper"),
        ("root", f64::NAN, 1.0, "lower < upper"),
        ("wrist", -1.0, 1.0, "spherical"),
        ("finger", -1.0, 1.0, "limit 'slide' instead"),
        ("knee", -1.0, 1.0, "make it revolute"),
        ("elbow", -1.0, 1.0, "valid names"),
    ] {
        let err = m.with_joint_limits(joint, lo, hi).unwrap_err().to_string();
        assert!(err.contains(says), "{joint}: {err}");
    }
}

/// Two planar two-link arms (1 m links, z axes) on one fixed base, a
/// fixed-base tree with two leaves.
fn two_arms() -> Model {
    let p = |xyz: [f64; 3]| SE3::from_xyz_rpy(xyz, [0.0; 3]);
    let lim = Limits::position(-3.0, 3.0);
    let z = [0.0, 0.0, 1.0];
    let mut b = ModelBuilder::new("two_arms", "base");
    b.joint("l1", JointKind::Revolute, "base", "l_upper", p([0.0, 0.5, 0.0]), z, lim).unwrap();
    b.joint("l2", JointKind::Revolute, "l_upper", "l_fore", p([1.0, 0.0, 0.0]), z, lim).unwrap();
    b.frame("l_hand", "l_fore", p([1.0, 0.0, 0.0])).unwrap();
    b.joint("r1", JointKind::Revolute, "base", "r_upper", p([0.0, -0.5, 0.0]), z, lim).unwrap();
    b.joint("r2", JointKind::Revolute, "r_upper", "r_fore", p([1.0, 0.0, 0.0]), z, lim).unwrap();
    b.frame("r_hand", "r_fore", p([1.0, 0.0, 0.0])).unwrap();
    b.build("l_hand").unwrap()
}

#[test]
fn velocity_names_name_every_entry_of_v() {
    let m = every_kind();
    let names = m.velocity_names();
    assert_eq!(names.len(), m.nv());
    assert_eq!(&names[..6], ["root.vx", "root.vy", "root.vz", "root.wx", "root.wy", "root.wz"]);
    assert!(names.contains(&"wrist.wy".to_string()) && names.contains(&"hip.wz".to_string()), "{names:?}");
    assert!(!names.contains(&"finger".to_string()), "a mimic joint has no entry of v: {names:?}");
    assert_eq!(two_arms().velocity_names(), two_arms().joint_names());
}

#[test]
fn analysis_of_a_frame_on_a_tree_reads_that_frame_and_its_arm() {
    use diffik::analysis::{AnalysisOptions, Analyzer, SingularityKind, Task};
    let m = two_arms();
    let (l_hand, r_hand) = (m.frame_id("l_hand").unwrap(), m.frame_id("r_hand").unwrap());
    // the left arm stretched, the right one bent
    let q = [0.0, 0.0, 0.4, 1.2];
    let mut data = m.data();
    for (frame, stretched) in [(l_hand, true), (r_hand, false)] {
        let options = AnalysisOptions { frame: Some(frame), ..Default::default() };
        let mut a = Analyzer::new(&m, Task::Position, options).unwrap();
        let rep = a.analyze(&m, &mut data, &q).unwrap();
        // the singular values are the frame's own Jacobian's (x, y rows)
        let j = m.frame_jacobian(&mut data, &q, frame, Reference::World).unwrap().clone();
        let sv = j.rows(0, 2).into_owned().svd(false, false).singular_values;
        assert_close(&rep.singular_values, &sv, 1e-12, "singular values");
        assert_eq!(rep.singular, stretched);
        if stretched {
            assert_eq!(rep.kind, SingularityKind::Boundary);
            assert_eq!(rep.name, Some("elbow"));
            // the lost combination moves only this arm's joints
            let dep = rep.dependent_joints.column(0);
            assert!(dep[2].abs() < 1e-12 && dep[3].abs() < 1e-12, "{dep}");
            let text = rep.explain();
            assert!(text.contains("q1_dot") && !text.contains("q3_dot"), "{text}");
        } else {
            assert_eq!(rep.kind, SingularityKind::Regular);
        }
    }
    // the default frame is the model's tip
    let tip =
        Analyzer::new(&m, Task::Position, AnalysisOptions::default()).unwrap().analyze(&m, &mut data, &q).unwrap();
    assert!(tip.singular);
}

#[test]
fn a_floating_base_tree_is_analysed_with_the_base_columns() {
    use diffik::analysis::{AnalysisOptions, Analyzer, Task};
    let m = every_kind();
    let options = AnalysisOptions { frame: Some(m.frame_id("foot").unwrap()), ..Default::default() };
    let mut a = Analyzer::new(&m, Task::Full, options).unwrap();
    let mut data = m.data();
    let qs = m.random_configurations(cases(), SEED).unwrap();
    for q in qs.chunks(m.nq()) {
        let rep = a.analyze(&m, &mut data, q).unwrap();
        // the base alone spans every twist: never singular
        assert_eq!(rep.rank, 6);
        assert!(!rep.singular && rep.manipulability > 0.0 && rep.manipulability.is_finite());
        assert_eq!(rep.dependent_joints.nrows(), m.nv());
    }
    // the search moves q as an arm's: refused with a clear message
    let err = diffik::analysis::find_singularities(&m, &Default::default()).unwrap_err().to_string();
    assert!(err.contains("one value") && err.contains("chain"), "{err}");
}

#[test]
fn a_collision_model_of_a_tree_pairs_bodies_that_do_not_hang_from_each_other() {
    use diffik::collision::{CollisionModel, Geometry, Shape};
    let m = every_kind();
    let capsule = Shape::capsule(0.02, 0.1).unwrap();
    let geometries: Vec<Geometry> = ["body", "upper", "fore", "hand", "tcp", "thigh", "shin", "foot"]
        .iter()
        .map(|f| Geometry {
            name: f.to_string(),
            frame: m.frame_id(f).unwrap(),
            placement: SE3::identity(),
            shape: capsule.clone(),
        })
        .collect();
    let cm = CollisionModel::new(&m, geometries, None).unwrap();
    let named: Vec<(String, String)> =
        (0..cm.pairs().len()).filter_map(|i| cm.pair_names(i).map(|(a, b)| (a.to_string(), b.to_string()))).collect();
    let has = |a: &str, b: &str| named.iter().any(|(x, y)| (x == a && y == b) || (x == b && y == a));
    let listed = |a: &str, b: &str| {
        has(a, b)
            || cm.excluded_pairs().iter().any(|e| {
                let (x, y) = (&cm.geometries()[e.a].name, &cm.geometries()[e.b].name);
                (x == a && y == b) || (x == b && y == a)
            })
    };
    // adjacent bodies (one hangs from the other) are never paired
    for (a, b) in [("body", "upper"), ("upper", "fore"), ("fore", "hand"), ("body", "thigh"), ("thigh", "shin")] {
        assert!(!listed(a, b), "{a}-{b} are adjacent: {named:?}");
    }
    // bodies on other branches, or two apart, are paired (or excluded for touching)
    for (a, b) in [("upper", "thigh"), ("hand", "shin"), ("body", "fore"), ("tcp", "foot")] {
        assert!(listed(a, b), "{a}-{b} are not adjacent: {named:?}");
    }
    // distance Jacobian rows (nv) against finite differences through integrate
    let (mut data, mut cdata) = (m.data(), cm.data(&m));
    let h = 1e-6;
    let qs = m.random_configurations(cases().min(20), SEED ^ 7).unwrap();
    for q in qs.chunks(m.nq()) {
        m.forward_kinematics(&mut data, q).unwrap();
        cm.compute(&m, &data, &mut cdata, f64::INFINITY).unwrap();
        cm.compute_jacobians(&m, &data, &mut cdata, f64::INFINITY).unwrap();
        let d0: Vec<f64> = cdata.results().iter().map(|r| r.distance).collect();
        let rows = cdata.jacobians().to_vec();
        let (mut dp, mut cp) = (m.data(), cm.data(&m));
        for c in 0..m.nv() {
            let mut e = vec![0.0; m.nv()];
            e[c] = h;
            let qp = m.integrate(q, &e).unwrap();
            m.forward_kinematics(&mut dp, &qp).unwrap();
            cm.compute(&m, &dp, &mut cp, f64::INFINITY).unwrap();
            for (p, r) in cp.results().iter().enumerate() {
                if d0[p] > 1e-3 {
                    let fd = (r.distance - d0[p]) / h;
                    let got = rows[p * m.nv() + c];
                    assert!((fd - got).abs() < 1e-4, "pair {p} column {c}: {got} vs fd {fd}");
                }
            }
        }
    }
}

#[test]
fn upper_layers_refuse_what_they_do_not_take_yet_clearly() {
    let m = every_kind();
    let options = diffik::ik::IkOptions::default();
    let err = diffik::ik::IkSolver::new(&m, options).map(|_| ()).unwrap_err().to_string();
    assert!(err.contains("one value") && err.contains("chain") && err.contains("targets="), "{err}");
}
