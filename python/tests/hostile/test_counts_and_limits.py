"""Huge counts, huge limits and the shapes `within_limits` takes."""

from __future__ import annotations

import numpy as np
import pytest

import diffik as dk

from .conftest import assert_raised, run_child

# ---------------------------------------------------------------------------
# 4. Counts far beyond memory: MemoryError or InvalidParameterError, never an abort or a panic


@pytest.mark.parametrize(
    "call",
    [
        "robot.random_configurations(10**9)",
        "robot.random_configurations(2**61)",
        "robot.random_configurations(2**64 - 1)",
        "dk.find_singularities(robot, starts=10**12)",
        "dk.find_singularities(robot, starts=2**62)",
    ],
)
def test_huge_counts_are_refused(call):
    out = run_child(f"robot = dk.robots.panda()\nreport(lambda: {call})", timeout=20, memory=2 << 30).single()
    assert_raised(out, "MemoryError", "InvalidParameterError")


@pytest.mark.parametrize(
    "call",
    [
        "robot.random_configurations(-1)",
        "robot.random_configurations(2**64)",
        "robot.random_configurations(1.5)",
        "dk.find_singularities(robot, starts=-1)",
        "dk.find_singularities(robot, starts=2**64)",
    ],
)
def test_counts_that_are_no_count_are_refused_without_a_crash(call):
    """Not pinned by a class: a negative, a float or a count past u64 ends in an exception, not a crash."""
    out = run_child(f"robot = dk.robots.panda()\nreport(lambda: {call})", timeout=20).single()
    assert out["outcome"] == "raised", out
    assert out["type"] != "PanicException", out["message"]


# ---------------------------------------------------------------------------
# 6. Limits at the edge of the double range


def _builder_joint(kind: str, lower: float, upper: float) -> dk.Model:
    return dk.ModelBuilder("wide").joint("j", kind, "base", "l1", lower=lower, upper=upper).build("l1")


def _urdf_joint(kind: str, lower: str, upper: str) -> dk.Model:
    return dk.Model.from_urdf_string(
        f'<robot name="wide"><link name="a"/><link name="b"/><joint name="j" type="{kind}">'
        f'<parent link="a"/><child link="b"/><axis xyz="0 0 1"/>'
        f'<limit lower="{lower}" upper="{upper}" effort="1" velocity="1"/></joint></robot>'
    )


@pytest.mark.parametrize("kind", ["revolute", "prismatic"])
@pytest.mark.parametrize(
    "lower, upper", [(-1e308, 1e308), (-1.7976931348623157e308, 1.7976931348623157e308), (-1e308, 0.0), (1e307, 1e308)]
)
def test_random_configurations_with_huge_limits_are_finite_and_inside(kind, lower, upper):
    for robot in (_builder_joint(kind, lower, upper), _urdf_joint(kind, repr(lower), repr(upper))):
        Q = robot.random_configurations(2000, seed=4)
        assert Q.shape == (2000, 1)
        bad = Q[~np.isfinite(Q)]
        assert bad.size == 0, f"{kind} [{lower}, {upper}]: {bad.size} non-finite values, e.g. {bad[:3]}"
        assert bool((Q >= lower).all() and (Q <= upper).all()), f"{kind} [{lower}, {upper}]: outside the limits"
        assert robot.within_limits(Q[0]) is True
        assert bool(np.isfinite(robot.neutral()).all())


# ---------------------------------------------------------------------------
# 7. within_limits: (n,) -> bool, (N, n) -> bool array (N,); anything else is an error


@pytest.fixture
def panda():
    return dk.robots.panda()


def test_within_limits_single_and_batch(panda):
    Q = panda.random_configurations(50, seed=2)
    Q[::3, 1] = 5.0  # panda_joint2 is limited to +-1.7628
    Q[1, 6] = -10.0
    single = [panda.within_limits(q) for q in Q]
    assert all(type(s) is bool for s in single)
    assert single.count(False) == 18
    batch = panda.within_limits(Q)
    assert isinstance(batch, np.ndarray), f"a batch gave {batch!r}, not a bool array"
    assert batch.dtype == np.bool_ and batch.shape == (50,), (batch.dtype, batch.shape)
    np.testing.assert_array_equal(batch, single)
    assert panda.within_limits(np.zeros((0, 7))).shape == (0,)


@pytest.mark.parametrize(
    "q",
    [
        np.zeros(6),
        np.zeros(8),
        np.zeros((3, 6)),
        0.5,
        np.float64(0.5),
        np.array([]),
        np.zeros((1, 1, 7)),
        np.zeros((7, 1)),
    ],
    ids=["6", "8", "3x6", "scalar", "np-scalar", "empty", "1x1x7", "7x1"],
)
def test_within_limits_wrong_shapes_are_shape_errors(panda, q):
    with pytest.raises(dk.ShapeError):
        panda.within_limits(q)


def test_within_limits_none_is_an_error(panda):
    with pytest.raises((dk.ShapeError, dk.InvalidParameterError)):
        panda.within_limits(None)


def test_within_limits_nan_is_not_within(panda):
    q = panda.neutral()
    q[3] = np.nan
    # NaN is outside every interval; the call may also refuse it as non-finite
    try:
        assert panda.within_limits(q) is False
    except dk.NonFiniteError:
        pass
