"""Inputs of the right size in the wrong form: complex, strings, extra dimensions, bad flags and options."""

from __future__ import annotations

import numpy as np
import pytest

import diffik as dk


@pytest.fixture(scope="module")
def panda() -> dk.Model:
    return dk.robots.panda()


@pytest.fixture(scope="module")
def q(panda) -> np.ndarray:
    return panda.random_configurations(1, seed=11)[0]


# ---------------------------------------------------------------------------
# Complex values and numeric strings are refused, not silently converted

NOT_REAL = (dk.InvalidParameterError, dk.ShapeError)


@pytest.mark.parametrize(
    "call",
    [
        lambda r, q: r.fk(q + 1j),
        lambda r, q: r.fk(np.tile(q + 0.5j, (3, 1))),
        lambda r, q: r.jacobian(q + 1j),
        lambda r, q: r.fk_jacobian(q + 1j),
        lambda r, q: r.within_limits(q + 1j),
        lambda r, q: r.fk(list(q[:6]) + [complex(0.1, 1)]),
        lambda r, q: dk.linalg.pinv(r.jacobian(q) + 1j),
        lambda r, q: dk.linalg.singular_values(r.jacobian(q) * (1 + 1j)),
        lambda r, q: dk.statics.joint_torques(r.jacobian(q), np.ones(6) + 1j),
        lambda r, q: dk.ik(r, r.fk(q) + 0j + 1j * np.eye(4)),
        lambda r, q: dk.analyze(r, q + 1j),
    ],
    ids=[
        "fk",
        "fk-batch",
        "jacobian",
        "fk_jacobian",
        "within_limits",
        "list",
        "pinv",
        "svd",
        "torques",
        "ik",
        "analyze",
    ],
)
def test_complex_input_is_refused(panda, q, call):
    with pytest.raises(NOT_REAL):
        call(panda, q)


@pytest.mark.parametrize(
    "call",
    [
        lambda r, q: r.fk([str(v) for v in q]),
        lambda r, q: r.fk(np.array([str(v) for v in q])),
        lambda r, q: r.jacobian(["0.5"] * 7),
        lambda r, q: r.within_limits(["0.5"] * 7),
        lambda r, q: dk.linalg.pinv([["1", "0"], ["0", "1"]]),
        lambda r, q: dk.analyze(r, ["0.5"] * 7),
        lambda r, q: dk.ik(r, r.fk(q).astype(str)),
    ],
    ids=["fk-list", "fk-str-array", "jacobian", "within_limits", "pinv", "analyze", "ik-target"],
)
def test_numeric_strings_are_refused(panda, q, call):
    with pytest.raises(dk.DiffikError):
        call(panda, q)


def test_bytes_objects_and_none_are_refused(panda, q):
    for bad in (b"\x00" * 56, object(), None, [None] * 7, {"q": 1}):
        with pytest.raises(dk.DiffikError):
            panda.fk(bad)


# ---------------------------------------------------------------------------
# The right number of elements in the wrong shape


@pytest.mark.parametrize(
    "call",
    [
        lambda r, q: r.fk_all(q.reshape(7, 1)),
        lambda r, q: r.fk_all(q.reshape(1, 7)),
        lambda r, q: r.position_jacobian(q.reshape(7, 1)),
        lambda r, q: r.position_jacobian(q.reshape(1, 1, 7)),
        lambda r, q: r.analytical_jacobian(q.reshape(7, 1)),
        lambda r, q: r.analytical_jacobian(q.reshape(1, 1, 7)),
        lambda r, q: dk.felt_singularity(r, q.reshape(7, 1), 1),
        lambda r, q: r.fk(q.reshape(7, 1)),
        lambda r, q: r.jacobian(q.reshape(1, 1, 7)),
        lambda r, q: dk.analyze(r, q.reshape(7, 1)),
    ],
    ids=[
        "fk_all-7x1",
        "fk_all-1x7",
        "position_jacobian-7x1",
        "position_jacobian-1x1x7",
        "analytical_jacobian-7x1",
        "analytical_jacobian-1x1x7",
        "felt_singularity-7x1",
        "fk-7x1",
        "jacobian-1x1x7",
        "analyze-7x1",
    ],
)
def test_q_of_the_wrong_shape_is_a_shape_error(panda, q, call):
    with pytest.raises(dk.ShapeError):
        call(panda, q)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"weights": np.ones((2, 3))},
        {"weights": np.ones((6, 1))},
        {"task": np.ones((2, 3))},
        {"task": np.ones((1, 6))},
        {"weights": np.ones(5)},
        {"task": [1, 1, 1]},
    ],
    ids=["weights-2x3", "weights-6x1", "task-2x3", "task-1x6", "weights-5", "task-3"],
)
def test_ik_weights_and_task_of_the_wrong_shape_are_shape_errors(panda, q, kwargs):
    with pytest.raises(dk.ShapeError):
        dk.ik(panda, panda.fk(q), **kwargs)


