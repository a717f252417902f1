"""Models from DH tables, screw axes and the builder; Modern Robotics' published examples."""

from __future__ import annotations

import numpy as np
from conftest import CASES, SEED

import diffik as dk

PI = np.pi

# Lynch & Park, Modern Robotics (2017), Example 4.7 / FKinSpace and FKinBody docstrings.
MR_M = np.array([[-1, 0, 0, 0], [0, 1, 0, 6], [0, 0, -1, 2], [0, 0, 0, 1]], dtype=float)
MR_S = np.array([[0, 0, 1, 4, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, -1, -6, 0, -0.1]])
MR_B = np.array([[0, 0, -1, 2, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 1, 0, 0, 0.1]])
MR_T = np.array([[0, 1, 0, -5], [1, 0, 0, 4], [0, 0, -1, 1.68584073], [0, 0, 0, 1]])


def test_modern_robotics_fk_space_and_body():
    theta = [PI / 2, 3, PI]
    np.testing.assert_allclose(dk.from_screws(MR_M, MR_S).fk(theta), MR_T, atol=1e-8)
    np.testing.assert_allclose(dk.from_screws(MR_M, MR_B, body=True).fk(theta), MR_T, atol=1e-8)


def test_modern_robotics_jacobian_body_and_space():
    # JacobianBody / JacobianSpace docstring examples; MR orders rows (w; v), diffik [v; w].
    screws = np.array([[0, 0, 1, 0, 0.2, 0.2], [1, 0, 0, 2, 0, 3], [0, 1, 0, 0, 2, 1], [1, 0, 0, 0.2, 0.3, 0.4]])
    theta = [0.2, 1.1, 0.1, 1.2]
    jb = np.array(
        [
            [-0.04528405, 0.99500417, 0, 1],
            [0.74359313, 0.09304865, 0.36235775, 0],
            [-0.66709716, 0.03617541, -0.93203909, 0],
            [2.32586047, 1.66809, 0.56410831, 0.2],
            [-1.44321167, 2.94561275, 1.43306521, 0.3],
            [-2.06639565, 1.82881722, -1.58868628, 0.4],
        ]
    )
    js = np.array(
        [
            [0, 0.98006658, -0.09011564, 0.95749426],
            [0, 0.19866933, 0.4445544, 0.28487557],
            [1, 0, 0.89120736, -0.04528405],
            [0, 1.95218638, -2.21635216, -0.51161537],
            [0.2, 0.43654132, -2.43712573, 2.77535713],
            [0.2, 2.96026613, 3.23573065, 2.22512443],
        ]
    )
    body = dk.from_screws(np.eye(4), screws, body=True)
    np.testing.assert_allclose(body.jacobian(theta, reference="body"), np.r_[jb[3:], jb[:3]], atol=1e-7)
    space = dk.from_screws(np.eye(4), screws)
    np.testing.assert_allclose(space.jacobian(theta, reference="space"), np.r_[js[3:], js[:3]], atol=1e-7)


PUMA_STD = np.array(  # the built-in puma560's standard table: a, alpha, d, theta
    [
        [0, PI / 2, 0.67183, 0],
        [0.4318, 0, 0, 0],
        [0.0203, -PI / 2, 0.15005, 0],
        [0, PI / 2, 0.4318, 0],
        [0, -PI / 2, 0, 0],
        [0, 0, 0, 0],
    ]
)


def test_modified_dh_of_the_same_robot_agrees_with_standard():
    # Moving each row's Tx(a) Rx(alpha) to the start of the next row turns a standard table into a
    # modified one: row i = (a_{i-1}, alpha_{i-1}, d_i, theta_i); the last Tx Rx becomes the tool.
    std = dk.from_dh(PUMA_STD)
    mod_table = np.c_[np.r_[[[0, 0]], PUMA_STD[:-1, :2]], PUMA_STD[:, 2:]]
    a, alpha = PUMA_STD[-1, :2]
    tool = _tx(a) @ _rx(alpha)
    mod = dk.from_dh(mod_table, convention="modified", tool=tool)
    builtin = dk.robots.puma560()
    for q in builtin.random_configurations(CASES, seed=SEED):
        np.testing.assert_allclose(mod.fk(q), std.fk(q), atol=1e-14)
        np.testing.assert_allclose(builtin.fk(q), std.fk(q), atol=1e-14)
        np.testing.assert_allclose(mod.jacobian(q), std.jacobian(q), atol=1e-14)
        # joint i turns about z of modified frame i and of standard frame i-1: the same axis
        for i in range(2, 7):
            z_mod = mod.fk(q, frame=f"link{i}")[:3, 2]
            z_std = std.fk(q, frame=f"link{i - 1}")[:3, 2]
            np.testing.assert_allclose(z_mod, z_std, atol=1e-14)


