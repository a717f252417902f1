"""dk.linalg: the Moore-Penrose conditions and the optimality properties of the lecture notes, on random
matrices of every shape and rank (DIFFIK_TEST_CASES cases, fixed seeds), the DLS bound near the planar
2-link singularity, batches against single calls, input conversion and errors."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CASES, SEED

import diffik as dk
from diffik import linalg as la


def random_matrix(rng: np.random.Generator, m: int, n: int, rank: int) -> np.ndarray:
    """An (m, n) matrix of exactly `rank`, singular values in [0.2, 5]."""
    if rank == 0:
        return np.zeros((m, n))
    u, _ = np.linalg.qr(rng.normal(size=(m, rank)))
    v, _ = np.linalg.qr(rng.normal(size=(n, rank)))
    s = rng.uniform(0.2, 5.0, size=rank)
    return (u * s) @ v.T


def cases(seed_offset: int = 0):
    """(J, m, n, rank) for CASES random shapes 1..8 x 1..8 and ranks 0..min(m, n)."""
    rng = np.random.default_rng(SEED + seed_offset)
    out = []
    for _ in range(CASES):
        m, n = int(rng.integers(1, 9)), int(rng.integers(1, 9))
        rank = int(rng.integers(0, min(m, n) + 1))
        out.append((random_matrix(rng, m, n, rank), m, n, rank))
    return out


def full_rank_cases(seed_offset: int):
    return [(j, m, n) for j, m, n, r in cases(seed_offset) if r == min(m, n) and r > 0]


TOL = 1e-10


# --- the pseudo-inverse ----------------------------------------------------------------------------------


@pytest.mark.parametrize("case", range(CASES))
def test_moore_penrose_conditions(case):
    J, m, n, rank = cases()[case]
    P = la.pinv(J)
    assert P.shape == (n, m)
    assert np.allclose(J @ P @ J, J, atol=TOL)  # 1. J J+ J = J
    assert np.allclose(P @ J @ P, P, atol=TOL)  # 2. J+ J J+ = J+
    assert np.allclose((J @ P).T, J @ P, atol=TOL)  # 3. (J J+)^T = J J+
    assert np.allclose((P @ J).T, P @ J, atol=TOL)  # 4. (J+ J)^T = J+ J
    assert np.allclose(la.pinv(P), J, atol=TOL)  # (J+)+ = J
    assert np.allclose(P, np.linalg.pinv(J), atol=TOL)
    assert np.linalg.matrix_rank(P, tol=1e-8) == rank


def test_singular_values_match_numpy():
    for J, m, n, rank in cases(1):
        s = la.singular_values(J)
        assert s.shape == (min(m, n),)
        assert np.all(np.diff(s) <= 1e-12)
        assert np.allclose(s, np.linalg.svd(J, compute_uv=False), atol=1e-12)
        assert np.sum(s > 1e-10) == rank


def test_minimum_norm_and_null_space():
    rng = np.random.default_rng(SEED + 2)
    for _ in range(CASES):
        m = int(rng.integers(1, 6))
        n = m + int(rng.integers(1, 4))
        J = random_matrix(rng, m, n, m)
        x = rng.normal(size=m)
        q = la.pinv(J) @ x
        assert np.allclose(J @ q, x, atol=TOL)
        N = la.nullspace_projector(J)
        assert np.allclose(N, N.T, atol=TOL) and np.allclose(N @ N, N, atol=TOL)
        assert np.allclose(J @ N, 0.0, atol=TOL)
        assert np.isclose(np.trace(N), n - m)
        for _ in range(5):
            other = q + N @ rng.normal(size=n)  # every other exact solution
            assert np.allclose(J @ other, x, atol=TOL)
            assert np.linalg.norm(other) > np.linalg.norm(q)
        # the secondary velocity leaves the task unchanged
        z = rng.normal(size=n)
        qn = la.solve_with_nullspace(J, x, z)
        assert np.allclose(J @ qn, x, atol=TOL)
        assert np.allclose(qn, q + N @ z, atol=TOL)
        assert q @ (N @ z) == pytest.approx(0.0, abs=1e-10)  # minimum-norm part is orthogonal to N(J)


def test_least_squares_when_over_constrained():
    rng = np.random.default_rng(SEED + 3)
    for _ in range(CASES):
        n = int(rng.integers(1, 5))
        m = n + int(rng.integers(1, 4))
        rank = int(rng.integers(1, n + 1))
        J = random_matrix(rng, m, n, rank)
        x = rng.normal(size=m)
        q = la.pinv(J) @ x
        assert np.allclose(J.T @ (J @ q - x), 0.0, atol=1e-9)  # normal equations: a least-squares solution
        ref = np.linalg.lstsq(J, x, rcond=None)[0]  # the minimum-norm least-squares solution
        assert np.allclose(q, ref, atol=1e-9)
        for _ in range(3):
            assert np.linalg.norm(J @ (q + 0.1 * rng.normal(size=n)) - x) >= np.linalg.norm(J @ q - x) - 1e-12


def test_closed_forms_equal_the_svd_at_full_rank():
    for J, m, n in full_rank_cases(4):
        P = la.pinv(J)
        if m <= n:
            R = la.right_inverse(J)
            assert np.allclose(R, P, atol=1e-9)
            assert np.allclose(R, J.T @ np.linalg.inv(J @ J.T), atol=1e-9)
        if m >= n:
            L = la.left_inverse(J)
            assert np.allclose(L, P, atol=1e-9)
            assert np.allclose(L, np.linalg.inv(J.T @ J) @ J.T, atol=1e-9)
        if m == n:
            inv = la.inverse(J)
            assert np.allclose(inv, P, atol=1e-9)
            assert np.allclose(inv @ J, np.eye(n), atol=1e-9)


def test_closed_forms_refuse_rank_deficient_and_wrong_shapes():
    rng = np.random.default_rng(SEED + 5)
    for fn, shape in [(la.right_inverse, (3, 5)), (la.left_inverse, (5, 3)), (la.inverse, (4, 4))]:
        J = random_matrix(rng, *shape, rank=2)
        with pytest.raises(dk.SingularError, match=r"use pinv, or dls"):
            fn(J)
    with pytest.raises(dk.InvalidParameterError, match="use left_inverse for a tall J"):
        la.right_inverse(np.ones((3, 2)))
    with pytest.raises(dk.InvalidParameterError, match="use right_inverse for a wide J"):
        la.left_inverse(np.ones((2, 3)))
    with pytest.raises(dk.InvalidParameterError, match="needs a square J, got 2 x 3"):
        la.inverse(np.ones((2, 3)))


def test_rcond_cuts_small_singular_values():
    J = np.diag([1.0, 1e-6])
    assert np.allclose(la.pinv(J), np.diag([1.0, 1e6]))
    assert np.allclose(la.pinv(J, rcond=1e-3), np.diag([1.0, 0.0]))
    assert np.allclose(la.pinv(np.zeros((2, 3))), np.zeros((3, 2)))


# --- damped least squares --------------------------------------------------------------------------------


def test_dls_is_the_notes_formula_with_gamma_lambda_squared():
    for J, m, n, _ in cases(6):
        lam = 0.3
        D = la.dls(J, lam)
        ref = J.T @ np.linalg.inv(J @ J.T + lam**2 * np.eye(m))
        assert D.shape == (n, m)
        assert np.allclose(D, ref, atol=1e-10)
        assert np.allclose(D, np.linalg.inv(J.T @ J + lam**2 * np.eye(n)) @ J.T, atol=1e-10)
    J = random_matrix(np.random.default_rng(0), 3, 5, 3)
    assert np.allclose(la.dls(J, 0.0), la.pinv(J), atol=1e-10)  # no damping at full rank: the pseudo-inverse


def planar2_position_jacobian(theta2: float, theta1: float = 0.4) -> np.ndarray:
    robot = dk.robots.planar2()
    return robot.jacobian([theta1, theta2])[:2]  # rows x, y


@pytest.mark.parametrize("theta2", [0.0, 1e-8, 1e-4, 1e-2, 0.1])
@pytest.mark.parametrize("lam", [1e-3, 1e-2, 0.1])
def test_dls_bound_at_and_near_the_planar2_singularity(theta2, lam):
    J = planar2_position_jacobian(theta2)
    D = la.dls(J, lam)
    rng = np.random.default_rng(SEED + 7)
    for x in rng.normal(size=(CASES, 2)):
        assert np.linalg.norm(D @ x) <= np.linalg.norm(x) / (2 * lam) * (1 + 1e-12)
    # the bound is the largest gain sigma / (sigma^2 + lambda^2) over all sigma, reached at sigma = lambda
    assert np.linalg.norm(D, 2) <= 1 / (2 * lam) * (1 + 1e-12)
    # the direction along the arm (lost at theta2 = 0) gets the gain sigma_min / (sigma_min^2 + lambda^2)
    # instead of 1 / sigma_min: zero at the singularity itself
    along = np.array([np.cos(0.4), np.sin(0.4)])
    smin = la.singular_values(J)[-1]
    assert np.linalg.norm(D @ along) <= smin / (smin**2 + lam**2) * 1.01 + 1e-14 / lam**2  # Cholesky rounding


def test_pinv_blows_up_where_dls_stays_bounded():
    x = np.array([0.0, 0.1])
    rates_pinv = [np.linalg.norm(la.pinv(planar2_position_jacobian(t)) @ x) for t in (1e-1, 1e-2, 1e-3)]
    rates_dls = [np.linalg.norm(la.dls(planar2_position_jacobian(t), 0.05) @ x) for t in (1e-1, 1e-2, 1e-3)]
    assert rates_pinv[2] > 50 * rates_pinv[0]
    assert max(rates_dls) <= 0.1 / (2 * 0.05)


def test_dls_adaptive_damps_only_near_the_singularity():
    lam_max, eps = 0.1, 0.2
    far = planar2_position_jacobian(1.0)
    inv, lam = la.dls_adaptive(far, eps, lam_max, return_damping=True)
    assert lam == 0.0 and np.allclose(inv, la.pinv(far))
    assert np.allclose(la.dls_adaptive(far, eps, lam_max), inv)
    for t in (0.0, 1e-3, 0.05):
        J = planar2_position_jacobian(t)
        smin = la.singular_values(J)[-1]
        assert smin < eps
        inv, lam = la.dls_adaptive(J, eps, lam_max, return_damping=True)
        assert lam == pytest.approx(np.sqrt(1 - (smin / eps) ** 2) * lam_max, rel=1e-12)
        assert np.allclose(inv, la.dls(J, lam), atol=1e-10)
        assert np.linalg.norm(inv, 2) <= 1 / (2 * lam) + 1e-9
    _, lams = la.dls_adaptive(np.stack([far, planar2_position_jacobian(0.0)]), eps, lam_max, return_damping=True)
    assert lams.shape == (2,) and lams[0] == 0.0 and lams[1] == pytest.approx(lam_max)


def test_sdls_bounds_every_joint_step_and_is_pinv_when_safe():
    rng = np.random.default_rng(SEED + 8)
    gamma = np.pi / 4
    for J, m, n, _rank in cases(9):
        x = rng.normal(size=m) * 10
        q = la.sdls(J, x, gamma)
        assert q.shape == (n,)
        assert np.max(np.abs(q), initial=0.0) <= gamma * (1 + 1e-12)
    J = planar2_position_jacobian(1.5)
    x = np.array([1e-3, -2e-3])
    assert np.allclose(la.sdls(J, x), la.pinv(J) @ x, atol=1e-12)
    near = la.sdls(planar2_position_jacobian(1e-6), np.array([0.0, 0.1]))
    assert np.max(np.abs(near)) <= gamma * (1 + 1e-12)


def test_weighted_pinv():
    rng = np.random.default_rng(SEED + 10)
    for J, m, n in full_rank_cases(11):
        assert np.allclose(la.weighted_pinv(J), la.pinv(J), atol=1e-10)
        wq = rng.uniform(0.1, 10, size=n)
        if m <= n:
            W = np.linalg.inv(np.diag(wq))
            ref = W @ J.T @ np.linalg.inv(J @ W @ J.T)
            P = la.weighted_pinv(J, joint_weights=wq)
            assert np.allclose(P, ref, atol=1e-8)
            x = rng.normal(size=m)
            q = P @ x
            # among exact solutions, the weighted norm is smallest
            N = la.nullspace_projector(J)
            for _ in range(3):
                other = q + N @ rng.normal(size=n)
                assert other @ (wq * other) >= q @ (wq * q) - 1e-9
    # a zero task weight ignores its row
    J = np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 3.0]])
    P = la.weighted_pinv(J, task_weights=[1.0, 0.0, 1.0])
    assert np.allclose(P, la.pinv(J[[0, 2]]) @ np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), atol=1e-12)
    with pytest.raises(dk.InvalidParameterError, match="joint weights must be > 0"):
        la.weighted_pinv(J, joint_weights=[1.0, 0.0])
    with pytest.raises(dk.InvalidParameterError, match="task weights must be >= 0"):
        la.weighted_pinv(J, task_weights=[1.0, -1.0, 1.0])
    with pytest.raises(dk.ShapeError, match=r"expected joint_weights of shape \(2,\)"):
        la.weighted_pinv(J, joint_weights=[1.0, 1.0, 1.0])


# --- batches and inputs ----------------------------------------------------------------------------------

BATCH_FUNCTIONS = {
    "pinv": lambda J: la.pinv(J),
    "singular_values": la.singular_values,
    "dls": lambda J: la.dls(J, 0.05),
    "dls_adaptive": lambda J: la.dls_adaptive(J, 0.5, 0.1),
    "right_inverse": la.right_inverse,
    "nullspace_projector": la.nullspace_projector,
    "weighted_pinv": lambda J: la.weighted_pinv(J, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0], np.linspace(1, 2, 6)),
}


@pytest.mark.parametrize("count", [3, 200])  # below and above the parallel threshold
@pytest.mark.parametrize("name", sorted(BATCH_FUNCTIONS))
def test_batch_equals_single_calls(name, count):
    fn = BATCH_FUNCTIONS[name]
    rng = np.random.default_rng(SEED + 12)
    Js = rng.normal(size=(count, 6, 7))
    out = fn(Js)
    assert out.shape[0] == count
    for i in (0, count // 2, count - 1):
        assert np.array_equal(out[i], fn(Js[i]))


def test_batched_solves_and_shared_vectors():
    rng = np.random.default_rng(SEED + 13)
    Js = rng.normal(size=(150, 6, 7))
    xs = rng.normal(size=(150, 6))
    zs = rng.normal(size=(150, 7))
    q = la.solve_with_nullspace(Js, xs, zs)
    s = la.sdls(Js, xs)
    assert q.shape == s.shape == (150, 7)
    for i in (0, 77, 149):
        assert np.array_equal(q[i], la.solve_with_nullspace(Js[i], xs[i], zs[i]))
        assert np.array_equal(s[i], la.sdls(Js[i], xs[i]))
    shared = la.solve_with_nullspace(Js, xs[0], zs[0])
    assert np.array_equal(shared[5], la.solve_with_nullspace(Js[5], xs[0], zs[0]))
    inv = la.inverse(rng.normal(size=(4, 3, 3)))
    assert inv.shape == (4, 3, 3)
    assert la.left_inverse(rng.normal(size=(2, 5, 3))).shape == (2, 3, 5)
    assert la.pinv(np.zeros((0, 6, 7))).shape == (0, 7, 6)


def test_any_array_like_input():
    rng = np.random.default_rng(SEED + 14)
    J = rng.normal(size=(3, 4))
    ref = la.pinv(J)
    assert np.allclose(la.pinv(J.tolist()), ref)
    assert np.allclose(la.pinv(J.astype(np.float32)), la.pinv(J.astype(np.float32).astype(np.float64)))
    big = rng.normal(size=(8, 8))
    view = big[::2, 1::2]  # non-contiguous (4, 4)
    assert not view.flags.c_contiguous
    assert np.allclose(la.pinv(view), np.linalg.pinv(view))
    assert np.allclose(la.pinv(J.T.T), ref)
    ro = J.copy()
    ro.flags.writeable = False
    assert np.allclose(la.pinv(ro), ref)
    assert np.allclose(la.pinv(np.asfortranarray(J)), ref)
    assert np.allclose(la.pinv([[1, 0], [0, 2]]), [[1, 0], [0, 0.5]])  # ints


def test_bad_inputs():
    J = np.ones((2, 3))
    with pytest.raises(dk.ShapeError, match=r"expected J of shape \(m, n\) or \(N, m, n\), got shape \(3,\)"):
        la.pinv([1.0, 2.0, 3.0])
    with pytest.raises(dk.ShapeError, match=r"got shape \(1, 2, 2, 2\)"):
        la.dls(np.ones((1, 2, 2, 2)), 0.1)
    with pytest.raises(dk.ShapeError, match="at least one row and one column"):
        la.pinv(np.ones((0, 3)))
    bad = J.copy()
    bad[1, 2] = np.nan
    with pytest.raises(dk.NonFiniteError, match=r"J entry \(1, 2\) must be finite, got NaN"):
        la.pinv(bad)
    batch = np.ones((5, 2, 3))
    batch[3, 0, 1] = np.inf
    with pytest.raises(dk.NonFiniteError, match=r"J\[3\] entry \(0, 1\) must be finite, got inf"):
        la.dls(batch, 0.1)
    with pytest.raises(dk.InvalidParameterError, match=r"invalid damping: expected a finite damping factor >= 0"):
        la.dls(J, -0.1)
    with pytest.raises(dk.InvalidParameterError, match="damping"):
        la.dls(J, float("nan"))
    with pytest.raises(dk.InvalidParameterError, match="rcond"):
        la.pinv(J, rcond=1.5)
    with pytest.raises(dk.InvalidParameterError, match="threshold"):
        la.dls_adaptive(J, 0.0, 0.1)
    with pytest.raises(dk.InvalidParameterError, match="gamma_max"):
        la.sdls(J, [1.0, 1.0], gamma_max=-1.0)
    with pytest.raises(
        dk.ShapeError, match=r"expected x_dot of shape \(2,\) \(one value per row of J\), got shape \(3,\)"
    ):
        la.sdls(J, [1.0, 1.0, 1.0])
    with pytest.raises(dk.ShapeError, match=r"expected q_dot0 of shape \(3,\) or \(5, 3\)"):
        la.solve_with_nullspace(batch, [1.0, 1.0], np.ones((4, 3)))
    with pytest.raises(dk.NonFiniteError, match="x_dot"):
        la.solve_with_nullspace(J, [1.0, np.nan], [0.0, 0.0, 0.0])
    with pytest.raises(dk.SingularError, match="use a damping > 0"):
        la.dls(np.zeros((2, 3)), 0.0)
    with pytest.raises(dk.InvalidParameterError, match="must be an array of real numbers"):
        la.pinv([["a", "b"]])
    singular = np.stack([np.eye(3)] * 4)
    singular[2] = np.diag([1.0, 1.0, 0.0])
    with pytest.raises(dk.SingularError, match=r"J\[2\]: J is rank-deficient"):
        la.inverse(singular)


@pytest.mark.parametrize("scale", [1e-300, 1e-150, 1e150, 1e300])
def test_no_overflow_or_nan_at_extreme_scales(scale):
    J0 = np.array([[1.0, 2.0, 0.5], [0.0, 1.0, 3.0]])
    J = scale * J0
    ref = np.linalg.pinv(J0)
    for inverse in (la.pinv, la.right_inverse, lambda J: la.dls(J, 0.0)):
        out = inverse(J)
        assert np.all(np.isfinite(out))
        assert np.allclose(out * scale, ref, rtol=1e-12, atol=1e-12)
    assert np.allclose(la.left_inverse(J.T) * scale, ref.T, rtol=1e-12, atol=1e-12)
    damped = la.dls(J, 0.1)  # J^T / lambda^2 when J is tiny, J^+ when J is huge
    expected = J.T / 0.01 if scale < 1 else ref / scale
    assert np.allclose(damped / np.abs(expected).max(), expected / np.abs(expected).max(), atol=1e-12)


@pytest.mark.parametrize("lam_max", [0.01, 0.05, 0.07, 0.09, 0.3])
def test_dls_adaptive_gain_bound(lam_max):
    eps = 0.1
    bound = 1 / (2 * lam_max * np.sqrt(1 - (lam_max / eps) ** 2)) if lam_max <= eps / np.sqrt(2) else 1 / eps
    gains = []
    for smin in np.linspace(0.0, 0.2, 401):
        inv = la.dls_adaptive(np.diag([1.0, smin]), eps, lam_max)
        gains.append(inv[1, 1])
    assert max(gains) <= bound * (1 + 1e-12)
    assert max(gains) >= 0.98 * bound  # and it is reached


def test_solves_equal_inverse_times_vector():
    rng = np.random.default_rng(SEED + 15)
    for J, m, _n, _ in cases(16):
        x = rng.normal(size=m)
        assert np.allclose(la.solve_pinv(J, x), la.pinv(J) @ x, atol=1e-10)
        assert np.allclose(la.solve_dls(J, x, 0.1), la.dls(J, 0.1) @ x, atol=1e-10)
        q, lam = la.solve_dls_adaptive(J, x, 0.5, 0.1, return_damping=True)
        inv, lam2 = la.dls_adaptive(J, 0.5, 0.1, return_damping=True)
        assert lam == lam2
        assert np.allclose(q, inv @ x, atol=1e-10)
    Js = rng.normal(size=(100, 6, 7))
    xs = rng.normal(size=(100, 6))
    q = la.solve_dls(Js, xs, 0.05)
    assert q.shape == (100, 7)
    assert np.array_equal(q[42], la.solve_dls(Js[42], xs[42], 0.05))
    q, lams = la.solve_dls_adaptive(Js, xs, 0.5, 0.1, return_damping=True)
    assert q.shape == (100, 7) and lams.shape == (100,)
    assert np.array_equal(la.solve_pinv(Js, xs[0])[3], la.solve_pinv(Js[3], xs[0]))
    with pytest.raises(dk.InvalidParameterError, match="damping"):
        la.solve_dls(Js[0], xs[0], -1.0)
    with pytest.raises(dk.ShapeError, match=r"expected x_dot of shape \(6,\) or \(100, 6\)"):
        la.solve_pinv(Js, xs[:, :5])
