//! Distance Jacobians against central differences of the distance.

use super::*;

// distance Jacobians

/// Central differences of every computed pair's distance; rows compared
/// where the distance is smooth (apart by 5 mm, and the two step sizes agree).
/// Returns the number of rows checked and the (kind a, kind b, obstacle?) of the pairs checked.
fn check_jacobians(
    model: &Model,
    cm: &CollisionModel,
    seed: u64,
    trials: usize,
) -> (usize, std::collections::BTreeSet<(&'static str, &'static str, bool)>) {
    let mut rng = Rng::new(seed);
    let mut data = model.data();
    let mut cdata = cm.data(model);
    let mut checked = 0;
    let mut kinds = std::collections::BTreeSet::new();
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
            let pair = cm.pairs()[p];
            let (kb, obstacle) = match pair.b {
                Side::Robot(j) => (cm.geometries()[j].shape.kind(), false),
                Side::Obstacle(k) => (cm.obstacles()[k].shape.kind(), true),
            };
            kinds.insert((cm.geometries()[pair.a].shape.kind().name(), kb.name(), obstacle));
        }
    }
    (checked, kinds)
}

#[test]
fn distance_jacobians_match_central_differences_for_every_shape_kind() {
    let (robot, cm) = every_kind_on_panda();
    let trials = cases().clamp(10, 200);
    let (checked, kinds) = check_jacobians(&robot, &cm, SEED ^ 11, trials);
    assert!(checked > 5 * trials, "only {checked} rows were smooth enough to check");
    // Every robot kind against every obstacle kind, and the robot kinds among themselves.
    let robot_kinds = ["capsule", "convex hull", "box", "sphere"];
    for a in robot_kinds {
        for b in ["sphere", "capsule", "box", "half-space", "convex hull"] {
            assert!(kinds.contains(&(a, b, true)), "no {a}-{b} obstacle pair was checked: {kinds:?}");
        }
    }
    let self_pairs = kinds.iter().filter(|k| !k.2).count();
    assert_eq!(self_pairs, 6, "self-collision kinds checked: {kinds:?}");
}

#[test]
fn distance_jacobians_of_the_builtin_capsules_match_central_differences() {
    for robot in [robots::panda().unwrap(), robots::ur5().unwrap(), robots::iiwa14().unwrap()] {
        let mut cm = CollisionModel::builtin(&robot).unwrap();
        cm.add_obstacle("ball", Shape::sphere(0.15).unwrap(), SE3::from_translation(Vector3::new(0.4, 0.2, 0.5)))
            .unwrap();
        let (checked, _) = check_jacobians(&robot, &cm, SEED ^ 13, (cases() / 2).clamp(2, 100));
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