@pytest.mark.parametrize("flag", [np.nan, np.inf, -np.inf])
def test_non_finite_task_flags_are_refused(panda, q, flag):
    task = [1.0, 1.0, 1.0, flag, 1.0, 1.0]
    with pytest.raises(dk.DiffikError):
        dk.analyze(panda, q, task=task)
    with pytest.raises(dk.DiffikError):
        dk.analyze(panda, np.tile(q, (2, 1)), task=task)
    with pytest.raises(dk.DiffikError):
        dk.find_singularities(panda, task=task, starts=2)
    with pytest.raises(dk.DiffikError):
        dk.ik(panda, panda.fk(q), task=task)


def test_non_finite_ik_weights_are_refused(panda, q):
    for w in (np.nan, np.inf, -1.0):
        with pytest.raises(dk.DiffikError):
            dk.ik(panda, panda.fk(q), weights=[1, 1, 1, 1, 1, w])


# ---------------------------------------------------------------------------
# ModelBuilder arguments


def _joint(**kw) -> dk.Model:
    args = {"lower": -1.0, "upper": 1.0, **kw}
    return dk.ModelBuilder("b").joint("j", "revolute", "base", "l1", **args).build("l1")


@pytest.mark.parametrize(
    "kw",
    [
        {"velocity": np.nan},
        {"velocity": -1.0},
        {"effort": -1.0},
        {"effort": np.nan},
        {"lower": 1.0, "upper": 1.0},
        {"lower": 1.0, "upper": -1.0},
        {"lower": np.nan},
        {"upper": np.nan},
    ],
    ids=[
        "velocity-nan",
        "velocity-neg",
        "effort-neg",
        "effort-nan",
        "lower-eq-upper",
        "lower-gt-upper",
        "lower-nan",
        "upper-nan",
    ],
)
def test_builder_joint_bad_limits_are_invalid_parameters(kw):
    with pytest.raises(dk.InvalidParameterError):
        _joint(**kw)


@pytest.mark.parametrize("axis", [[0, 0, 1], np.array([0.0, 0.0, 1.0]), (0, 0, 1), np.array([0, 0, 1], dtype=np.int32)])
def test_builder_axis_as_list_tuple_or_array(axis):
    m = _joint(axis=axis)
    np.testing.assert_allclose(m.jacobian([0.2])[3:, 0], [0, 0, 1], atol=1e-15)


@pytest.mark.parametrize("axis", [[0, 1], [0, 0, 1, 0], np.zeros((3, 1)), "z"])
def test_builder_axis_of_the_wrong_form_is_an_error(axis):
    with pytest.raises(dk.DiffikError):
        _joint(axis=axis)


# ---------------------------------------------------------------------------
# Results do not alias internal state


def test_ik_result_q_is_not_a_shared_cache(panda, q):
    for target in (panda.fk(q), panda.fk(np.tile(q, (3, 1)))):
        res = dk.ik(panda, target, seed=0)
        first = res.q
        kept = first.copy()
        if first.flags.writeable:
            first[...] = 123.0
            np.testing.assert_array_equal(res.q, kept)
        else:
            with pytest.raises(ValueError):
                first[...] = 123.0
            np.testing.assert_array_equal(res.q, kept)


def test_model_arrays_are_not_shared_caches(panda):
    for name in ("lower", "upper", "velocity_limit", "effort_limit"):
        a = getattr(panda, name)
        kept = a.copy()
        if a.flags.writeable:
            a[...] = 0.0
        np.testing.assert_array_equal(getattr(panda, name), kept)
