//! Cartesian trajectories: the endpoints, the twist and acceleration against
//! central differences of the pose and the twist, the bounds of the
//! trapezoidal profile, the quintic's boundary conditions, the circle's
//! geometry, and the input checks.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use diffik::control::{Path, TimeScaling, Trajectory};
use diffik::spatial::{exp_so3, log_so3, rpy_matrix, SE3};
use nalgebra::{Vector3, Vector6};

fn pose(xyz: [f64; 3], rpy: [f64; 3]) -> SE3 {
    SE3::new(rpy_matrix(rpy[0], rpy[1], rpy[2]), Vector3::from(xyz))
}

fn line() -> Path {
    Path::Line { start: pose([0.4, -0.2, 0.5], [0.1, 0.2, -0.3]), end: pose([0.3, 0.3, 0.6], [0.9, -0.4, 0.5]) }
}

fn circle_with(center: Vector3<f64>, axis: Vector3<f64>, angle: f64) -> Path {
    Path::Circle { start: pose([0.5, 0.0, 0.4], [3.0, 0.0, 0.0]), center, axis, angle }
}

fn circle() -> Path {
    circle_with(Vector3::new(0.4, 0.0, 0.4), Vector3::new(0.0, 0.0, 2.0), 2.0 * std::f64::consts::PI)
}

const TRAPEZOID: TimeScaling = TimeScaling::Trapezoidal { v_max: 0.25, a_max: 1.0, w_max: 0.8, alpha_max: 4.0 };

/// The twist from central differences of the pose, base axes.
fn fd_twist(t: &Trajectory, at: f64, h: f64) -> Vector6<f64> {
    let (a, b) = (t.sample(at - h).unwrap().pose, t.sample(at + h).unwrap().pose);
    let v = (b.translation - a.translation) / (2.0 * h);
    let mid = t.sample(at).unwrap().pose.rotation;
    let w = mid * log_so3(&(a.rotation.transpose() * b.rotation)) / (2.0 * h);
    Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
}

#[test]
fn twist_and_acceleration_are_the_derivatives_of_pose_and_twist() {
    for path in [line(), circle()] {
        for timing in [TRAPEZOID, TimeScaling::Quintic { duration: 2.0 }] {
            let t = Trajectory::new(path, timing).unwrap();
            let total = t.duration();
            let mut checked = 0;
            for k in 1..40 {
                let at = total * k as f64 / 40.0;
                let h = 1e-6;
                let s = t.sample(at).unwrap();
                let err = (s.twist - fd_twist(&t, at, h)).amax();
                assert!(err < 1e-6, "twist off by {err:e} at t = {at}");
                // the trapezoid's acceleration jumps at its corners: skip an instant next to one
                let jump = (t.scaling(at + h).unwrap().2 - t.scaling(at - h).unwrap().2).abs() > 1e-3;
                if !jump {
                    let acc = (t.sample(at + h).unwrap().twist - t.sample(at - h).unwrap().twist) / (2.0 * h);
                    let e = (s.acceleration - acc).amax();
                    assert!(e < 1e-5, "acceleration off by {e:e} at t = {at}");
                    checked += 1;
                }
            }
            assert!(checked >= 36, "only {checked} instants checked");
        }
    }
}

#[test]
fn a_line_runs_from_start_to_end_straight_with_a_constant_turn_axis() {
    let t = Trajectory::new(line(), TRAPEZOID).unwrap();
    let Path::Line { start, end } = *t.path() else { panic!() };
    let (a, b) = (t.sample(-1.0).unwrap().pose, t.sample(t.duration() + 1.0).unwrap().pose);
    assert!((a.translation - start.translation).norm() < 1e-15 && (a.rotation - start.rotation).amax() < 1e-15);
    assert!((b.translation - end.translation).norm() < 1e-12 && (b.rotation - end.rotation).amax() < 1e-12);
    let dp = (end.translation - start.translation).normalize();
    for k in 0..=20 {
        let p = t.sample(t.duration() * k as f64 / 20.0).unwrap();
        let off = p.pose.translation - start.translation;
        assert!((off - dp * dp.dot(&off)).norm() < 1e-14, "off the segment");
        let w = p.twist.fixed_rows::<3>(3).into_owned();
        if w.norm() > 1e-12 {
            // slerp: one fixed axis, in base axes R0 log(R0^T R1)
            let axis = start.rotation * log_so3(&(start.rotation.transpose() * end.rotation));
            assert!(w.normalize().dot(&axis.normalize()) > 1.0 - 1e-12);
        }
    }
}

