"""Every bad input gets a clear DiffikError, never a crash."""

from __future__ import annotations

import numpy as np
import pytest

import diffik as dk

TWO_ARMS = """
<robot name="two_arms">
  <link name="torso"/><link name="l1"/><link name="l2"/><link name="r1"/><link name="r2"/>
  <joint name="lj1" type="revolute"><parent link="torso"/><child link="l1"/>
    <origin xyz="0 0.2 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="lj2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="rj1" type="revolute"><parent link="torso"/><child link="r1"/>
    <origin xyz="0 -0.2 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="rj2" type="continuous"><parent link="r1"/><child link="r2"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/></joint>
</robot>
"""


@pytest.fixture
def panda():
    return dk.robots.panda()


def test_size_mismatch(panda):
    with pytest.raises(dk.ShapeError, match="expected 7 joint values, got 6"):
        panda.fk(np.zeros(6))
    with pytest.raises(dk.ShapeError, match=r"expected q of shape \(7,\) or \(N, 7\), got shape \(3, 6\)"):
        panda.jacobian(np.zeros((3, 6)))
    with pytest.raises(dk.ShapeError, match="got shape"):
        panda.fk(np.zeros((2, 3, 7)))
    assert issubclass(dk.ShapeError, ValueError)


def test_non_finite(panda):
    q = panda.neutral()
    q[2] = np.nan
    with pytest.raises(dk.NonFiniteError, match="panda_joint3.*must be finite, got NaN"):
        panda.fk(q)
    Q = panda.random_configurations(5)
    Q[4, 1] = np.inf
    with pytest.raises(dk.NonFiniteError, match=r"q\[4\] \(joint 'panda_joint2'\)"):
        panda.jacobian(Q)


def test_not_numbers(panda):
    with pytest.raises(dk.InvalidParameterError, match="q must be an array of real numbers, got text"):
        panda.fk(["a"] * 7)
    # numeric strings are text too: numpy would parse them, diffik does not guess
    with pytest.raises(dk.InvalidParameterError, match="got text; convert strings to numbers first"):
        panda.fk(["0.5"] * 7)
    with pytest.raises(dk.InvalidParameterError, match="got complex values"):
        panda.fk(np.zeros(7) + 0j)
    with pytest.raises(dk.InvalidParameterError, match="got values of dtype object"):
        panda.fk([None] * 7)


def test_unknown_frame_lists_names(panda):
    with pytest.raises(dk.UnknownNameError, match="unknown frame 'hand'; valid names: panda_link0") as e:
        panda.fk(panda.neutral(), frame="hand")
    assert "panda_hand" in e.value.available
    assert e.value.name == "hand"
    assert isinstance(e.value, LookupError)


def test_unknown_reference_and_robot(panda):
    with pytest.raises(dk.UnknownNameError, match="valid names: world, body, space, local, local_world_aligned"):
        panda.jacobian(panda.neutral(), reference="local_world")
    with pytest.raises(dk.UnknownNameError, match="valid names: planar2"):
        dk.robots.load("pr2")
    with pytest.raises(dk.UnknownNameError, match="valid names: zyz, rpy"):
        panda.analytical_jacobian(panda.neutral(), euler="xyz")


def test_a_tree_asks_for_a_frame_and_lists_its_ends():
    tree = dk.Model.from_urdf_string(TWO_ARMS)
    assert tree.joint_names == ["lj1", "lj2", "rj1", "rj2"] and not tree.is_chain
    with pytest.raises(dk.InvalidParameterError, match="several end frames and no tip.*l2, r2"):
        tree.fk(np.zeros(4))
    np.testing.assert_allclose(tree.fk(np.zeros(4), frame="l2")[:3, 3], [0.3, 0.2, 0])
    left = dk.Model.from_urdf_string(TWO_ARMS, tip="l2")
    right = dk.Model.from_urdf_string(TWO_ARMS, tip="r2")
    assert left.joint_names == ["lj1", "lj2"] and right.joint_names == ["rj1", "rj2"]
    assert right.joint_kinds == ["revolute", "continuous"]
    np.testing.assert_allclose(left.fk([0, 0])[:3, 3], [0.3, 0.2, 0])
    np.testing.assert_allclose(right.fk([np.pi / 2, 0])[:3, 3], [0, 0.1, 0], atol=1e-15)
    arm = dk.Model.from_urdf_string(TWO_ARMS, base="r1", tip="r2")
    assert arm.joint_names == ["rj2"]


