//! Collision geometry: the closed forms against parry on random pairs,
//! distance Jacobians against central differences, the built-in capsule
//! sets, the broad phase, URDF and STL loading, and the errors.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{cases, Rng, SEED};
use diffik::collision::{self, CollisionModel, CollisionUrdfOptions, Geometry, MeshMode, Shape, Side};
use diffik::{robots, Error, Model, SE3};
use nalgebra::{Matrix3, Vector3};
use parry3d_f64::math::{Mat3, Pose, Rotation, Vector as PVec};

// ---------------------------------------------------------------- oracle

fn ppose(p: &SE3) -> Pose {
    let r = &p.rotation;
    let m = Mat3::from_cols(
        PVec::new(r[(0, 0)], r[(1, 0)], r[(2, 0)]),
        PVec::new(r[(0, 1)], r[(1, 1)], r[(2, 1)]),
        PVec::new(r[(0, 2)], r[(1, 2)], r[(2, 2)]),
    );
    Pose::from_parts(PVec::new(p.translation.x, p.translation.y, p.translation.z), Rotation::from_mat3(&m))
}

fn pv(v: &Vector3<f64>) -> PVec {
    PVec::new(v.x, v.y, v.z)
}

fn nv(v: PVec) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// parry's contact of two shapes, written here independently of diffik's dispatch.
fn parry_contact(a: &Shape, pa: &SE3, b: &Shape, pb: &SE3) -> collision::Contact {
    use parry3d_f64::shape as ps;
    fn boxed(s: &Shape, p: &SE3) -> (Box<dyn ps::Shape>, Pose) {
        match s {
            Shape::Sphere { radius } => (Box::new(ps::Ball::new(*radius)), ppose(p)),
            Shape::Capsule { a, b, radius } => (Box::new(ps::Capsule::new(pv(a), pv(b), *radius)), ppose(p)),
            Shape::Box { half_extents } => (Box::new(ps::Cuboid::new(pv(half_extents))), ppose(p)),
            Shape::HalfSpace { normal, offset } => {
                let moved = SE3::new(p.rotation, p.transform_point(&(normal * *offset)));
                (Box::new(ps::HalfSpace::new(pv(normal))), ppose(&moved))
            }
            Shape::ConvexHull(h) => {
                let pts: Vec<PVec> = h.vertices().iter().map(pv).collect();
                (Box::new(ps::ConvexPolyhedron::from_convex_hull(&pts).unwrap()), ppose(p))
            }
        }
    }
    if matches!(b, Shape::HalfSpace { .. }) {
        // parry 0.31 misplaces the half-space when it comes second.
        return parry_contact(b, pb, a, pa).flipped();
    }
    let (ga, qa) = boxed(a, pa);
    let (gb, qb) = boxed(b, pb);
    let c = parry3d_f64::query::contact(&qa, ga.as_ref(), &qb, gb.as_ref(), f64::MAX).unwrap().unwrap();
    collision::Contact { distance: c.dist, point_a: nv(c.point1), point_b: nv(c.point2), normal: nv(c.normal1) }
}

fn random_rotation(rng: &mut Rng) -> Matrix3<f64> {
    common::exp_so3(&(rng.unit_vector3() * rng.uniform(0.0, std::f64::consts::PI)))
}

fn random_pose(rng: &mut Rng, spread: f64) -> SE3 {
    SE3::new(random_rotation(rng), rng.vector3(-spread, spread))
}

fn random_shape(rng: &mut Rng, kind: &str) -> Shape {
    match kind {
        "sphere" => Shape::sphere(rng.uniform(0.02, 0.3)).unwrap(),
        "capsule" => {
            Shape::capsule_between(rng.vector3(-0.3, 0.3), rng.vector3(-0.3, 0.3), rng.uniform(0.02, 0.2)).unwrap()
        }
        "box" => Shape::cuboid(rng.vector3(0.02, 0.3)).unwrap(),
        "half-space" => Shape::half_space(rng.unit_vector3(), rng.uniform(-0.2, 0.2)).unwrap(),
        "hull" => {
            let pts: Vec<Vector3<f64>> = (0..12).map(|_| rng.vector3(-0.2, 0.2)).collect();
            Shape::convex_hull(&pts).unwrap()
        }
        _ => unreachable!(),
    }
}

