"""Pseudo-inverses, damped least squares and null-space projection.

Conventions: ``J`` is ``(m, n)``: m task rows (6 for a geometric Jacobian, rows ``[v; w]``), n joints; it
maps joint rates to task rates, ``x_dot = J @ q_dot``. Every inverse is ``(n, m)``; every solve takes an
``(m,)`` task vector and gives ``(n,)`` joint rates. Units follow ``J`` (m/s and rad/s per rad/s for a
geometric Jacobian).

Every function also takes a batch ``J`` of shape ``(N, m, n)`` and then returns ``(N, n, m)``, ``(N, n)``
etc.; vectors are then ``(m,)`` (shared by the batch) or ``(N, m)``. Batches run with the GIL released,
spread over the cores when large. Inputs may be any array-like (lists, float32, non-contiguous views).

Bad input raises a :class:`diffik.DiffikError` subclass: ``ShapeError`` for a wrong shape,
``NonFiniteError`` for NaN or inf (naming the matrix of a batch and the entry), ``InvalidParameterError``
for a negative damping or an out-of-range ``rcond``, ``SingularError`` where an inverse does not exist.

The relative cutoff ``rcond``: singular values ``sigma_i <= rcond * sigma_max`` count as zero.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _diffik

__all__ = [
    "DEFAULT_RCOND",
    "dls",
    "dls_adaptive",
    "inverse",
    "left_inverse",
    "nullspace_projector",
    "pinv",
    "right_inverse",
    "sdls",
    "singular_values",
    "solve_dls",
    "solve_dls_adaptive",
    "solve_pinv",
    "solve_with_nullspace",
    "weighted_pinv",
]

F64 = NDArray[np.float64]

DEFAULT_RCOND = 1e-10
"""Default relative singular-value cutoff of :func:`pinv` and the SVD-based functions."""


def pinv(J: ArrayLike, rcond: float = DEFAULT_RCOND) -> F64:
    """Moore-Penrose pseudo-inverse ``J^+`` of any shape and rank.

    ``J = U diag(sigma) V^T`` gives ``J^+ = V diag(1/sigma_i) U^T`` over ``sigma_i > rcond * sigma_max``
    (the others count as zero). A wide or square ``J`` that a bound proves well conditioned
    (``cond(J) <= 1e3``, every singular value above the cutoff) skips the SVD: its ``J^+`` is the right
    inverse ``J^T (J J^T)^-1`` by Cholesky with one refinement step, as accurate as the SVD there; any
    other ``J`` goes through the (one-sided Jacobi) SVD. ``J^+ @ x_dot`` is the minimum-norm least-squares solution of
    ``x_dot = J q_dot``: of all joint rates that achieve ``x_dot`` (or come closest to it), the smallest.

    J: ``(m, n)`` or ``(N, m, n)``; ``rcond`` in ``[0, 1)``. Returns ``(n, m)`` or ``(N, n, m)``.
    """
    return _diffik._linalg_pinv(J, rcond)


def singular_values(J: ArrayLike) -> F64:
    """Singular values of ``J``, ``k = min(m, n)`` of them, descending: ``(k,)`` or ``(N, k)``."""
    return _diffik._linalg_singular_values(J)


def dls(J: ArrayLike, damping: float) -> F64:
    """Damped least-squares inverse ``J^T (J J^T + lambda^2 I)^-1``.

    The lecture notes write the damping term ``gamma I``; here ``gamma = lambda^2`` and ``damping`` is
    ``lambda`` (units of J's singular values, ``>= 0``; typically 1e-3 to 1e-1). Each singular direction
    gets the gain ``sigma / (sigma^2 + lambda^2)`` instead of ``1/sigma``, so for ``lambda > 0`` the inverse
    exists for every J, even at a singularity, and ``||J^# x_dot|| <= ||x_dot|| / (2 lambda)``. The price is
    a tracking error that grows as ``sigma`` falls below ``lambda``. Computed by a Cholesky factorization of
    the smaller of ``J J^T + lambda^2 I`` and ``J^T J + lambda^2 I`` (they give the same matrix).

    J: ``(m, n)`` or ``(N, m, n)``. Returns ``(n, m)`` or ``(N, n, m)``. Raises ``InvalidParameterError``
    for a negative or non-finite damping, ``SingularError`` for ``damping = 0`` with a rank-deficient J.
    """
    return _diffik._linalg_dls(J, damping)


def dls_adaptive(
    J: ArrayLike, threshold: float, lambda_max: float, return_damping: bool = False
) -> F64 | tuple[F64, F64]:
    """Damped least squares whose damping grows only near a singularity (KDL's weighted-DLS scheme).

    With ``sigma_min`` the smallest of the ``min(m, n)`` singular values of J::

        lambda^2 = (1 - (sigma_min / threshold)^2) * lambda_max^2   if sigma_min < threshold
        lambda   = 0                                                 otherwise (then this is pinv)

    and ``J^# = sum_i sigma_i / (sigma_i^2 + lambda^2) v_i u_i^T`` through the SVD. ``threshold`` (``> 0``) is
    the distance from the singularity, in J's units, at which damping starts; ``lambda_max`` (``>= 0``) the
    damping at the singularity itself. The largest gain over all ``sigma`` is
    ``1 / (2 lambda_max sqrt(1 - (lambda_max / threshold)^2))`` for ``lambda_max <= threshold / sqrt(2)``, else
    ``1 / threshold``: ``||J^# x_dot||`` is at most ``||x_dot||`` times that.

    J: ``(m, n)`` or ``(N, m, n)``. Returns ``(n, m)`` or ``(N, n, m)``; with ``return_damping=True`` also the
    ``lambda`` used (a float, or ``(N,)``).
    """
    inv, lam = _diffik._linalg_dls_adaptive(J, threshold, lambda_max)
    if return_damping:
        return inv, (float(lam) if lam.ndim == 0 else lam)
    return inv


def sdls(J: ArrayLike, x_dot: ArrayLike, gamma_max: float = math.pi / 4) -> F64:
    """Selectively damped least squares (Buss and Kim, 2005): joint step for the task step ``x_dot``.

    Each singular direction ``i`` of ``J = sum sigma_i u_i v_i^T`` gets its own bound on the joint step it
    may cause: with the column norms ``rho_j = ||J e_j||``, ``M_i = (1/sigma_i) sum_j |v_ji| rho_j``,
    ``gamma_i = min(1, 1/M_i) gamma_max``, ``phi_i = ClampMaxAbs((u_i . x_dot / sigma_i) v_i, gamma_i)`` and
    ``q_dot = ClampMaxAbs(sum_i phi_i, gamma_max)``, where ``ClampMaxAbs(w, d)`` scales ``w`` so that
    ``max |w_j| <= d``. Hence every joint step is at most ``gamma_max`` (rad; Buss and Kim use pi/4), and far
    from singularities, with small steps, the result is ``pinv(J) @ x_dot``.

    J: ``(m, n)`` or ``(N, m, n)``; x_dot: ``(m,)`` or ``(N, m)``. Returns ``(n,)`` or ``(N, n)``.
    """
    return _diffik._linalg_sdls(J, x_dot, gamma_max)


def weighted_pinv(
    J: ArrayLike,
    joint_weights: ArrayLike | None = None,
    task_weights: ArrayLike | None = None,
    rcond: float = DEFAULT_RCOND,
) -> F64:
    """Weighted pseudo-inverse ``W_q^(-1/2) (W_x^(1/2) J W_q^(-1/2))^+ W_x^(1/2)``, ``W = diag(weights)``.

    ``J_W^+ @ x_dot`` minimizes ``q_dot^T W_q q_dot`` among the minimizers of
    ``(J q_dot - x_dot)^T W_x (J q_dot - x_dot)``: a heavier joint moves less, a heavier task row is tracked
    first, a zero task weight ignores its row. At full row rank it is ``W_q^-1 J^T (J W_q^-1 J^T)^-1``.
    Unit weights (the default) give :func:`pinv`.

    J: ``(m, n)`` or ``(N, m, n)``; joint_weights: ``(n,)`` or ``(N, n)``, each ``> 0``; task_weights:
    ``(m,)`` or ``(N, m)``, each ``>= 0``. Returns ``(n, m)`` or ``(N, n, m)``.
    """
    return _diffik._linalg_weighted_pinv(J, joint_weights, task_weights, rcond)


def right_inverse(J: ArrayLike) -> F64:
    """Right inverse ``J^T (J J^T)^-1``, the closed form for ``m <= n`` (redundant arm: more joints than rows).

    Equals :func:`pinv` when J has full row rank. Raises ``InvalidParameterError`` for ``m > n`` and
    ``SingularError`` (pointing to ``pinv`` or ``dls``) when J is rank-deficient or nearly so
    (``sigma_min <= 1.5e-8 sigma_max``: ``J J^T`` is then singular to working precision).

    J: ``(m, n)`` or ``(N, m, n)``. Returns ``(n, m)`` or ``(N, n, m)``.
    """
    return _diffik._linalg_right_inverse(J)


def left_inverse(J: ArrayLike) -> F64:
    """Left inverse ``(J^T J)^-1 J^T``, the closed form for ``m >= n`` (over-constrained: more rows than joints).

    Equals :func:`pinv` when J has full column rank; ``left_inverse(J) @ x_dot`` is then the least-squares
    solution. Raises ``InvalidParameterError`` for ``m < n`` and ``SingularError`` (pointing to ``pinv`` or
    ``dls``) when J is rank-deficient or nearly so (``sigma_min <= 1.5e-8 sigma_max``).

    J: ``(m, n)`` or ``(N, m, n)``. Returns ``(n, m)`` or ``(N, n, m)``.
    """
    return _diffik._linalg_left_inverse(J)


def inverse(J: ArrayLike) -> F64:
    """Inverse ``J^-1`` of a square J (Gauss-Jordan with partial pivoting).

    Raises ``InvalidParameterError`` when J is not square and ``SingularError`` (pointing to ``pinv`` or
    ``dls``) at or near a singularity (``sigma_min <= 1e-10 sigma_max``).

    J: ``(n, n)`` or ``(N, n, n)``. Returns the same shape.
    """
    return _diffik._linalg_inverse(J)


def nullspace_projector(J: ArrayLike, rcond: float = DEFAULT_RCOND) -> F64:
    """Null-space projector ``N = I - J^+ J``: symmetric, idempotent, ``J N = 0``.

    ``N @ z`` is the part of a joint velocity ``z`` that does not move the task.
    J: ``(m, n)`` or ``(N, m, n)``. Returns ``(n, n)`` or ``(N, n, n)``.
    """
    return _diffik._linalg_nullspace_projector(J, rcond)


def solve_with_nullspace(J: ArrayLike, x_dot: ArrayLike, q_dot0: ArrayLike, rcond: float = DEFAULT_RCOND) -> F64:
    """``q_dot = J^+ x_dot + (I - J^+ J) q_dot0``: the minimum-norm solution plus a secondary joint velocity.

    ``q_dot0`` (e.g. a gradient that moves an elbow away from an obstacle, or raises manipulability) is
    projected onto the null space of J, so ``J @ q_dot`` is the same as without it.

    J: ``(m, n)`` or ``(N, m, n)``; x_dot: ``(m,)`` or ``(N, m)``; q_dot0: ``(n,)`` or ``(N, n)``.
    Returns ``(n,)`` or ``(N, n)``.
    """
    return _diffik._linalg_solve_with_nullspace(J, x_dot, q_dot0, rcond)


def solve_pinv(J: ArrayLike, x_dot: ArrayLike, rcond: float = DEFAULT_RCOND) -> F64:
    """``q_dot = J^+ x_dot`` (the minimum-norm least-squares joint rates) without forming ``J^+``.

    Same values as ``pinv(J, rcond) @ x_dot``, in one call. J: ``(m, n)`` or ``(N, m, n)``; x_dot: ``(m,)`` or
    ``(N, m)``. Returns ``(n,)`` or ``(N, n)``.
    """
    return _diffik._linalg_solve_pinv(J, x_dot, rcond)


def solve_dls(J: ArrayLike, x_dot: ArrayLike, damping: float) -> F64:
    """``q_dot = J^T (J J^T + lambda^2 I)^-1 x_dot`` (``damping = lambda``, see :func:`dls`) by a Cholesky solve,
    without forming the inverse: the fastest way to damped joint rates. ``||q_dot|| <= ||x_dot|| / (2 lambda)``.

    J: ``(m, n)`` or ``(N, m, n)``; x_dot: ``(m,)`` or ``(N, m)``. Returns ``(n,)`` or ``(N, n)``.
    """
    return _diffik._linalg_solve_dls(J, x_dot, damping)


def solve_dls_adaptive(
    J: ArrayLike, x_dot: ArrayLike, threshold: float, lambda_max: float, return_damping: bool = False
) -> F64 | tuple[F64, F64]:
    """Joint rates with the adaptive damping of :func:`dls_adaptive`, without forming the inverse.

    J: ``(m, n)`` or ``(N, m, n)``; x_dot: ``(m,)`` or ``(N, m)``. Returns ``(n,)`` or ``(N, n)``; with
    ``return_damping=True`` also the ``lambda`` used (a float, or ``(N,)``).
    """
    q, lam = _diffik._linalg_solve_dls_adaptive(J, x_dot, threshold, lambda_max)
    if return_damping:
        return q, (float(lam) if lam.ndim == 0 else lam)
    return q
