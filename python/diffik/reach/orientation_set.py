"""The fixed tool orientations of a reachability map: near-uniform, deterministic, the same everywhere.

``full`` orientations (the whole pose is solved) are the super-Fibonacci spiral of M. Alexa,
"Super-Fibonacci Spirals: Fast, Low-Discrepancy Sampling of SO(3)", CVPR 2022: for i = 0..K-1,
``s = (i + 1/2) / K``, ``r = sqrt(s)``, ``R = sqrt(1 - s)``, ``alpha = 2 pi i / phi``, ``beta = 2 pi i / psi``
(``phi = sqrt(2)``, ``psi`` the real root of ``x^4 = x + 4``, 1.533751168755204288...), and the unit
quaternion ``(x, y, z, w) = (r sin alpha, r cos alpha, R sin beta, R cos beta)``.

``approach`` orientations fix only the tool's z axis (the approach direction; the roll about it is left
to the solver): K directions on the Fibonacci sphere, ``z_i = 1 - (2 i + 1) / K``, azimuth ``i * golden
angle``; the rotation returned has that z axis and an x axis that is the base x (or y, near the poles)
made orthogonal to it. Both sets depend on K alone.

>>> import diffik as dk
>>> R = dk.reach.orientations(32)
>>> R.shape
(32, 3, 3)
"""

from __future__ import annotations

import numpy as np

from .._errors import InvalidParameterError, UnknownNameError

#: The orientation sets: every pose component solved, or the tool z axis only.
KINDS = ("full", "approach")

_PHI = np.sqrt(2.0)
_PSI = 1.533751168755204288118041
_GOLDEN_ANGLE = np.pi * (3.0 - np.sqrt(5.0))


def _check(count, kind: str) -> int:
    if kind not in KINDS:
        raise UnknownNameError(f"unknown orientation set '{kind}'; valid names: {', '.join(KINDS)}")
    if isinstance(count, bool) or not isinstance(count, int | np.integer) or not 1 <= count <= 100_000:
        raise InvalidParameterError(f"invalid orientations: got {count!r}; give a whole number from 1 to 100000")
    return int(count)


def _quaternion_matrices(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q.T
    out = np.empty((len(q), 3, 3))
    out[:, 0] = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1)
    out[:, 1] = np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1)
    out[:, 2] = np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)
    return out


def _super_fibonacci(count: int) -> np.ndarray:
    i = np.arange(count, dtype=float)
    s = (i + 0.5) / count
    r, big_r = np.sqrt(s), np.sqrt(1.0 - s)
    alpha, beta = 2.0 * np.pi * i / _PHI, 2.0 * np.pi * i / _PSI
    q = np.stack([r * np.sin(alpha), r * np.cos(alpha), big_r * np.sin(beta), big_r * np.cos(beta)], -1)
    return _quaternion_matrices(q)


def _approach(count: int) -> np.ndarray:
    i = np.arange(count, dtype=float)
    z = 1.0 - (2.0 * i + 1.0) / count
    rho = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    az = i * _GOLDEN_ANGLE
    zaxis = np.stack([rho * np.cos(az), rho * np.sin(az), z], -1)
    ref = np.where((np.abs(zaxis[:, 0]) > 0.9)[:, None], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0])
    xaxis = ref - np.sum(ref * zaxis, axis=1)[:, None] * zaxis
    xaxis /= np.linalg.norm(xaxis, axis=1)[:, None]
    yaxis = np.cross(zaxis, xaxis)
    return np.stack([xaxis, yaxis, zaxis], axis=-1)


def orientations(count: int = 32, kind: str = "full") -> np.ndarray:
    """``count`` tool orientations, (count, 3, 3) rotation matrices in the map's frame.

    ``kind="full"``: the super-Fibonacci spiral over SO(3); ``kind="approach"``: ``count`` approach
    directions (the z columns) spread over the sphere, the roll about them free (see the module text).
    """
    count = _check(count, kind)
    return _super_fibonacci(count) if kind == "full" else _approach(count)


__all__ = ["KINDS", "orientations"]