// ---------------------------------------------------------------- closed forms vs parry

struct Agreement {
    separated: usize,
    penetrating: usize,
}

/// Random pairs of `ka` and `kb` shapes: the distance agrees with parry to
/// `tol_sep` when apart and `tol_pen` when overlapping (parry's EPA is
/// iterative); witness points and the normal agree where they are unique
/// (apart by more than 1e-6 and, for two capsules, segments not parallel).
fn agree_with_parry(ka: &str, kb: &str, count: usize, tol_sep: f64, tol_pen: f64) -> Agreement {
    let mut rng = Rng::new(SEED ^ (ka.len() as u64 * 31 + kb.len() as u64 * 7));
    let mut out = Agreement { separated: 0, penetrating: 0 };
    for i in 0..count {
        let (a, b) = (random_shape(&mut rng, ka), random_shape(&mut rng, kb));
        let (pa, pb) = (random_pose(&mut rng, 0.5), random_pose(&mut rng, 0.5));
        let got = collision::distance(&a, &pa, &b, &pb).unwrap();
        let want = parry_contact(&a, &pa, &b, &pb);
        let ctx = format!("{ka} vs {kb}, case {i}: got {got:?}, parry {want:?}");
        assert!((got.normal.norm() - 1.0).abs() < 1e-12, "{ctx}: normal not unit");
        assert!((got.point_b - got.point_a - got.normal * got.distance).norm() < 1e-12, "{ctx}: p_b - p_a != d n");
        let gjk = tol_sep > 1e-9;
        if want.distance > 1e-6 {
            out.separated += 1;
            if gjk {
                // GJK's closest points lie on the shapes, so its distance is an upper bound.
                assert!(got.distance <= want.distance + 1e-12, "{ctx}: above parry's upper bound");
                assert!(want.distance - got.distance <= tol_sep, "{ctx}: distance");
                continue;
            }
            assert!((got.distance - want.distance).abs() <= tol_sep, "{ctx}: distance");
            let parallel = match (&a, &b) {
                (Shape::Capsule { a: a1, b: b1, .. }, Shape::Capsule { a: a2, b: b2, .. }) => {
                    let (d1, d2) = (pa.rotation * (b1 - a1), pb.rotation * (b2 - a2));
                    d1.cross(&d2).norm() < 1e-3 * d1.norm() * d2.norm()
                }
                (Shape::Capsule { .. }, Shape::HalfSpace { .. }) | (Shape::HalfSpace { .. }, Shape::Capsule { .. }) => {
                    // Both ends at the same height: any point between is a witness.
                    (got.point_a - want.point_a).norm() > 1e-6
                }
                _ => false,
            };
            if !parallel {
                let tol_p = tol_sep.max(1e-9) * 1e3;
                assert!((got.point_a - want.point_a).norm() <= tol_p, "{ctx}: point_a");
                assert!((got.point_b - want.point_b).norm() <= tol_p, "{ctx}: point_b");
                assert!((got.normal - want.normal).norm() <= tol_p / want.distance.max(1e-3), "{ctx}: normal");
            }
        } else if want.distance < -1e-6 {
            out.penetrating += 1;
            if gjk {
                // EPA grows its polytope inside the difference: its depth is a lower bound.
                assert!(got.distance <= want.distance + 1e-12, "{ctx}: shallower than parry's EPA");
                assert!(want.distance - got.distance <= tol_pen, "{ctx}: penetration depth");
            } else {
                assert!((got.distance - want.distance).abs() <= tol_pen, "{ctx}: penetration depth");
            }
        }
    }
    out
}

fn pair_count() -> usize {
    (cases() * 10).clamp(2000, 20_000)
}

#[test]
fn sphere_sphere_matches_parry() {
    let a = agree_with_parry("sphere", "sphere", pair_count(), 1e-12, 1e-12);
    assert!(a.separated > 100 && a.penetrating > 10, "{} / {}", a.separated, a.penetrating);
}

