"""The layers above the model on kinematic trees: singularity analysis of any frame (a hand of a dual arm,
a foot of a floating-base humanoid) and collision models built from every link's <collision> of a tree.

References: the analysis against numpy's SVD of the frame's own Jacobian columns; the collision model of a
floating-base robot against the same URDF loaded with a fixed base (self-distances do not depend on where
the base is), and its distance Jacobian against finite differences through ``integrate``."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest
from _robots import WHOLE
from conftest import CASES, SEED, find_data_file

import diffik as dk


def urdf_path(name):
    path = find_data_file(*WHOLE[name])
    if path is None:
        pytest.skip(f"{name}: example-robot-data is not installed")
    return str(path)


def support_columns(robot, frame):
    """The columns of the frame's Jacobian that are not zero at some random configuration."""
    mask = np.zeros(robot.nv, dtype=bool)
    for q in robot.random_configurations(8, SEED):
        mask |= np.abs(robot.jacobian(q, frame=frame)).max(axis=0) > 0
    return np.flatnonzero(mask)


@pytest.mark.parametrize("frame", ["left_hand_link", "right_hand_link"])
def test_analysis_of_one_hand_of_a_dual_arm_is_that_hands_jacobian(frame):
    robot = dk.Model.from_urdf(urdf_path("baxter"))
    cols = support_columns(robot, frame)
    assert 0 < len(cols) < robot.nv
    for q in robot.random_configurations(max(CASES // 10, 5), SEED):
        rep = dk.analyze(robot, q, task="full", frame=frame)
        j = robot.jacobian(q, frame=frame)[:, cols]
        s = np.linalg.svd(j, compute_uv=False)
        np.testing.assert_allclose(rep.singular_values, s, rtol=1e-10, atol=1e-12)
        assert rep.manipulability == pytest.approx(np.prod(s), rel=1e-9)
    # a stretched arm (every joint of that hand's arm at zero but the shoulder) loses a direction; the
    # combination that moves the hand not at all lies in that arm's columns only
    q = np.zeros(robot.nq)
    rep = dk.analyze(robot, q, task="position", frame=frame)
    dep = np.asarray(rep.dependent_joints)
    assert dep.shape[0] == robot.nv
    if dep.shape[1]:
        outside = np.setdiff1d(np.arange(robot.nv), cols)
        assert np.abs(dep[outside]).max() < 1e-12
        j = robot.jacobian(q, frame=frame)[:3]
        assert np.abs(j @ dep).max() <= 1e-2 * np.linalg.norm(j, 2) + 1e-12


def test_analysis_names_the_frame_and_refuses_unknown_ones():
    robot = dk.Model.from_urdf(urdf_path("baxter"))
    with pytest.raises(dk.UnknownNameError, match="left_hand_link"):
        dk.analyze(robot, np.zeros(robot.nq), frame="left_hnd")
    with pytest.raises(dk.DiffikError, match="fixed to the base"):
        dk.analyze(robot, np.zeros(robot.nq), frame=robot.frame_names[0])


def test_a_floating_base_frame_is_never_singular_and_names_each_velocity():
    robot = dk.Model.from_urdf(urdf_path("talos"), floating_base="free")
    names = robot.velocity_names
    assert len(names) == robot.nv and names[0].endswith(".vx") and names[5].endswith(".wz")
    assert names[6:] == robot.joint_names[1:]
    for q in robot.random_configurations(5, SEED):
        rep = dk.analyze(robot, q, frame="left_sole_link")
        assert rep.rank == 6 and not rep.singular and rep.manipulability > 0
        assert np.asarray(rep.dependent_joints).shape[0] == robot.nv


def test_a_floating_base_collision_model_equals_the_fixed_base_one_and_its_jacobian_is_the_derivative():
    path = urdf_path("talos")
    free = dk.Model.from_urdf(path, floating_base="free")
    fixed = dk.Model.from_urdf(path)
    share = [str(pathlib.Path(path).parents[4])]  # package://example-robot-data/... resolves under share/
    cm_free = dk.collision.CollisionModel(free, urdf=path, package_dirs=share)
    cm_fixed = dk.collision.CollisionModel(fixed, urdf=path, package_dirs=share)
    assert cm_free.pairs == cm_fixed.pairs and len(cm_free.pairs) > 0
    rng = np.random.default_rng(SEED)
    for q in free.random_configurations(max(CASES // 20, 3), SEED):
        d_free = cm_free.distances(q).distance
        d_fixed = cm_fixed.distances(q[7:]).distance
        np.testing.assert_allclose(d_free, d_fixed, atol=1e-9)
        # the distance Jacobian (P, nv) against central differences through integrate
        jac = cm_free.distance_jacobian(q)
        assert jac.shape == (len(cm_free.pairs), free.nv)
        far = d_free > 1e-3
        h = 1e-6
        for c in rng.choice(free.nv, size=8, replace=False):
            e = np.zeros(free.nv)
            e[c] = h
            fd = (
                cm_free.distances(free.integrate(q, e)).distance - cm_free.distances(free.integrate(q, -e)).distance
            ) / (2 * h)
            np.testing.assert_allclose(jac[far, c], fd[far], atol=1e-5)
        # the base's own motion moves nothing relative to the robot: zero self-distance rates
        np.testing.assert_allclose(jac[:, :6], 0.0, atol=1e-9)
