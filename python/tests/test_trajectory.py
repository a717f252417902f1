"""dk.Trajectory from Python: the same samples as the Rust type's tests check (endpoints, derivatives
by central differences, the trapezoid's bounds), batched sampling equal to single samples, and errors."""

from __future__ import annotations

import numpy as np
import pytest

import diffik as dk


def _pose(xyz, rotvec):
    T = np.eye(4)
    T[:3, :3] = dk.spatial.exp_so3(rotvec)
    T[:3, 3] = xyz
    return T


START = _pose([0.4, -0.2, 0.5], [0.1, 0.2, -0.3])
END = _pose([0.3, 0.3, 0.6], [0.9, -0.4, 0.5])


def test_line_trapezoid_endpoints_bounds_and_derivatives():
    traj = dk.Trajectory.line(START, END, v_max=0.25, a_max=1.0, w_max=0.8, alpha_max=4.0)
    t = np.linspace(0.0, traj.duration, 2001)
    P, V, A = traj.sample(t)
    assert P.shape == (2001, 4, 4) and V.shape == (2001, 6) and A.shape == (2001, 6)
    np.testing.assert_allclose(P[0], START, atol=1e-15)
    np.testing.assert_allclose(P[-1], END, atol=1e-12)
    v, w = np.linalg.norm(V[:, :3], axis=1), np.linalg.norm(V[:, 3:], axis=1)
    assert v.max() <= 0.25 * (1 + 1e-12) and w.max() <= 0.8 * (1 + 1e-12)
    assert max(v.max() / 0.25, w.max() / 0.8) > 1 - 1e-6  # cruises at the tighter bound
    # the linear velocity by central differences of the positions
    h = 1e-6
    for ti in t[100:1900:200]:
        (Pa, _, _), (Pb, _, _) = traj.sample(ti - h), traj.sample(ti + h)
        np.testing.assert_allclose(traj.sample(ti)[1][:3], (Pb[:3, 3] - Pa[:3, 3]) / (2 * h), atol=1e-7)
    single = traj.sample(float(t[777]))
    assert single[0].shape == (4, 4) and single[1].shape == (6,) and traj.sample(np.float64(0.5))[1].shape == (6,)
    for batched, one in zip((P[777], V[777], A[777]), single, strict=True):
        np.testing.assert_array_equal(batched, one)


def test_circle_quintic_keeps_radius_and_orientation():
    start = _pose([0.5, 0.0, 0.4], [0.0, 0.0, 0.0])
    traj = dk.Trajectory.circle(start, [0.4, 0.0, 0.4], [0.0, 0.0, 1.0], duration=2.0)
    assert traj.duration == 2.0 and "circle" in repr(traj)
    P, V, _ = traj.sample(np.linspace(0.0, 2.0, 101))
    r = P[:, :3, 3] - [0.4, 0.0, 0.4]
    np.testing.assert_allclose(np.linalg.norm(r[:, :2], axis=1), 0.1, atol=1e-14)
    np.testing.assert_allclose(P[:, :3, :3], np.broadcast_to(start[:3, :3], (101, 3, 3)), atol=0)
    np.testing.assert_allclose(V[[0, -1]], 0.0, atol=1e-15)  # starts and stops at rest
    np.testing.assert_allclose(P[-1], start, atol=1e-14)  # a full turn closes


def test_errors():
    with pytest.raises(dk.InvalidParameterError, match="either duration= .* or v_max= and a_max="):
        dk.Trajectory.line(START, END)
    with pytest.raises(dk.InvalidParameterError, match="either duration="):
        dk.Trajectory.line(START, END, duration=1.0, v_max=0.1, a_max=1.0)
    sheared = START.copy()
    sheared[:3, :3] *= 2.0
    with pytest.raises(dk.InvalidParameterError, match="rotation is not orthonormal"):
        dk.Trajectory.line(sheared, END, duration=1.0)
    with pytest.raises(dk.InvalidParameterError, match="radius 0"):
        dk.Trajectory.circle(START, START[:3, 3], [0, 0, 1], duration=1.0)
    traj = dk.Trajectory.line(START, END, duration=1.0)
    with pytest.raises(dk.NonFiniteError, match="t must be finite"):
        traj.sample([0.1, np.nan])
    with pytest.raises(dk.ShapeError):
        traj.sample(np.zeros((2, 2)))


def test_waypoints_visit_every_pose_at_rest_and_track():
    robot = dk.robots.panda()
    q = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    a = robot.fk(q)
    b, c = a.copy(), a.copy()
    b[:3, 3] += [0.1, 0.0, 0.0]
    c[:3, 3] += [0.1, 0.1, -0.05]
    path = dk.Trajectory.waypoints(np.stack([a, b, c]), duration=1.0)
    assert path.duration == pytest.approx(2.0)
    poses, twists, _ = path.sample(np.array([0.0, 1.0, 2.0]))
    np.testing.assert_allclose(poses, np.stack([a, b, c]), atol=1e-12)
    np.testing.assert_allclose(twists, 0, atol=1e-12)
    log = dk.control.track(robot, path, dk.control.CLIK(robot), 0.01, q)
    assert log.summary()["max_position_error"] < 2e-3
    with pytest.raises(dk.ShapeError):
        dk.Trajectory.waypoints(a, duration=1.0)
    with pytest.raises(dk.InvalidParameterError, match="at least two"):
        dk.Trajectory.waypoints(a[None], duration=1.0)