def _rx(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def test_dh_two_link_both_conventions():
    l1, l2 = 0.7, 0.4
    std = dk.from_dh([[l1, 0, 0, 0], [l2, 0, 0, 0]])
    mod = dk.from_dh([[0, 0, 0, 0], [l1, 0, 0, 0]], convention="modified", tool=_tx(l2))
    for q in np.random.default_rng(SEED).uniform(-PI, PI, (CASES, 2)):
        np.testing.assert_allclose(std.fk(q), mod.fk(q), atol=1e-14)
        expected = [l1 * np.cos(q[0]) + l2 * np.cos(q.sum()), l1 * np.sin(q[0]) + l2 * np.sin(q.sum()), 0]
        np.testing.assert_allclose(std.fk(q)[:3, 3], expected, atol=1e-14)
    assert mod.tip == "tool" and "link2" in mod.frame_names


def _tx(x):
    T = np.eye(4)
    T[0, 3] = x
    return T


def test_dh_prismatic_and_offsets():
    # A revolute joint with a pi/2 offset, then a prismatic joint along the new z.
    m = dk.from_dh(
        [[0, PI / 2, 0.2, PI / 2], [0, 0, 0.1, 0]], kinds=["revolute", "prismatic"], lower=[-3, 0], upper=[3, 1]
    )
    assert m.joint_kinds == ["revolute", "prismatic"]
    T = m.fk([0.0, 0.5])
    # theta1 = pi/2: x1 = y0, z1 = x0 (alpha = pi/2 about x1); then d2 = 0.1 + 0.5 along z1 = x0.
    np.testing.assert_allclose(T[:3, 3], [0.6, 0, 0.2], atol=1e-15)
    np.testing.assert_allclose(m.upper, [3, 1])


def test_builder_matches_dh_and_tool():
    b = dk.ModelBuilder("arm", "base")
    b.joint("j1", "continuous", "base", "l1")
    b.joint("j2", "revolute", "l1", "l2", origin=_tx(0.7), lower=-2, upper=2)
    b.frame("tip", "l2", _tx(0.4))
    arm = b.build("tip")
    std = dk.from_dh([[0.7, 0, 0, 0], [0.4, 0, 0, 0]])
    for q in np.random.default_rng(SEED).uniform(-2, 2, (CASES, 2)):
        np.testing.assert_allclose(arm.fk(q), std.fk(q), atol=1e-14)
        np.testing.assert_allclose(arm.jacobian(q), std.jacobian(q), atol=1e-14)
    tooled = arm.with_tool(_tx(0.1), name="pen")
    assert tooled.tip == "pen"
    np.testing.assert_allclose(tooled.fk([0, 0])[:3, 3], [1.2, 0, 0], atol=1e-15)
    assert arm.with_tip("l2").tip == "l2"


def test_builder_non_unit_axis_is_normalised():
    b = dk.ModelBuilder()
    b.joint("j", "revolute", "base", "l", axis=(0, 0, 5), lower=-1, upper=1)
    b.frame("tip", "l", _tx(1.0))
    np.testing.assert_allclose(b.build("tip").fk([PI / 2])[:3, 3], [0, 1, 0], atol=1e-15)


def test_helical_joint_pitch():
    b = dk.ModelBuilder()
    b.joint("screw", "helical", "base", "nut", pitch=0.01)
    m = b.build("nut")
    T = m.fk([2 * PI])
    np.testing.assert_allclose(T[:3, 3], [0, 0, 0.02 * PI], atol=1e-15)
    np.testing.assert_allclose(m.jacobian([0.3]).ravel(), [0, 0, 0.01, 0, 0, 1], atol=1e-15)


def test_joint_and_frame_placements_rebuild_fk():
    """The model's structure as data (what a simulator is built from): the product of the joint
    placements and the joint motions about z, then each frame's placement, equals fk_all."""

    def motion(kind, q):
        T = np.eye(4)
        if kind == "prismatic":
            T[2, 3] = q
        else:
            c, s = np.cos(q), np.sin(q)
            T[:2, :2] = [[c, -s], [s, c]]
        return T

    for name in dk.robots.names():
        robot = dk.robots.load(name)
        placements, parents, offsets = robot.joint_placements, robot.frame_parents, robot.frame_placements
        assert placements.shape == (robot.nq, 4, 4) and offsets.shape == (len(robot.frame_names), 4, 4)
        assert parents[0] is None and len(parents) == len(robot.frame_names)
        for q in robot.random_configurations(max(CASES // 5, 3), seed=SEED):
            joints, T = [], np.eye(4)
            for P, kind, qi in zip(placements, robot.joint_kinds, q, strict=True):
                T = T @ P @ motion(kind, qi)
                joints.append(T)
            want = dict(zip(robot.frame_names, robot.fk_all(q), strict=True))
            for frame, parent, X in zip(robot.frame_names, parents, offsets, strict=True):
                got = (np.eye(4) if parent is None else joints[parent]) @ X
                np.testing.assert_allclose(got, want[frame], atol=1e-12, err_msg=f"{name}: {frame}")