#[test]
fn the_trapezoid_keeps_every_bound_and_reaches_the_tighter_one() {
    let (v_max, a_max, w_max, alpha_max) = (0.25, 1.0, 0.8, 4.0);
    for path in [line(), circle()] {
        let t = Trajectory::new(path, TRAPEZOID).unwrap();
        let (mut v_top, mut w_top, mut a_top, mut al_top) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
        let n = 4000;
        for k in 0..=n {
            let s = t.sample(t.duration() * k as f64 / n as f64).unwrap();
            v_top = v_top.max(s.twist.fixed_rows::<3>(0).norm());
            w_top = w_top.max(s.twist.fixed_rows::<3>(3).norm());
            // a line's acceleration is all along it; a circle adds the centripetal part,
            // which the profile does not bound
            if matches!(path, Path::Line { .. }) {
                a_top = a_top.max(s.acceleration.fixed_rows::<3>(0).norm());
                al_top = al_top.max(s.acceleration.fixed_rows::<3>(3).norm());
            }
        }
        assert!(v_top <= v_max * (1.0 + 1e-12) && w_top <= w_max * (1.0 + 1e-12), "{v_top} {w_top}");
        assert!(a_top <= a_max * (1.0 + 1e-12) && al_top <= alpha_max * (1.0 + 1e-12), "{a_top} {al_top}");
        // cruising at the tighter of the two speed bounds
        assert!((v_top / v_max).max(w_top / w_max) > 1.0 - 1e-9, "{v_top} {w_top}");
    }
    // a short line cannot reach the cruise speed: a triangle, peak below v_max
    let short = Path::Line { start: pose([0.0; 3], [0.0; 3]), end: pose([0.01, 0.0, 0.0], [0.0; 3]) };
    let t = Trajectory::new(short, TRAPEZOID).unwrap();
    assert!((t.duration() - 2.0 * (0.01_f64 / a_max).sqrt()).abs() < 1e-12);
    assert!(t.sample(t.duration() / 2.0).unwrap().twist.norm() < v_max);
}

#[test]
fn the_quintic_starts_and_stops_at_rest() {
    let t = Trajectory::new(line(), TimeScaling::Quintic { duration: 1.5 }).unwrap();
    assert_eq!(t.duration(), 1.5);
    for at in [0.0, 1.5] {
        let (_, ds, dds) = t.scaling(at).unwrap();
        assert!(ds.abs() < 1e-12 && dds.abs() < 1e-12);
    }
    let (s, ds, _) = t.scaling(0.75).unwrap();
    assert!((s - 0.5).abs() < 1e-15 && (ds - 1.875 / 1.5).abs() < 1e-12); // 15/8 / T at the midpoint
}

#[test]
fn a_circle_keeps_its_radius_and_orientation_and_closes() {
    let t = Trajectory::new(circle(), TimeScaling::Quintic { duration: 3.0 }).unwrap();
    let start = t.sample(0.0).unwrap().pose;
    for k in 0..=30 {
        let p = t.sample(3.0 * k as f64 / 30.0).unwrap().pose;
        let r = p.translation - Vector3::new(0.4, 0.0, 0.4);
        assert!((Vector3::new(r.x, r.y, 0.0).norm() - 0.1).abs() < 1e-14 && r.z.abs() < 1e-14);
        assert_eq!(p.rotation, start.rotation);
    }
    assert!((t.sample(3.0).unwrap().pose.translation - start.translation).norm() < 1e-14);
    // a quarter turn about +z moves the start at +x of the centre to +y
    let quarter = circle_with(Vector3::new(0.4, 0.0, 0.4), Vector3::z(), std::f64::consts::FRAC_PI_2);
    let end = Trajectory::new(quarter, TRAPEZOID).unwrap().sample(1e9).unwrap().pose.translation;
    let expected = Vector3::new(0.4, 0.0, 0.4)
        + exp_so3(&Vector3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2)) * Vector3::new(0.1, 0.0, 0.0);
    assert!((end - expected).norm() < 1e-14);
}

