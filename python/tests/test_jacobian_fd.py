"""Jacobians of every built-in against finite differences of forward kinematics."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CASES, SEED
from scipy.spatial.transform import Rotation

import diffik as dk

H = 1e-6
TOL = 1e-7  # central differences: error O(h^2) plus rounding O(eps / h)


def vee_log(R):
    return Rotation.from_matrix(R).as_rotvec()


def fd_twist(robot, q, dq, frame=None):
    """Tip velocity [v; w] (w in base axes) for joint velocity dq, by central differences."""
    Tp = robot.fk(q + H * dq, frame=frame)
    Tm = robot.fk(q - H * dq, frame=frame)
    v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * H)
    w = vee_log(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * H)
    return v, w


@pytest.mark.parametrize("name", dk.robots.names())
def test_world_body_space_against_fd(name):
    robot = dk.robots.load(name)
    rng = np.random.default_rng(SEED)
    for q in robot.random_configurations(CASES, seed=SEED):
        dq = rng.normal(size=robot.nq)
        v, w = fd_twist(robot, q, dq)
        T = robot.fk(q)
        R, p = T[:3, :3], T[:3, 3]
        np.testing.assert_allclose(robot.jacobian(q) @ dq, np.r_[v, w], atol=TOL)
        np.testing.assert_allclose(robot.jacobian(q, reference="body") @ dq, np.r_[R.T @ v, R.T @ w], atol=TOL)
        np.testing.assert_allclose(robot.jacobian(q, reference="space") @ dq, np.r_[v + np.cross(p, w), w], atol=TOL)


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_intermediate_frames_against_fd(name):
    robot = dk.robots.load(name)
    q = robot.random_configurations(1, seed=SEED + 1)[0]
    for frame in robot.frame_names[1:]:
        J = robot.jacobian(q, frame=frame)
        for i in range(robot.nq):
            e = np.zeros(robot.nq)
            e[i] = 1.0
            v, w = fd_twist(robot, q, e, frame=frame)
            np.testing.assert_allclose(J[:, i], np.r_[v, w], atol=TOL, err_msg=f"{frame} column {i}")


def test_position_jacobian_is_top_rows():
    robot = dk.robots.ur5()
    q = robot.random_configurations(1, seed=2)[0]
    np.testing.assert_array_equal(robot.position_jacobian(q), robot.jacobian(q)[:3])


@pytest.mark.parametrize("euler,seq", [("zyz", "ZYZ"), ("rpy", "xyz")])
def test_analytical_jacobian_against_fd(euler, seq):
    robot = dk.robots.puma560()
    checked = 0
    for q in robot.random_configurations(CASES, seed=SEED + 3):
        try:
            JA = robot.analytical_jacobian(q, euler=euler)
        except dk.SingularError:
            continue

        def angles(qq):
            # scipy: "ZYZ" intrinsic = Rz Ry Rz; "xyz" extrinsic = Rz(yaw) Ry(pitch) Rx(roll)
            return Rotation.from_matrix(robot.fk(qq)[:3, :3]).as_euler(seq)

        a0 = angles(q)
        for i in range(robot.nq):
            e = np.zeros(robot.nq)
            e[i] = H
            d = (angles(q + e) - angles(q - e) + np.pi) % (2 * np.pi) - np.pi
            np.testing.assert_allclose(JA[3:, i], d / (2 * H), atol=1e-6, err_msg=f"{a0} col {i}")
            np.testing.assert_allclose(JA[:3, i], robot.jacobian(q)[:3, i], atol=1e-15)
        checked += 1
    assert checked > CASES // 2
