"""One frame seen from another (the relative pose and its Jacobian, against a finite difference of the
relative pose through integrate), several frames' Jacobians from one pass (equal to one call each), and
reduced models (joints locked at values) against Pinocchio's buildReducedModel."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CASES, SEED

import diffik as dk

pin = pytest.importorskip("pinocchio")

import _pin_pairs as pairs  # noqa: E402
from _pin_pairs import to_pinocchio  # noqa: E402

PAIRS = {
    "talos": ("gripper_left_base_link", "gripper_right_base_link", "free"),
    "baxter": ("left_gripper", "right_gripper", None),
    "allegro": ("link_3.0_tip", "palm_link", None),
    "solo12": ("FL_FOOT", "HR_FOOT", "free"),
}


def log_rotation(R: np.ndarray) -> np.ndarray:
    return pin.log3(R)


@pytest.mark.parametrize("name", PAIRS)
def test_relative_jacobian_is_the_derivative_of_the_relative_pose(name):
    frame, root, base = PAIRS[name]
    model = dk.Model.from_urdf(pairs.urdf(name), floating_base=base)
    h = 1e-6
    for q in model.random_configurations(max(CASES // 20, 3), SEED):
        pose, jac = model.relative_jacobian(q, frame, root)
        np.testing.assert_allclose(pose, np.linalg.inv(model.fk(q, frame=root)) @ model.fk(q, frame=frame), atol=1e-12)
        assert jac.shape == (6, model.nv)
        fd = np.empty_like(jac)
        for k in range(model.nv):
            e = np.zeros(model.nv)
            e[k] = h
            plus, _ = model.relative_jacobian(model.integrate(q, e), frame, root)
            minus, _ = model.relative_jacobian(model.integrate(q, -e), frame, root)
            fd[:3, k] = (plus[:3, 3] - minus[:3, 3]) / (2 * h)
            # w with dR/dt = [w]x R, in root's axes
            fd[3:, k] = log_rotation(plus[:3, :3] @ minus[:3, :3].T) / (2 * h)
        np.testing.assert_allclose(jac, fd, rtol=0, atol=1e-7)
        # base motion moves both frames alike
        if base == "free":
            np.testing.assert_allclose(jac[:, :6], 0, atol=1e-12)


@pytest.mark.parametrize("reference", ["world", "body", "space"])
def test_jacobians_of_several_frames_are_one_call_each(reference):
    model = dk.Model.from_urdf(pairs.urdf("talos"), floating_base="free")
    frames = ["left_sole_link", "right_sole_link", "gripper_left_base_link", "torso_2_link"]
    for q in model.random_configurations(5, SEED):
        stack = model.jacobians(q, frames, reference)
        assert stack.shape == (4, 6, model.nv)
        for k, f in enumerate(frames):
            np.testing.assert_array_equal(stack[k], model.jacobian(q, frame=f, reference=reference))
    with pytest.raises(dk.UnknownNameError, match="valid names: left_sole_link"):
        model.jacobians(model.neutral(), ["left_sole"], "world")


@pytest.mark.parametrize(
    ("name", "base", "locked"),
    [
        ("talos", "free", ["arm_left_1_joint", "arm_left_2_joint", "leg_right_4_joint", "head_1_joint"]),
        ("baxter", None, ["left_s0", "right_e1", "head_pan"]),
        ("tiago", None, ["wheel_left_joint", "torso_lift_joint"]),
    ],
)
def test_reduced_model_equals_pinocchios_build_reduced_model(name, base, locked):
    model, pm = pairs.both(pin, name, base, False)
    rng = np.random.default_rng(SEED)
    q_lock = model.random_configurations(1, SEED + 3)[0]
    lock = {j: q_lock[model.idx_q(j)] for j in locked}
    small = model.reduced(lock)
    ids = [pm.getJointId(j) for j in locked]
    pm_small = pin.buildReducedModel(pm, ids, to_pinocchio(model, pm, q_lock))
    pd = pm_small.createData()
    assert (small.nq, small.nv) == (model.nq - len(locked), model.nv - len(locked))
    assert [n for n in small.joint_names if n in set(pm_small.names)] == [
        n for n in pm_small.names[1:] if n in set(small.joint_names)
    ]
    frames = [f for f in small.frame_names if pm_small.existFrame(f)]
    assert set(frames) >= {f for f in model.frame_names if pm.existFrame(f)}
    for q in small.random_configurations(max(CASES // 20, 3), int(rng.integers(1 << 30))):
        qp = to_pinocchio(small, pm_small, q)
        pin.framesForwardKinematics(pm_small, pd, qp)
        pin.computeJointJacobians(pm_small, pd, qp)
        poses = dict(zip(small.frame_names, small.fk_all(q), strict=True))
        for f in frames:
            fid = pm_small.getFrameId(f)
            np.testing.assert_allclose(poses[f], pd.oMf[fid].homogeneous, rtol=0, atol=1e-12, err_msg=f)
        f = frames[-1]
        np.testing.assert_allclose(
            small.jacobian(q, frame=f),
            pin.getFrameJacobian(pm_small, pd, pm_small.getFrameId(f), pin.LOCAL_WORLD_ALIGNED),
            rtol=0,
            atol=1e-12,
        )
        # the full model at the locked values agrees frame by frame
        full = model.neutral()
        for j in small.joint_names:
            a, b = small.idx_q(j), model.idx_q(j)
            if a is not None:
                n = 7 if j == "root_joint" else 1
                full[b : b + n] = q[a : a + n]
        for j, v in lock.items():
            full[model.idx_q(j)] = v
        full_poses = dict(zip(model.frame_names, model.fk_all(full), strict=True))
        for f in ("left_sole_link", "left_gripper", "arm_right_tool_link", "gripper_left_base_link"):
            if f in poses:
                np.testing.assert_allclose(poses[f], full_poses[f], rtol=0, atol=1e-12)
        if small.mass > 0:
            np.testing.assert_allclose(small.com(q), pin.centerOfMass(pm_small, pd, qp), rtol=0, atol=1e-10)


def test_reduced_refuses_what_it_cannot_lock():
    model = dk.Model.from_urdf(pairs.urdf("talos"), floating_base="free")
    with pytest.raises(dk.UnknownNameError, match="unknown joint 'arm_left_1'; valid names: .*arm_left_1_joint"):
        model.reduced({"arm_left_1": 0.0})
    with pytest.raises(dk.ShapeError, match="takes 7"):
        model.reduced({"root_joint": 0.0})