#[test]
fn sphere_capsule_matches_parry() {
    let a = agree_with_parry("sphere", "capsule", pair_count(), 1e-12, 1e-12);
    assert!(a.separated > 100 && a.penetrating > 10);
    agree_with_parry("capsule", "sphere", pair_count() / 4, 1e-12, 1e-12);
}

#[test]
fn capsule_capsule_matches_parry() {
    // parry runs GJK (and EPA inside) for two capsules, which stops at a loose
    // relative tolerance (errors up to about 1e-5 m in distance, 1e-4 in the
    // witness points): a sanity check; the exact one is the next test.
    let a = agree_with_parry("capsule", "capsule", pair_count(), 1e-4, 1e-2);
    assert!(a.separated > 100 && a.penetrating > 10);
}

#[test]
fn capsule_capsule_matches_parrys_exact_segment_distance() {
    // The exact check: parry's closed-form segment-segment closest points, less the radii.
    let mut rng = Rng::new(SEED ^ 3);
    let mut unique = 0;
    for i in 0..pair_count() {
        let (a, b) = (random_shape(&mut rng, "capsule"), random_shape(&mut rng, "capsule"));
        let (pa, pb) = (random_pose(&mut rng, 0.5), random_pose(&mut rng, 0.5));
        let got = collision::distance(&a, &pa, &b, &pb).unwrap();
        let (Shape::Capsule { a: a1, b: b1, radius: r1 }, Shape::Capsule { a: a2, b: b2, radius: r2 }) = (&a, &b)
        else {
            unreachable!()
        };
        let (a1, b1, a2, b2) =
            (pa.transform_point(a1), pa.transform_point(b1), pb.transform_point(a2), pb.transform_point(b2));
        let s1 = parry3d_f64::shape::Segment::new(pv(&a1), pv(&b1));
        let s2 = parry3d_f64::shape::Segment::new(pv(&a2), pv(&b2));
        let (l1, l2) = parry3d_f64::query::details::closest_points_segment_segment_with_locations_nD(
            (&s1.a, &s1.b),
            (&s2.a, &s2.b),
        );
        let (x1, x2) = (nv(s1.point_at(&l1)), nv(s2.point_at(&l2)));
        let want = (x2 - x1).norm() - r1 - r2;
        assert!((got.distance - want).abs() < 1e-12, "case {i}: {} vs {want}", got.distance);
        let (d1, d2) = (b1 - a1, b2 - a2);
        if d1.cross(&d2).norm() > 1e-3 * d1.norm() * d2.norm() && (x2 - x1).norm() > 1e-6 {
            unique += 1;
            assert!((got.point_a - (x1 + (x2 - x1).normalize() * *r1)).norm() < 1e-10, "case {i}: point_a");
            assert!((got.point_b - (x2 - (x2 - x1).normalize() * *r2)).norm() < 1e-10, "case {i}: point_b");
        }
    }
    assert!(unique > pair_count() / 2);
}

#[test]
fn sphere_and_capsule_against_half_spaces_match_parry() {
    let a = agree_with_parry("sphere", "half-space", pair_count(), 1e-12, 1e-12);
    assert!(a.separated > 100 && a.penetrating > 10);
    let a = agree_with_parry("capsule", "half-space", pair_count(), 1e-12, 1e-12);
    assert!(a.separated > 100 && a.penetrating > 10);
    agree_with_parry("half-space", "capsule", pair_count() / 4, 1e-12, 1e-12);
}

#[test]
fn sphere_box_matches_parry() {
    let a = agree_with_parry("sphere", "box", pair_count(), 1e-12, 1e-12);
    assert!(a.separated > 100 && a.penetrating > 10);
    agree_with_parry("box", "sphere", pair_count() / 4, 1e-12, 1e-12);
}

