//! The closed forms against parry's closed forms, GJK/EPA and a golden-section
//! search, on thousands of random pairs.

use super::*;

// closed forms vs parry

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
