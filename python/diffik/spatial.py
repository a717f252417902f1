"""Rigid-body maths: exp and log of SO(3) and SE(3), Rodrigues' formula both ways, the adjoint and its
dual, skew matrices, and interpolation between poses.

Conventions, as everywhere in diffik: twists are linear first, ``[v; w]`` (m/s, rad/s, or m and rad for
exponential coordinates); wrenches ``[f; m]`` (N, N m); poses are (4, 4) homogeneous matrices; angles
in radians. Every function takes one item or a batch with a leading axis ``N`` and answers likewise.
Rotations and poses given as input are checked (``|R^T R - I| <= 1e-6``, bottom row ``[0, 0, 0, 1]``)
and raise ``InvalidParameterError`` otherwise.

>>> import numpy as np, diffik as dk
>>> R = dk.spatial.exp_so3([0.0, 0.0, np.pi / 2])           # quarter turn about z
>>> bool(np.allclose(R @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]))
True
>>> bool(np.allclose(dk.spatial.log_so3(R), [0.0, 0.0, np.pi / 2]))
True
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _diffik
from ._errors import InvalidParameterError, ShapeError

F64 = NDArray[np.float64]

__all__ = [
    "adjoint",
    "adjoint_dual",
    "axis_angle",
    "exp_se3",
    "exp_so3",
    "hat",
    "interpolate",
    "log_se3",
    "log_so3",
    "rodrigues",
    "vee",
]


def exp_so3(w: ArrayLike) -> F64:
    """The rotation ``exp(S(w))`` of the rotation vector ``w`` (axis times angle, rad): (3,) -> (3, 3),
    (N, 3) -> (N, 3, 3). Accurate at every angle, 0 and pi included."""
    return _diffik._spatial_map("exp_so3", w, "w")


def log_so3(R: ArrayLike) -> F64:
    """The rotation vector ``w`` with ``exp_so3(w) = R``, angle ``|w|`` in ``[0, pi]``: (3, 3) -> (3,),
    (N, 3, 3) -> (N, 3). At an angle of exactly pi, ``w`` and ``-w`` are the same rotation."""
    return _diffik._spatial_map("log_so3", R, "R")


def exp_se3(xi: ArrayLike) -> F64:
    """The pose ``exp(xi)`` reached after one second of the constant twist ``xi = [v; w]`` (m, rad):
    (6,) -> (4, 4), (N, 6) -> (N, 4, 4). The rotation is ``exp_so3(w)``, the translation ``V(w) v``."""
    return _diffik._spatial_map("exp_se3", xi, "xi")


def log_se3(T: ArrayLike) -> F64:
    """The twist ``xi = [v; w]`` with ``exp_se3(xi) = T``, rotation angle in ``[0, pi]``: (4, 4) -> (6,),
    (N, 4, 4) -> (N, 6)."""
    return _diffik._spatial_map("log_se3", T, "T")


def hat(w: ArrayLike) -> F64:
    """The skew matrix ``S(w)`` with ``S(w) p = w x p`` (the notes' S(k)): (3,) -> (3, 3), (N, 3) -> (N, 3, 3)."""
    return _diffik._spatial_map("hat", w, "w")


def vee(S: ArrayLike) -> F64:
    """The inverse of ``hat``, from the antisymmetric part ``(S - S^T) / 2``: (3, 3) -> (3,), batched likewise."""
    return _diffik._spatial_map("vee", S, "S")


def adjoint(T: ArrayLike) -> F64:
    """The (6, 6) adjoint ``[[R, S(p) R], [0, R]]`` of the pose ``T = (R, p)`` for ``[v; w]`` twists: it maps
    a twist given in T's child frame (child origin and axes) to its parent frame. (4, 4) -> (6, 6),
    (N, 4, 4) -> (N, 6, 6)."""
    return _diffik._spatial_map("adjoint", T, "T")


def adjoint_dual(T: ArrayLike) -> F64:
    """The dual adjoint ``Ad^-T = [[R, 0], [S(p) R, R]]`` for ``[f; m]`` wrenches: it maps a wrench given in
    T's child frame to its parent frame, so that power ``w . xi`` is the same in both. Shapes as
    ``adjoint``."""
    return _diffik._spatial_map("adjoint_dual", T, "T")


def rodrigues(axis: ArrayLike, angle: float) -> F64:
    """Rodrigues' formula ``R = I + S(k) sin(theta) + S(k)^2 (1 - cos(theta))``: the (3, 3) rotation by
    ``angle`` (rad) about ``axis`` (3,), any nonzero length (normalised here)."""
    a = np.asarray(axis, dtype=float)
    if a.shape != (3,):
        raise ShapeError(f"expected axis of shape (3,), got shape {a.shape}")
    return _diffik._spatial_rodrigues((float(a[0]), float(a[1]), float(a[2])), float(angle))


def axis_angle(R: ArrayLike) -> tuple[F64, float]:
    """Rodrigues the other way: the unit axis (3,) and the angle in ``[0, pi]`` of a rotation (3, 3). At
    angle 0 the axis is arbitrary and ``(0, 0, 1)`` is returned."""
    return _diffik._spatial_axis_angle(R)


def interpolate(T0: ArrayLike, T1: ArrayLike, s: ArrayLike, path: str = "decoupled") -> F64:
    """Poses between ``T0`` (at ``s = 0``) and ``T1`` (at ``s = 1``), both (4, 4); ``s`` a number -> (4, 4),
    or an array (K,) -> (K, 4, 4). Values of ``s`` outside [0, 1] extrapolate.

    ``path``:
    - ``"decoupled"`` (default): the position moves on the straight line ``(1 - s) p0 + s p1`` and the
      orientation turns at a constant rate about one fixed axis, ``R0 exp(s log(R0^T R1))`` (slerp): the
      straight-line Cartesian path of the lecture notes.
    - ``"screw"``: the constant twist ``T0 exp(s log(T0^-1 T1))``, a screw motion: the tool origin moves
      on a helix about the screw axis, a straight line only without rotation.
    """
    P0 = np.asarray(T0, dtype=float)
    P1 = np.asarray(T1, dtype=float)
    for name, P in (("T0", P0), ("T1", P1)):
        if P.shape != (4, 4):
            raise ShapeError(f"expected {name} of shape (4, 4), got shape {P.shape}")
    # checks both as rigid transforms (raises otherwise)
    _diffik._spatial_map("log_se3", np.stack([P0, P1]), "T0 and T1")
    ss = np.asarray(s, dtype=float)
    if ss.ndim > 1:
        raise ShapeError(f"expected s as a number or of shape (K,), got shape {ss.shape}")
    if not np.isfinite(ss).all():
        raise InvalidParameterError("s must be finite")
    sv = np.atleast_1d(ss)
    if path == "decoupled":
        R0, R1 = P0[:3, :3], P1[:3, :3]
        w = log_so3(R0.T @ R1)
        out = np.zeros((sv.size, 4, 4))
        out[:, :3, :3] = R0 @ exp_so3(sv[:, None] * w)
        out[:, :3, 3] = (1.0 - sv)[:, None] * P0[:3, 3] + sv[:, None] * P1[:3, 3]
        out[:, 3, 3] = 1.0
    elif path == "screw":
        inv0 = np.eye(4)
        inv0[:3, :3] = P0[:3, :3].T
        inv0[:3, 3] = -P0[:3, :3].T @ P0[:3, 3]
        xi = log_se3(inv0 @ P1)
        out = P0 @ exp_se3(sv[:, None] * xi)
    else:
        from ._errors import UnknownNameError

        err = UnknownNameError(f"unknown path '{path}'; valid names: decoupled, screw")
        err.name, err.available = path, ["decoupled", "screw"]
        raise err
    return out[0] if ss.ndim == 0 else out