#[test]
fn capsule_box_matches_a_golden_section_search_and_parry() {
    // Apart: the distance from the box is convex along the segment, so a
    // golden-section search over it (with the exact sphere-box closed form
    // for each point) is an independent exact answer. parry's GJK agrees to
    // its own tolerance, and runs the penetrating cases (segment inside the box).
    let a = agree_with_parry("capsule", "box", pair_count(), 1e-4, 1e-2);
    assert!(a.separated > 100 && a.penetrating > 10);
    agree_with_parry("box", "capsule", pair_count() / 4, 1e-4, 1e-2);
    let mut rng = Rng::new(SEED ^ 29);
    let mut apart = 0;
    for i in 0..pair_count() {
        let (cap, cuboid) = (random_shape(&mut rng, "capsule"), random_shape(&mut rng, "box"));
        let (pa, pb) = (random_pose(&mut rng, 0.5), random_pose(&mut rng, 0.5));
        let got = collision::distance(&cap, &pa, &cuboid, &pb).unwrap();
        let (Shape::Capsule { a, b, radius }, Shape::Box { half_extents }) = (&cap, &cuboid) else { unreachable!() };
        let (a, b) = (pa.transform_point(a), pa.transform_point(b));
        let at = |t: f64| collision::closed_forms::sphere_box(&(a + (b - a) * t), 0.0, &pb, half_extents).distance;
        let (mut lo, mut hi) = (0.0, 1.0);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..120 {
            let (m1, m2) = (hi - g * (hi - lo), lo + g * (hi - lo));
            if at(m1) <= at(m2) {
                hi = m2;
            } else {
                lo = m1;
            }
        }
        let core = at(0.5 * (lo + hi)).min(at(0.0)).min(at(1.0));
        if core > 1e-6 {
            apart += 1;
            assert!((got.distance - (core - radius)).abs() < 1e-12, "case {i}: {} vs {}", got.distance, core - radius);
        }
    }
    assert!(apart > pair_count() / 4);
}

#[test]
fn segment_segment_is_the_minimum_over_both_segments() {
    let mut rng = Rng::new(SEED);
    for _ in 0..pair_count() {
        let (p1, q1, p2, q2) =
            (rng.vector3(-1.0, 1.0), rng.vector3(-1.0, 1.0), rng.vector3(-1.0, 1.0), rng.vector3(-1.0, 1.0));
        let (x1, x2) = collision::segment_segment(&p1, &q1, &p2, &q2);
        let d = (x1 - x2).norm();
        // No sampled pair of points is closer.
        for k in 0..=20 {
            let s = k as f64 / 20.0;
            let a = p1 + (q1 - p1) * s;
            let (b, _) = collision::closed_forms::closest_on_segment(&a, &p2, &q2);
            assert!((a - b).norm() >= d - 1e-12);
        }
    }
    // Parallel, overlapping segments: the distance is still right.
    let (x1, x2) = collision::segment_segment(
        &Vector3::new(0.0, 0.0, 0.0),
        &Vector3::new(1.0, 0.0, 0.0),
        &Vector3::new(0.5, 0.3, 0.0),
        &Vector3::new(2.0, 0.3, 0.0),
    );
    assert!(((x1 - x2).norm() - 0.3).abs() < 1e-15);
}

#[test]
fn the_gjk_shapes_agree_with_their_closed_form_twins() {
    // A convex hull of a box's corners is that box: GJK (on the capsule's segment) against the closed forms.
    let mut rng = Rng::new(SEED ^ 5);
    for _ in 0..cases() * 5 {
        let h = rng.vector3(0.05, 0.3);
        let corners: Vec<Vector3<f64>> =
            (0..8).map(|i| Vector3::new(h.x * sign(i & 1), h.y * sign(i & 2), h.z * sign(i & 4))).collect();
        let hull = Shape::convex_hull(&corners).unwrap();
        let cuboid = Shape::cuboid(h).unwrap();
        let ball = random_shape(&mut rng, "sphere");
        let (pa, pb) = (random_pose(&mut rng, 0.6), random_pose(&mut rng, 0.6));
        let capsule = random_shape(&mut rng, "capsule");
        for other in [&ball, &capsule] {
            let exact = collision::distance(other, &pa, &cuboid, &pb).unwrap();
            let gjk = collision::distance(other, &pa, &hull, &pb).unwrap();
            let tol = if exact.distance > 0.0 { 1e-9 } else { 1e-6 };
            assert!((exact.distance - gjk.distance).abs() < tol, "{exact:?} vs {gjk:?}");
            if exact.distance > 1e-3 {
                assert!((exact.normal - gjk.normal).norm() < 1e-6, "{exact:?} vs {gjk:?}");
            }
        }
    }
}

