"""Whole robots against Pinocchio: the same URDF loaded as a tree (fixed or free-flying base, mimic joints
following their master or standing alone) gives Pinocchio's joint order and q/v layout, every frame's
placement and its world, body and space Jacobians, and the same integrate/difference, to 1e-12.

q differs from Pinocchio's only where the docs say: a continuous joint is one angle here (cos, sin there).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CASES, SEED

import diffik as dk

pin = pytest.importorskip("pinocchio")

import _pin_pairs as pairs  # noqa: E402
from _pin_pairs import moving, to_pinocchio, urdf  # noqa: E402
from _robots import WHOLE  # noqa: E402

TOL = 1e-12
# Pinocchio 4 refuses Romeo with mimic=True ("The parent joint of the mimic joint is not in the kinematic tree").
CASES_OF = [(name, base, mimic) for name in WHOLE for base in (None, "free") for mimic in (False, True)]


def both(name: str, base: str | None, mimic: bool):
    return pairs.both(pin, name, base, mimic)


@pytest.mark.parametrize(("name", "base", "mimic"), CASES_OF)
def test_layout_is_pinocchios(name, base, mimic):
    model, pm = both(name, base, mimic)
    joints = moving(pm)
    # the same joints with values, in the same order, at the same velocity offsets
    own = [n for k, n in enumerate(model.joint_names) if n in {pm.names[i] for i in joints}]
    assert own == [pm.names[i] for i in joints]
    assert model.nv == pm.nv
    for i in joints:
        assert model.idx_v(pm.names[i]) == pm.joints[i].idx_v
    continuous = sum(1 for i in joints if pm.joints[i].nq == 2 and pm.joints[i].nv == 1)
    assert model.nq == pm.nq - continuous


@pytest.mark.parametrize(("name", "base", "mimic"), CASES_OF)
def test_every_frame_and_jacobian_equals_pinocchio(name, base, mimic):
    model, pm = both(name, base, mimic)
    pd = pm.createData()
    frames = [f for f in model.frame_names if pm.existFrame(f)]
    assert len(frames) >= len(model.frame_names) - 1  # all but diffik's world frame name, at most
    ids = [pm.getFrameId(f) for f in frames]
    refs = {"world": pin.LOCAL_WORLD_ALIGNED, "body": pin.LOCAL, "space": pin.WORLD}
    worst = 0.0
    for q in model.random_configurations(max(CASES // 5, 5), SEED):
        qp = to_pinocchio(model, pm, q)
        pin.framesForwardKinematics(pm, pd, qp)
        pin.computeJointJacobians(pm, pd, qp)
        every = model.fk_all(q)  # (n_frames, 4, 4) in frame_names order
        assert every.shape == (len(model.frame_names), 4, 4)
        poses = dict(zip(model.frame_names, every, strict=True))
        for f, fid in zip(frames, ids, strict=True):
            worst = max(worst, np.abs(poses[f] - pd.oMf[fid].homogeneous).max())
            for ref, pref in refs.items():
                jac = model.jacobian(q, frame=f, reference=ref)
                np.testing.assert_allclose(jac, pin.getFrameJacobian(pm, pd, fid, pref), rtol=0, atol=TOL, err_msg=f)
    assert worst < TOL


@pytest.mark.parametrize(("name", "base"), [(n, b) for n in ("talos", "solo12", "tiago") for b in (None, "free")])
def test_integrate_and_difference_equal_pinocchios(name, base):
    model, pm = both(name, base, True)
    rng = np.random.default_rng(SEED)
    for q0, q1 in zip(
        model.random_configurations(CASES, SEED), model.random_configurations(CASES, SEED + 1), strict=True
    ):
        v = rng.uniform(-1, 1, model.nv)
        got = to_pinocchio(model, pm, model.integrate(q0, v))
        want = pin.integrate(pm, to_pinocchio(model, pm, q0), v)
        if base == "free":  # a quaternion and its negative are one rotation
            if np.dot(got[3:7], want[3:7]) < 0:
                got[3:7] *= -1
        np.testing.assert_allclose(got, want, rtol=0, atol=TOL)
        d = model.difference(q0, q1)
        want_d = pin.difference(pm, to_pinocchio(model, pm, q0), to_pinocchio(model, pm, q1))
        np.testing.assert_allclose(d, want_d, rtol=0, atol=1e-10)


def test_a_chain_cut_from_the_tree_is_the_chain_loaded_with_base_and_tip():
    path = urdf("baxter")
    tree = dk.Model.from_urdf(path)
    chain = dk.Model.from_urdf(path, base="base", tip="left_hand_link")
    cut = tree.chain("base", "left_hand_link")
    assert cut.joint_names == chain.joint_names
    idx = tree.chain_joints("base", "left_hand_link")
    for q in tree.random_configurations(CASES, SEED):
        np.testing.assert_allclose(cut.fk(q[idx]), chain.fk(q[idx]), rtol=0, atol=1e-14)
        np.testing.assert_allclose(tree.fk(q, frame="left_hand_link"), chain.fk(q[idx]), rtol=0, atol=1e-14)


def test_a_tree_says_where_each_joint_is_and_refuses_what_it_cannot_take():
    path = urdf("talos")
    model = dk.Model.from_urdf(path, floating_base="free")
    assert model.joint_names[0] == "root_joint" and model.frame_names[0] == "universe"
    assert (model.nq, model.nv) == (39, 38)
    q = model.neutral()
    np.testing.assert_array_equal(q[3:7], [0, 0, 0, 1])
    q[6] = 3.0
    with pytest.raises(dk.InvalidParameterError, match="normalize"):
        model.fk(q, frame="left_sole_link")
    np.testing.assert_allclose(np.linalg.norm(model.normalize(q)[3:7]), 1.0)
    with pytest.raises(dk.InvalidParameterError, match="floating_base"):
        dk.Model.from_urdf(path, floating_base="wheels")
    with pytest.raises(dk.InvalidParameterError, match=r"one value.*targets=\{frame: pose\}, fixed="):
        dk.ik(model, np.eye(4))


def test_a_floating_base_takes_limits_and_is_drawn_within_them():
    model = dk.Model.from_urdf(urdf("solo12"), floating_base="free")
    assert np.isinf(model.lower[:3]).all()
    limited = model.with_joint_limits("root_joint", -0.5, 0.5)
    np.testing.assert_array_equal(limited.lower[:3], -0.5)
    qs = limited.random_configurations(500, SEED)
    assert limited.within_limits(qs).all() and np.abs(qs[:, :3]).max() > 0.4
    with pytest.raises(dk.InvalidParameterError, match="lower < upper"):
        model.with_joint_limits("root_joint", 1.0, -1.0)