def test_unknown_tip_and_base():
    with pytest.raises(dk.UnknownNameError, match="unknown tip link 'hand'; valid names: torso, l1"):
        dk.Model.from_urdf_string(TWO_ARMS, tip="hand")
    with pytest.raises(dk.UnknownNameError, match="unknown base link 'world'"):
        dk.Model.from_urdf_string(TWO_ARMS, base="world", tip="l2")
    with pytest.raises(dk.InvalidParameterError, match="'l2' is not below base 'r1'"):
        dk.Model.from_urdf_string(TWO_ARMS, base="r1", tip="l2")


def test_urdf_problems():
    with pytest.raises(dk.UrdfError, match=r"cannot parse the XML \(line 2, column \d+\)"):
        dk.Model.from_urdf_string("<robot name='x'>\n<link name='a'></robot>")
    with pytest.raises(dk.UrdfError, match="cannot read"):
        dk.Model.from_urdf("/nonexistent/robot.urdf")
    zero_axis = TWO_ARMS.replace('<axis xyz="0 1 0"/><limit', '<axis xyz="0 0 0"/><limit', 1)
    with pytest.raises(dk.UrdfError, match="lj2.*zero axis"):
        dk.Model.from_urdf_string(zero_axis, tip="l2")
    no_limits = TWO_ARMS.replace('<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>', "</joint>", 1)
    with pytest.raises(dk.UrdfError, match="lj1.*lower < upper"):
        dk.Model.from_urdf_string(no_limits, tip="l2")


def test_mimic_joint_follows_its_master_on_the_chain():
    mimic = TWO_ARMS.replace(
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>\n  <joint name="rj1"',
        '<limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="lj1"/></joint>\n  <joint name="rj1"',
    )
    follows = dk.Model.from_urdf_string(mimic, tip="l2")
    assert follows.nq == 1 and not follows.has_one_value_joints  # lj2 = lj1
    np.testing.assert_allclose(
        follows.fk([0.3]), dk.Model.from_urdf_string(mimic, tip="l2", mimic=False).fk([0.3, 0.3])
    )
    assert dk.Model.from_urdf_string(mimic, tip="r2").nq == 2  # off the chain it is not there


def test_bad_dh_and_builder():
    with pytest.raises(dk.ShapeError, match=r"shape \(n, 4\)"):
        dk.from_dh(np.zeros((2, 3)))
    with pytest.raises(dk.InvalidParameterError, match="lower = 1 > upper = -1"):
        dk.from_dh([[1, 0, 0, 0]], lower=[1], upper=[-1])
    with pytest.raises(dk.UnknownNameError, match="valid names: standard, modified"):
        dk.from_dh([[1, 0, 0, 0]], convention="craig2")
    b = dk.ModelBuilder("arm", "base")
    with pytest.raises(dk.UnknownNameError, match="unknown link 'nolink'; valid names: base"):
        b.joint("j1", "revolute", "nolink", "l1")
    with pytest.raises(dk.UnknownNameError, match="valid names: revolute, continuous, prismatic, helical"):
        b.joint("j1", "ball", "base", "l1")
    b.joint("j1", "revolute", "base", "l1", lower=-1, upper=1)
    with pytest.raises(dk.InvalidParameterError, match="used twice"):
        b.joint("j1", "revolute", "l1", "l2")
    with pytest.raises(dk.UnknownNameError, match="unknown tip 'l9'"):
        b.build("l9")
    with pytest.raises(dk.ShapeError, match=r"tool of shape \(4, 4\)"):
        b.build("l1").with_tool(np.eye(3))


def test_gimbal_lock_is_reported():
    wrist = dk.robots.spherical_wrist()
    # At q = 0 the tip frame equals the base frame: ZYZ theta = 0, gimbal lock.
    with pytest.raises(dk.SingularError, match="gimbal lock"):
        wrist.analytical_jacobian([0.0, 0.0, 0.0], euler="zyz")
    assert np.all(np.isfinite(wrist.analytical_jacobian([0.3, 0.8, -0.2], euler="zyz")))


def test_all_errors_are_diffik_errors():
    for cls in (dk.UrdfError, dk.UnknownNameError, dk.ShapeError, dk.NonFiniteError, dk.InvalidParameterError):
        assert issubclass(cls, dk.DiffikError)