fn sign(bit: usize) -> f64 {
    if bit != 0 {
        1.0
    } else {
        -1.0
    }
}

#[test]
fn two_spheres_by_hand() {
    let s = Shape::sphere(0.1).unwrap();
    let t = Shape::sphere(0.2).unwrap();
    let c = collision::distance(&s, &SE3::identity(), &t, &SE3::from_translation(Vector3::new(1.0, 0.0, 0.0))).unwrap();
    assert!((c.distance - 0.7).abs() < 1e-15);
    assert_eq!(c.point_a, Vector3::new(0.1, 0.0, 0.0));
    assert_eq!(c.point_b, Vector3::new(0.8, 0.0, 0.0));
    assert_eq!(c.normal, Vector3::new(1.0, 0.0, 0.0));
    let c =
        collision::distance(&s, &SE3::identity(), &t, &SE3::from_translation(Vector3::new(0.0, 0.25, 0.0))).unwrap();
    assert!((c.distance + 0.05).abs() < 1e-15, "penetration 0.05 m: {c:?}");
}

// ---------------------------------------------------------------- distance Jacobians

/// Central differences of every computed pair's distance; rows compared
/// where the distance is smooth (apart by 5 mm, and the two step sizes agree).
fn check_jacobians(model: &Model, cm: &CollisionModel, seed: u64, trials: usize) -> usize {
    let mut rng = Rng::new(seed);
    let mut data = model.data();
    let mut cdata = cm.data(model);
    let mut checked = 0;
    let distances = |q: &[f64], data: &mut diffik::Data, cdata: &mut collision::CollisionData| {
        model.forward_kinematics(data, q).unwrap();
        cm.compute(model, data, cdata, f64::INFINITY).unwrap();
        cdata.results().iter().map(|r| r.distance).collect::<Vec<f64>>()
    };
    for _ in 0..trials {
        let q = common::random_q(model, &mut rng);
        let d0 = distances(&q, &mut data, &mut cdata);
        cm.compute_jacobians(model, &data, &mut cdata, f64::INFINITY).unwrap();
        let rows = cdata.jacobians().to_vec();
        let n = model.nv();
        let mut fd = |h: f64| {
            let mut out = vec![0.0; d0.len() * n];
            for j in 0..n {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[j] += h;
                qm[j] -= h;
                let (dp, dm) = (distances(&qp, &mut data, &mut cdata), distances(&qm, &mut data, &mut cdata));
                for p in 0..d0.len() {
                    out[p * n + j] = (dp[p] - dm[p]) / (2.0 * h);
                }
            }
            out
        };
        let (f1, f2) = (fd(1e-6), fd(2e-6));
        for (p, d) in d0.iter().enumerate() {
            if *d < 5e-3 {
                continue;
            }
            let r = p * n..(p + 1) * n;
            let smooth = f1[r.clone()].iter().zip(&f2[r.clone()]).all(|(a, b)| (a - b).abs() < 1e-6);
            if !smooth {
                continue;
            }
            for (j, (got, want)) in rows[r.clone()].iter().zip(&f1[r.clone()]).enumerate() {
                assert!(
                    (got - want).abs() < 1e-6,
                    "pair {p} {:?}, joint {j}: dd/dq = {got}, central difference {want}",
                    cm.pair_names(p)
                );
            }
            checked += 1;
        }
    }
    checked
}