#[test]
fn bad_paths_and_bounds_are_errors_that_say_what_to_give() {
    let doubled = SE3::new(rpy_matrix(0.0, 0.0, 0.0) * 2.0, Vector3::zeros());
    let msg = |p: Path, s: TimeScaling| Trajectory::new(p, s).unwrap_err().to_string();
    assert!(msg(Path::Line { start: doubled, end: doubled }, TRAPEZOID).contains("rotation is not orthonormal"));
    let flat = circle_with(Vector3::new(0.4, 0.0, 0.4), Vector3::zeros(), 1.0);
    assert!(msg(flat, TRAPEZOID).contains("axis is zero"));
    let on_axis = circle_with(Vector3::new(0.5, 0.0, 0.0), Vector3::z(), 1.0);
    assert!(msg(on_axis, TRAPEZOID).contains("radius 0"));
    let slow = TimeScaling::Trapezoidal { v_max: -1.0, a_max: 1.0, w_max: 1.0, alpha_max: 1.0 };
    assert!(msg(line(), slow).contains("invalid v_max: expected a finite value > 0, got -1"));
    assert!(msg(line(), TimeScaling::Quintic { duration: f64::NAN }).contains("got nan"));
    // a path that neither moves nor turns takes no time and stays put
    let still = Path::Line { start: pose([0.1; 3], [0.0; 3]), end: pose([0.1; 3], [0.0; 3]) };
    let t = Trajectory::new(still, TRAPEZOID).unwrap();
    assert_eq!(t.duration(), 0.0);
    assert_eq!(t.sample(0.5).unwrap().twist, Vector6::zeros());
    assert!(t.sample(f64::NAN).unwrap_err().to_string().contains("t must be finite"));
}

#[test]
fn waypoints_pass_every_via_point_at_rest_with_the_twist_of_the_pose() {
    use diffik::control::{Timed, Waypoints};
    let poses = [
        pose([0.4, -0.2, 0.5], [0.1, 0.2, -0.3]),
        pose([0.3, 0.3, 0.6], [0.9, -0.4, 0.5]),
        pose([0.5, 0.1, 0.3], [0.0, 0.3, 0.0]),
    ];
    for timing in [TimeScaling::Quintic { duration: 1.5 }, TRAPEZOID] {
        let w = Waypoints::new(&poses, timing).unwrap();
        assert_eq!(w.segments().len(), 2);
        let total: f64 = w.segments().iter().map(|s| s.duration()).sum();
        assert!((w.duration() - total).abs() < 1e-12);
        // at each via point: the pose, at rest
        let mut t = 0.0;
        for (k, p) in poses.iter().enumerate() {
            let s = w.sample(t).unwrap();
            assert!((s.pose.translation - p.translation).norm() < 1e-12, "via point {k}");
            assert!(log_so3(&(s.pose.rotation.transpose() * p.rotation)).norm() < 1e-12, "via point {k}");
            assert!(s.twist.norm() < 1e-12, "at rest at via point {k}: {}", s.twist.norm());
            t += w.segments().get(k).map_or(0.0, |s| s.duration());
        }
        // between them: the twist is the derivative of the pose, as for one segment
        let h = 1e-6;
        for i in 1..40 {
            let at = w.duration() * i as f64 / 40.0;
            let (a, b) = (w.sample(at - h).unwrap().pose, w.sample(at + h).unwrap().pose);
            let v = (b.translation - a.translation) / (2.0 * h);
            assert!((w.sample(at).unwrap().twist.fixed_rows::<3>(0) - v).norm() < 1e-6, "t = {at}");
        }
    }
    assert!(Waypoints::new(&poses[..1], TRAPEZOID).unwrap_err().to_string().contains("at least two"));
}
