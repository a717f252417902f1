"""Statics from Python: tau = J^T w and virtual work, tip wrenches, frame changes, ellipsoids, the load cell."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import CASES, SEED

import diffik as dk
from diffik import statics


def test_joint_torques_virtual_work(rng):
    panda = dk.robots.panda()
    Q = panda.random_configurations(CASES, seed=SEED)
    for q in Q:
        J = panda.jacobian(q)
        w = rng.normal(size=6)
        q_dot = rng.normal(size=7)
        tau = statics.joint_torques(J, w)
        np.testing.assert_allclose(tau, J.T @ w, atol=1e-12)
        assert tau @ q_dot == pytest.approx(w @ (J @ q_dot), rel=1e-10, abs=1e-12)
    Js = panda.jacobian(Q)
    W = rng.normal(size=(len(Q), 6))
    np.testing.assert_allclose(statics.joint_torques(Js, W), np.einsum("nji,nj->ni", Js, W), atol=1e-12)


def test_tip_wrench_pinv_and_dls():
    arm = dk.robots.planar2(1.0, 0.7)
    tau = np.array([0.3, -0.2])
    for t2, near in [(1.0, False), (1e-3, True)]:
        J = arm.jacobian([0.4, t2])[:2]
        tw = statics.tip_wrench(J, tau)
        np.testing.assert_allclose(J.T @ tw.wrench, tau, atol=1e-9)
        assert tw.near_singular is near
        d = statics.tip_wrench(J, tau, method="dls", damping=0.05)
        assert np.linalg.norm(d.wrench) <= np.linalg.norm(tau) / (2 * 0.05) + 1e-12
    J = arm.jacobian([0.4, 0.0])[:2]
    tw = statics.tip_wrench(J, [0.3, 0.5])
    assert tw.near_singular and np.linalg.norm(tw.residual) > 1e-3 and np.isfinite(tw.wrench).all()
    with pytest.raises(dk.UnknownNameError, match="dls"):
        statics.tip_wrench(J, tau, method="svd")
    with pytest.raises(dk.ShapeError):
        statics.tip_wrench(J, [1.0])
    with pytest.raises(dk.ShapeError):
        statics.joint_torques(J, [1.0, 2.0, 3.0])
    with pytest.raises(dk.NonFiniteError):
        statics.joint_torques(np.full((2, 2), np.nan), [1.0, 2.0])


def test_frame_changes_preserve_power(rng):
    for _ in range(CASES):
        a = rng.normal(size=3)
        angle = np.linalg.norm(a)
        k = a / angle
        K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        R = np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, rng.normal(size=3)
        t = rng.normal(size=6)
        w = rng.normal(size=6)
        t2 = statics.twist_to_frame(t, T)
        w2 = statics.wrench_to_frame(w, T)
        np.testing.assert_allclose(t2[3:], R @ t[3:], atol=1e-12)
        np.testing.assert_allclose(t2[:3], R @ t[:3] + np.cross(T[:3, 3], R @ t[3:]), atol=1e-12)
        assert w @ t == pytest.approx(w2 @ t2)
    with pytest.raises(dk.ShapeError):
        statics.wrench_to_frame(np.zeros(5), np.eye(4))
    with pytest.raises(dk.InvalidParameterError):
        statics.wrench_to_frame(np.zeros(6))


def test_ellipsoids():
    J = dk.robots.panda().jacobian(dk.robots.panda().neutral())
    f = statics.force_ellipsoid(J)
    v = statics.velocity_ellipsoid(J)
    np.testing.assert_array_equal(f.axes, v.axes)
    np.testing.assert_allclose(f.lengths * v.lengths, 1.0)
    J = dk.robots.planar2().jacobian([0.3, 0.0])[:2]
    f = statics.force_ellipsoid(J)
    assert f.lengths[1] > 1e12 and abs(np.linalg.norm(f.axes[:, 1]) - 1) < 1e-12


def test_load_cell_on_link_two(rng):
    # the notes' example: a 6-axis load cell halfway along link 2 of the planar 3-link arm
    l1, l2, l3 = 1.0, 0.8, 0.5
    arm = dk.robots.planar3(l1, l2, l3)
    offset = np.eye(4)
    offset[0, 3] = -l2 / 2
    model = arm.with_tip("link2").with_tool(offset, "load_cell").with_tip("link3")
    for _ in range(CASES):
        q = rng.uniform(-3, 3, size=3)
        s3, c3 = math.sin(q[2]), math.cos(q[2])
        reading = rng.normal(size=6)
        at_eff = statics.wrench_to_frame(reading, robot=model, q=q, source="load_cell", target="link3")
        R = np.array([[c3, s3, 0], [-s3, c3, 0], [0, 0, 1]])
        lower = np.array([[0, 0, l2 / 2 * s3], [0, 0, l3 + l2 / 2 * c3], [l3 * s3, -l3 * c3 - l2 / 2, 0]])
        notes = np.block([[R, np.zeros((3, 3))], [lower, R]])
        np.testing.assert_allclose(at_eff, notes @ reading, atol=1e-12)
        T = statics.relative_pose(model, q, "load_cell", "link3")
        np.testing.assert_allclose(statics.wrench_to_frame(reading, T), at_eff, atol=1e-12)
