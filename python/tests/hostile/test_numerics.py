"""Extreme magnitudes: huge axes, subnormal matrices. Results are finite and right, or an error."""

from __future__ import annotations

import numpy as np
import pytest

import diffik as dk

from .conftest import run_child

SUBNORMAL_SPACING = 5e-324  # the gap between adjacent subnormal doubles (2**-1074)

# ---------------------------------------------------------------------------
# 5. A huge axis is a direction


def _one_joint(axis) -> dk.Model:
    return dk.ModelBuilder("axis").joint("j", "revolute", "base", "l1", axis=axis, lower=-1, upper=1).build("l1")


@pytest.mark.parametrize(
    "huge, unit",
    [
        ((1e300, 1e300, 0.0), (1.0, 1.0, 0.0)),
        ((1.7e308, 1.7e308, 1.7e308), (1.0, 1.0, 1.0)),
        ((0.0, -1e308, 1e308), (0.0, -1.0, 1.0)),
    ],
)
def test_builder_axis_of_any_magnitude_is_its_direction(huge, unit):
    q = [0.3]
    w = _one_joint(huge).jacobian(q)[3:, 0]
    ref = _one_joint(unit).jacobian(q)[3:, 0]
    np.testing.assert_allclose(w, np.array(unit) / np.linalg.norm(unit), atol=1e-15)
    np.testing.assert_allclose(w, ref, atol=1e-15)
    np.testing.assert_allclose(_one_joint(huge).fk(q), _one_joint(unit).fk(q), atol=1e-15)


@pytest.mark.parametrize("axis", [(0.0, 0.0, 0.0), (5e-324, 0.0, 0.0), (np.nan, 0, 1), (np.inf, 0, 0)])
def test_builder_axis_without_a_direction_is_an_error(axis):
    with pytest.raises(dk.DiffikError):
        _one_joint(axis)


# ---------------------------------------------------------------------------
# 8. Subnormal matrices
#
# Bound: rtol = 1e-6 plus atol = 4 subnormal spacings (2e-323). A subnormal x carries only
# log10(x / 5e-324) significant digits (about 13 for 1e-310, none for 5e-324), so a relative bound alone
# cannot hold for the smallest values; 1e-6 is far above the rounding of a backward-stable SVD
# (about 1e-16 sigma_max absolute) and far below any real error (a lost scale, a zero, a NaN).
RTOL, ATOL = 1e-6, 4 * SUBNORMAL_SPACING


@pytest.fixture(scope="module")
def J() -> np.ndarray:
    robot = dk.robots.panda()
    return robot.jacobian(robot.random_configurations(1, seed=3)[0])  # sigma_max / sigma_min about 150


@pytest.mark.parametrize("scale", [1e-310, 1e-315, 1e-320, 1e-300, 1e300])
def test_singular_values_of_scaled_jacobians_match_numpy(J, scale):
    A = J * scale
    ours = dk.linalg.singular_values(A)
    ref = np.linalg.svd(A, compute_uv=False)
    assert bool(np.isfinite(ours).all()), ours
    np.testing.assert_allclose(ours, ref, rtol=RTOL, atol=ATOL)


def test_singular_values_of_the_smallest_subnormal_match_numpy():
    A = np.full((6, 7), 5e-324)
    ours = dk.linalg.singular_values(A)
    ref = np.linalg.svd(A, compute_uv=False)  # [sqrt(42) * 5e-324 rounded, 0, ...]
    assert bool(np.isfinite(ours).all()), ours
    np.testing.assert_allclose(ours, ref, rtol=RTOL, atol=ATOL)
    assert ours[0] > 0


@pytest.mark.parametrize("scale", [1e-310, 1e-320])
def test_velocity_ellipsoid_of_a_subnormal_jacobian(J, scale):
    A = J * scale
    e = dk.statics.velocity_ellipsoid(A)
    assert bool(np.isfinite(e.axes).all() and np.isfinite(e.lengths).all()), e
    np.testing.assert_allclose(e.lengths, np.linalg.svd(A, compute_uv=False), rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(np.abs(np.linalg.norm(e.axes, axis=0)), 1.0, atol=1e-9)


def test_pinv_of_a_tiny_normal_jacobian_matches_numpy(J):
    A = J * 1e-300
    ours = dk.linalg.pinv(A)
    ref = np.linalg.pinv(A)
    assert bool(np.isfinite(ours).all())
    np.testing.assert_allclose(ours, ref, rtol=1e-6, atol=1e-9 * np.abs(ref).max())


@pytest.mark.parametrize("scale", [1e-310, 1e-320])
def test_pinv_of_a_subnormal_jacobian_is_right_or_an_error(J, scale):
    """Its true entries (up to 1/sigma_min, about 1e312 here) overflow: numpy gives NaN. diffik either
    raises a DiffikError or returns finite values, not all zero, equal to the exact result where that
    is finite (the exact result: numpy on the input scaled by 2**1000, which is exact, then scaled back)."""
    A = J * scale
    try:
        ours = dk.linalg.pinv(A)
    except dk.DiffikError:
        return
    assert bool(np.isfinite(ours).all()), "pinv returned inf or NaN"
    assert bool(np.any(ours != 0)), "pinv of a full-rank matrix returned all zeros"
    with np.errstate(over="ignore", invalid="ignore"):
        exact = np.linalg.pinv(A * 2.0**1000) * 2.0**1000
        numpy_direct = np.linalg.pinv(A)
    for ref in (exact, numpy_direct):
        where = np.isfinite(ref)
        if where.any():
            atol = 1e-9 * np.abs(ref[where]).max()
            np.testing.assert_allclose(ours[where], ref[where], rtol=1e-6, atol=atol)


@pytest.mark.parametrize(
    "fn",
    [
        "dk.linalg.pinv(A)",
        "dk.linalg.singular_values(A)",
        "dk.linalg.dls(A, 0.05)",
        "dk.linalg.nullspace_projector(A)",
        "dk.linalg.solve_pinv(A, np.ones(6))",
        "dk.linalg.sdls(A, np.ones(6))",
        "dk.linalg.weighted_pinv(A, np.ones(7), np.ones(6))",
        "dk.statics.force_ellipsoid(A).lengths",
        "dk.statics.tip_wrench(A, np.ones(7)).wrench",
    ],
)
@pytest.mark.parametrize("scale", ["1e-310", "1e300", "0.0"])
def test_linalg_on_extreme_scales_is_finite_or_an_error(fn, scale):
    """Never NaN; inf only where the function documents it (a force ellipsoid's lost directions)."""
    code = f"""
    robot = dk.robots.panda()
    A = robot.jacobian(robot.random_configurations(1, seed=3)[0]) * {scale}
    report(lambda: {fn})
    """
    out = run_child(code, timeout=20).single()
    if out["outcome"] == "raised":
        assert out["diffik"] or out["memory"], f"{out['type']}: {out['message'][:300]}"
        return
    value = out["value"]
    assert not value.get("nan", False), f"{fn} at scale {scale} returned NaN: {value}"
    if "force_ellipsoid" not in fn:  # its lengths 1/sigma are inf along lost directions, by design
        assert value.get("finite", True), f"{fn} at scale {scale} returned non-finite values: {value}"
