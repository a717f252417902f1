"""FK and the three Jacobian references against Pinocchio on real URDFs."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CASES, REFERENCE_ROBOTS, SEED, reference_urdf

import diffik as dk

pin = pytest.importorskip("pinocchio")

TOL = 1e-12


class PinChain:
    """Pinocchio's model of a URDF, read through diffik's joint order."""

    def __init__(self, path, robot: dk.Model, tip: str):
        self.model = pin.buildModelFromUrdf(str(path))
        self.data = self.model.createData()
        self.frame = self.model.getFrameId(tip)
        ids = [self.model.getJointId(n) for n in robot.joint_names]
        self.idx_q = [self.model.joints[i].idx_q for i in ids]
        self.idx_v = [self.model.joints[i].idx_v for i in ids]

    def q(self, q):
        full = pin.neutral(self.model)
        full[self.idx_q] = q
        return full

    def fk(self, q):
        pin.framesForwardKinematics(self.model, self.data, self.q(q))
        return self.data.oMf[self.frame].homogeneous

    def jacobian(self, q, reference):
        rf = {"world": pin.LOCAL_WORLD_ALIGNED, "body": pin.LOCAL, "space": pin.WORLD}[reference]
        full = self.q(q)
        pin.computeJointJacobians(self.model, self.data, full)
        pin.updateFramePlacements(self.model, self.data)
        J = pin.getFrameJacobian(self.model, self.data, self.frame, rf)
        return J[:, self.idx_v]


@pytest.fixture(params=sorted(REFERENCE_ROBOTS))
def loaded(request):
    path, base, tip, builtin = reference_urdf(request.param)
    robot = dk.Model.from_urdf(str(path), base=base, tip=tip)
    return robot, PinChain(path, robot, tip), builtin


def test_fk_matches_pinocchio(loaded):
    robot, ref, _ = loaded
    for q in robot.random_configurations(CASES, seed=SEED):
        np.testing.assert_allclose(robot.fk(q), ref.fk(q), rtol=0, atol=TOL)


@pytest.mark.parametrize("reference", ["world", "body", "space"])
def test_jacobians_match_pinocchio(loaded, reference):
    robot, ref, _ = loaded
    for q in robot.random_configurations(CASES, seed=SEED + 1):
        np.testing.assert_allclose(robot.jacobian(q, reference=reference), ref.jacobian(q, reference), atol=TOL)


@pytest.mark.parametrize("name", ["LOCAL_WORLD_ALIGNED", "LOCAL", "local_world_aligned", "local"])
def test_pinocchio_reference_names_mean_what_they_mean_in_pinocchio(loaded, name):
    robot, ref, _ = loaded
    rf = getattr(pin, name.upper())
    q = robot.random_configurations(1, seed=SEED + 3)[0]
    full = ref.q(q)
    pin.computeJointJacobians(ref.model, ref.data, full)
    pin.updateFramePlacements(ref.model, ref.data)
    expected = pin.getFrameJacobian(ref.model, ref.data, ref.frame, rf)[:, ref.idx_v]
    np.testing.assert_allclose(robot.jacobian(q, reference=name), expected, atol=TOL)


def test_pinocchio_world_is_refused_not_guessed(loaded):
    robot, _, _ = loaded
    with pytest.raises(dk.InvalidParameterError, match="Pinocchio's WORLD is the twist at the base origin"):
        robot.jacobian(robot.neutral(), reference="WORLD")


def test_every_frame_matches_pinocchio(loaded):
    robot, ref, _ = loaded
    q = robot.random_configurations(1, seed=SEED + 2)[0]
    ref.fk(q)
    for name, pose in zip(robot.frame_names, robot.fk_all(q), strict=True):
        fid = ref.model.getFrameId(name)
        np.testing.assert_allclose(pose, ref.data.oMf[fid].homogeneous, atol=TOL, err_msg=name)


def test_batched_matches_pinocchio(loaded):
    robot, ref, _ = loaded
    Q = robot.random_configurations(300, seed=SEED + 3)  # large enough to run in parallel
    T, J = robot.fk_jacobian(Q)
    for i in range(0, 300, 37):
        np.testing.assert_allclose(T[i], ref.fk(Q[i]), atol=TOL)
        np.testing.assert_allclose(J[i], ref.jacobian(Q[i], "world"), atol=TOL)


# The UR5 and iiwa URDFs write pi/2 and pi with 11 decimals (1.57079632679, an error of 4.9e-12 rad
# per joint); the built-ins use the exact angles, so over 7 joints and ~1.3 m of reach they may
# differ by some 1e-11. The Panda URDF writes pi/2 in full and is held to TOL.
ROUNDED_PI_TOL = {"panda": TOL, "ur5": 1e-10, "iiwa14": 1e-10}


def test_builtin_agrees_with_urdf(loaded):
    robot, _, builtin = loaded
    tol = ROUNDED_PI_TOL[builtin]
    b = dk.robots.load(builtin)
    assert b.joint_names == robot.joint_names
    assert b.tip == robot.tip
    np.testing.assert_allclose(b.lower, robot.lower, atol=1e-10)
    np.testing.assert_allclose(b.upper, robot.upper, atol=1e-10)
    for q in robot.random_configurations(CASES, seed=SEED + 4):
        np.testing.assert_allclose(b.fk(q), robot.fk(q), atol=tol)
        for reference in ("world", "body", "space"):
            np.testing.assert_allclose(
                b.jacobian(q, reference=reference), robot.jacobian(q, reference=reference), atol=tol
            )
