"""Inputs the property tests (test_api_hypothesis.py, at a few thousand examples) found, kept as
regression tests. Each holds the suite's rule: finite and right, or a DiffikError; never NaN, never a
silently wrong result."""

from __future__ import annotations

import numpy as np
import pytest

import diffik as dk

BIG = np.finfo(np.float64).max


def _exact_pinv(J: np.ndarray) -> np.ndarray:
    """numpy's pinv of J divided by a power of two (exact), scaled back: right at any magnitude."""
    s = float(np.ldexp(1.0, int(np.frexp(np.abs(J).max())[1]) - 1))
    return np.linalg.pinv(J / s) / s


def test_joint_torques_of_cancelling_huge_terms_is_not_nan():
    # J^T w = (-1e308)(1e308) + (-1e308)(-1e308): exactly 0, but inf - inf in a plain sum
    J = np.array([[-1e308], [-1e308]])
    try:
        tau = dk.statics.joint_torques(J, [1e308, -1e308])
    except dk.DiffikError:
        return
    assert not np.isnan(tau).any(), tau
    assert bool(np.isfinite(tau).all()), tau


def test_joint_torques_that_overflow_are_refused_or_finite():
    J = np.array([[1e308, 1e308]])
    try:
        tau = dk.statics.joint_torques(J, [10.0])
    except dk.DiffikError:
        return
    assert bool(np.isfinite(tau).all()), f"torques {tau} for a 1e309 product"


@pytest.mark.parametrize(
    "J", [np.array([[BIG, BIG]]), np.array([[BIG], [BIG]]), np.full((3, 3), 1e308) + np.diag([1e307, 0, -1e307])]
)
def test_pinv_of_the_largest_doubles_is_right_or_an_error(J):
    """Its entries (about 1/(sqrt(2) BIG) = 3e-309) are representable: all zeros is wrong."""
    try:
        P = dk.linalg.pinv(J)
    except dk.DiffikError:
        return
    assert bool(np.isfinite(P).all()), P
    exact = _exact_pinv(J)
    assert bool(np.any(P != 0)), f"pinv returned zeros; exact {exact.ravel()}"
    np.testing.assert_allclose(P, exact, rtol=1e-6, atol=4 * 5e-324)


@pytest.mark.parametrize("fn", ["singular_values", "velocity_ellipsoid"])
def test_singular_values_beyond_the_double_range_are_refused_or_finite(fn):
    """sqrt(2) BIG is not a double: a finite answer cannot be right, so the call must refuse it."""
    J = np.array([[BIG, BIG]])
    try:
        out = dk.linalg.singular_values(J) if fn == "singular_values" else dk.statics.velocity_ellipsoid(J).lengths
    except dk.DiffikError:
        return
    assert bool(np.isfinite(out).all()), f"{fn} returned {out}"