/// A Panda with one geometry of every kind on its links and obstacles of every kind.
fn every_kind_on_panda() -> (Model, CollisionModel) {
    let robot = robots::panda().unwrap();
    let f = |n: &str| robot.frame_id(n).unwrap();
    let hull_pts: Vec<Vector3<f64>> = (0..10)
        .map(|i| {
            let a = i as f64 * 0.7;
            Vector3::new(0.05 * a.cos(), 0.05 * a.sin(), if i % 2 == 0 { -0.06 } else { 0.06 })
        })
        .collect();
    let geometries = vec![
        Geometry {
            name: "l1".into(),
            frame: f("panda_link1"),
            placement: SE3::identity(),
            shape: Shape::capsule(0.06, 0.2).unwrap(),
        },
        Geometry {
            name: "l3".into(),
            frame: f("panda_link3"),
            placement: SE3::from_xyz_rpy([0.0, 0.0, -0.1], [0.3, 0.0, 0.0]),
            shape: Shape::convex_hull(&hull_pts).unwrap(),
        },
        Geometry {
            name: "l5".into(),
            frame: f("panda_link5"),
            placement: SE3::from_xyz_rpy([0.0, 0.03, -0.15], [0.0, 0.2, 0.1]),
            shape: Shape::cuboid(Vector3::new(0.04, 0.05, 0.08)).unwrap(),
        },
        Geometry {
            name: "hand".into(),
            frame: f("panda_hand"),
            placement: SE3::from_xyz_rpy([0.0, 0.0, 0.05], [0.0; 3]),
            shape: Shape::sphere(0.05).unwrap(),
        },
    ];
    let mut cm = CollisionModel::new(&robot, geometries, None).unwrap();
    let t = |x: f64, y: f64, z: f64| SE3::from_xyz_rpy([x, y, z], [0.1, 0.2, 0.3]);
    cm.add_obstacle("ball", Shape::sphere(0.1).unwrap(), t(0.5, 0.3, 0.5)).unwrap();
    cm.add_obstacle("bar", Shape::capsule(0.05, 0.6).unwrap(), t(-0.4, 0.4, 0.6)).unwrap();
    cm.add_obstacle("crate", Shape::cuboid(Vector3::new(0.1, 0.2, 0.15)).unwrap(), t(0.6, -0.4, 0.3)).unwrap();
    cm.add_obstacle("floor", Shape::half_space(Vector3::z(), -0.1).unwrap(), SE3::identity()).unwrap();
    cm.add_obstacle("rock", Shape::convex_hull(&hull_pts).unwrap(), t(-0.5, -0.5, 0.4)).unwrap();
    (robot, cm)
}

#[test]
fn distance_jacobians_match_central_differences_for_every_shape_kind() {
    let (robot, cm) = every_kind_on_panda();
    let checked = check_jacobians(&robot, &cm, SEED ^ 11, cases().min(200));
    assert!(checked > 5 * cases().min(200), "only {checked} rows were smooth enough to check");
}

#[test]
fn distance_jacobians_of_the_builtin_capsules_match_central_differences() {
    for robot in [robots::panda().unwrap(), robots::ur5().unwrap(), robots::iiwa14().unwrap()] {
        let mut cm = CollisionModel::builtin(&robot).unwrap();
        cm.add_obstacle("ball", Shape::sphere(0.15).unwrap(), SE3::from_translation(Vector3::new(0.4, 0.2, 0.5)))
            .unwrap();
        let checked = check_jacobians(&robot, &cm, SEED ^ 13, (cases() / 2).clamp(2, 100));
        assert!(checked > 10, "{}: {checked} rows checked", robot.name());
    }
}

#[test]
fn an_obstacle_side_has_no_jacobian_of_its_own() {
    let (robot, cm) = every_kind_on_panda();
    let mut data = robot.data();
    let mut cdata = cm.data(&robot);
    robot.forward_kinematics(&mut data, &robot.neutral()).unwrap();
    cm.compute(&robot, &data, &mut cdata, f64::INFINITY).unwrap();
    let p = cm.pairs().iter().position(|p| p.b == Side::Obstacle(0) && cm.geometries()[p.a].name == "l1").unwrap();
    let mut row = vec![0.0; 7];
    cm.distance_jacobian(&robot, &data, &mut cdata, p, &mut row).unwrap();
    // Link 1 moves with joint 1 only.
    assert!(row[1..].iter().all(|v| *v == 0.0), "{row:?}");
}

// ---------------------------------------------------------------- built-in capsule sets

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

