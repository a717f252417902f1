"""Joint values are accepted as numpy functions accept them."""

from __future__ import annotations

import numpy as np
import pytest

import diffik as dk


@pytest.fixture
def panda():
    return dk.robots.panda()


def test_list_int_and_float32_inputs(panda):
    q = np.array([0.1, -0.2, 0.3, -1.5, 0.2, 1.0, 0.5])
    expected = panda.fk(q)
    np.testing.assert_allclose(panda.fk(q.tolist()), expected, atol=1e-15)
    q32 = q.astype(np.float32)
    np.testing.assert_allclose(panda.fk(q32), panda.fk(q32.astype(np.float64)), atol=1e-15)
    qi = np.array([0, 0, 0, -1, 0, 1, 0])
    np.testing.assert_allclose(panda.fk(qi), panda.fk(qi.astype(float)), atol=1e-15)
    assert panda.fk(tuple(q)).shape == (4, 4)


def test_non_contiguous_and_read_only_views(panda):
    Q = panda.random_configurations(20, seed=3)
    wide = np.zeros((20, 14))
    wide[:, ::2] = Q
    view = wide[:, ::2]
    assert not view.flags["C_CONTIGUOUS"]
    np.testing.assert_allclose(panda.fk(view), panda.fk(Q), atol=1e-15)
    np.testing.assert_allclose(panda.jacobian(view[3]), panda.jacobian(Q[3]), atol=1e-15)
    ro = Q.copy()
    ro.setflags(write=False)
    np.testing.assert_allclose(panda.fk(ro), panda.fk(Q), atol=1e-15)
    fortran = np.asfortranarray(Q)
    np.testing.assert_allclose(panda.jacobian(fortran), panda.jacobian(Q), atol=1e-15)


def test_empty_batch(panda):
    empty = np.zeros((0, 7))
    assert panda.fk(empty).shape == (0, 4, 4)
    assert panda.jacobian(empty).shape == (0, 6, 7)
    T, J = panda.fk_jacobian(empty)
    assert T.shape == (0, 4, 4) and J.shape == (0, 6, 7)


def test_batch_equals_single_calls(panda):
    Q = panda.random_configurations(400, seed=5)
    T = panda.fk(Q, frame="panda_hand_tcp")
    J = panda.jacobian(Q, reference="body")
    for i in (0, 1, 255, 256, 399):
        np.testing.assert_array_equal(T[i], panda.fk(Q[i], frame="panda_hand_tcp"))
        np.testing.assert_array_equal(J[i], panda.jacobian(Q[i], reference="body"))


def test_outputs_are_fresh_arrays(panda):
    q = panda.neutral()
    a = panda.fk(q)
    a[:] = 0
    assert panda.fk(q)[3, 3] == 1.0


def test_random_configurations_within_limits_and_seeded(panda):
    Q = panda.random_configurations(1000, seed=7)
    assert Q.shape == (1000, 7)
    assert np.all(Q >= panda.lower) and np.all(Q <= panda.upper)
    np.testing.assert_array_equal(Q, panda.random_configurations(1000, seed=7))
    assert not np.array_equal(Q, panda.random_configurations(1000, seed=8))
    assert all(panda.within_limits(q) for q in Q[:10])


def test_continuous_joints_drawn_in_pi_range():
    r = dk.robots.planar2()
    assert np.all(np.isinf(r.lower)) and np.all(np.isinf(r.upper))
    Q = r.random_configurations(2000, seed=1)
    assert Q.min() >= -np.pi and Q.max() <= np.pi
    assert Q.min() < -3.0 and Q.max() > 3.0


def test_neutral_inside_limits():
    for name in dk.robots.names():
        r = dk.robots.load(name)
        assert r.within_limits(r.neutral()), name


def test_threads_share_one_model(panda):
    from concurrent.futures import ThreadPoolExecutor

    Q = panda.random_configurations(64, seed=11)
    expected = [panda.fk(q) for q in Q]
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(panda.fk, Q))
    for a, b in zip(expected, got, strict=True):
        np.testing.assert_array_equal(a, b)