// ---------------------------------------------------------------- the query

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

// ---------------------------------------------------------------- URDF and STL

fn binary_stl(triangles: &[[[f32; 3]; 3]]) -> Vec<u8> {
    let mut out = vec![0u8; 80];
    out.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
    for t in triangles {
        out.extend_from_slice(&[0u8; 12]);
        for v in t {
            for x in v {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
        out.extend_from_slice(&[0u8; 2]);
    }
    out
}

fn tetrahedron(s: f32) -> Vec<[[f32; 3]; 3]> {
    let p = [[0.0, 0.0, 0.0], [s, 0.0, 0.0], [0.0, s, 0.0], [0.0, 0.0, s]];
    vec![[p[0], p[1], p[2]], [p[0], p[1], p[3]], [p[0], p[2], p[3]], [p[1], p[2], p[3]]]
}

fn ascii_stl(triangles: &[[[f32; 3]; 3]]) -> String {
    let mut s = String::from("solid t\n");
    for t in triangles {
        s.push_str("facet normal 0 0 0\n outer loop\n");
        for v in t {
            s.push_str(&format!("  vertex {} {} {}\n", v[0], v[1], v[2]));
        }
        s.push_str(" endloop\nendfacet\n");
    }
    s + "endsolid t\n"
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("diffik-collision-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(d.join("mypkg/meshes")).unwrap();
    d
}

const URDF: &str = r#"<robot name="two">
  <link name="base"><collision><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <link name="l1">
    <collision name="l1_cyl"><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.05" length="0.3"/></geometry></collision>
    <collision><geometry><sphere radius="0.06"/></geometry></collision>
  </link>
  <link name="l2"><collision><origin xyz="0 0 0.1"/><geometry><capsule radius="0.04" length="0.2"/></geometry></collision></link>
  <link name="l3">
    <collision><geometry><mesh filename="package://mypkg/meshes/tet.stl" scale="2 2 2"/></geometry></collision>
    <collision><geometry><mesh filename="package://mypkg/meshes/tet_ascii.stl"/></geometry></collision>
  </link>
  <link name="finger"><collision><geometry><sphere radius="0.01"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.4"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0 0 0.4"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="jf" type="prismatic"><parent link="l3"/><child link="finger"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="1" velocity="1"/></joint>
</robot>"#;

#[test]
fn urdf_collision_elements_load_with_meshes_through_package_dirs() {
    let dir = temp_dir("urdf");
    std::fs::write(dir.join("mypkg/meshes/tet.stl"), binary_stl(&tetrahedron(0.05))).unwrap();
    std::fs::write(dir.join("mypkg/meshes/tet_ascii.stl"), ascii_stl(&tetrahedron(0.05))).unwrap();
    let model =
        Model::from_urdf_str(URDF, &diffik::UrdfOptions { tip: Some("l3".into()), ..Default::default() }).unwrap();
    let options = CollisionUrdfOptions { package_dirs: vec![dir.clone()], ..Default::default() };
    let cm = CollisionModel::from_urdf_str(&model, URDF, &options).unwrap();
    let names: Vec<&str> = cm.geometries().iter().map(|g| g.name.as_str()).collect();
    assert_eq!(names, ["base_0", "l1_cyl", "l1_1", "l2_0", "l3_0", "l3_1"]);
    assert_eq!(cm.skipped_links(), ["finger"]);
    match &cm.geometries()[1].shape {
        Shape::Capsule { a, b, radius } => {
            assert_eq!((*radius, a.z, b.z), (0.05, -0.15, 0.15), "a cylinder is its capsule");
        }
        other => panic!("{other:?}"),
    }
    match &cm.geometries()[4].shape {
        Shape::ConvexHull(h) => {
            let top = h.vertices().iter().map(|v| v.z).fold(0.0, f64::max);
            assert!((top - 0.1).abs() < 1e-7, "scale 2 applied: {top}");
        }
        other => panic!("{other:?}"),
    }
    // base (body -1) and l2 (body 1) are not adjacent; base and l1 are.
    assert!(cm.pairs().iter().any(|p| cm.geometries()[p.a].name == "base_0" && p.b == Side::Robot(3)));
    assert!(!cm.pairs().iter().any(|p| cm.geometries()[p.a].name == "base_0" && p.b == Side::Robot(1)));
    // As fitted capsules.
    let capsules =
        CollisionModel::from_urdf_str(&model, URDF, &CollisionUrdfOptions { mesh: MeshMode::Capsule, ..options })
            .unwrap();
    assert!(matches!(capsules.geometries()[4].shape, Shape::Capsule { .. }));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn urdf_errors_say_what_to_fix() {
    let model =
        Model::from_urdf_str(URDF, &diffik::UrdfOptions { tip: Some("l3".into()), ..Default::default() }).unwrap();
    let err = CollisionModel::from_urdf_str(&model, URDF, &CollisionUrdfOptions::default()).unwrap_err().to_string();
    assert!(err.contains("package_dirs") && err.contains("mypkg"), "{err}");
    let entity = URDF.replace("<robot", "<!DOCTYPE r [<!ENTITY a \"b\">]><robot");
    let err = CollisionModel::from_urdf_str(&model, &entity, &CollisionUrdfOptions::default()).unwrap_err().to_string();
    assert!(err.contains("entity"), "the URDF guard runs first: {err}");
    let dae = URDF.replace("tet.stl", "tet.dae");
    let dir = temp_dir("dae");
    std::fs::write(dir.join("mypkg/meshes/tet.dae"), "x").unwrap();
    let opts = CollisionUrdfOptions { package_dirs: vec![dir.clone()], ..Default::default() };
    let err = CollisionModel::from_urdf_str(&model, &dae, &opts).unwrap_err().to_string();
    assert!(err.contains("STL"), "{err}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn hostile_stl_files_are_errors() {
    let good = binary_stl(&tetrahedron(1.0));
    assert_eq!(collision::read_stl(&good, "t").unwrap().len(), 12);
    // A header claiming 4 billion triangles in a small file.
    let mut lying = good.clone();
    lying[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
    let err = collision::read_stl(&lying, "t").unwrap_err().to_string();
    assert!(err.contains("4294967295 triangles"), "{err}");
    // Truncated, empty, NaN, text garbage, too few vertices.
    assert!(collision::read_stl(&good[..good.len() - 1], "t").is_err());
    assert!(collision::read_stl(b"", "t").is_err());
    let mut nan = good.clone();
    nan[84 + 12..84 + 16].copy_from_slice(&f32::NAN.to_le_bytes());
    assert!(collision::read_stl(&nan, "t").unwrap_err().to_string().contains("non-finite"));
    assert!(collision::read_stl(b"solid x\n vertex 1 2 nope\n", "t").unwrap_err().to_string().contains("not a number"));
    assert!(collision::read_stl(b"solid x\n vertex 1 2 3\n", "t").unwrap_err().to_string().contains("whole number"));
    assert!(collision::read_stl(b"solid x\n vertex 1 2", "t").is_err());
    assert!(collision::read_stl(&[0xff; 200], "t").is_err());
    // A flat mesh has no convex hull.
    let flat = collision::read_stl(&binary_stl(&[[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]]), "t").unwrap();
    assert!(Shape::convex_hull(&flat).unwrap_err().to_string().contains("volume"));
}

#[test]
fn a_fitted_capsule_holds_every_point() {
    let mut rng = Rng::new(SEED ^ 23);
    for _ in 0..cases() {
        let scale = rng.vector3(0.01, 0.3);
        let rot = random_rotation(&mut rng);
        let pts: Vec<Vector3<f64>> = (0..50).map(|_| rot * rng.vector3(-1.0, 1.0).component_mul(&scale)).collect();
        let cap = collision::fit_capsule(&pts).unwrap();
        let probe = Shape::sphere(1e-12).unwrap();
        for p in &pts {
            let d = collision::distance(&probe, &SE3::from_translation(*p), &cap, &SE3::identity()).unwrap();
            assert!(d.distance <= 1e-9, "{d:?}");
        }
    }
}

// ---------------------------------------------------------------- errors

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
