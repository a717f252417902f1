"""Statics: the Jacobian carries forces too, ``tau = J^T w``.

Wrenches are ``[f; m]`` (N, N m), twists ``[v; w]`` (m/s, rad/s). A Jacobian and the wrench it
multiplies agree on the reference point and axes: with ``robot.jacobian(q)`` (``"world"``) the wrench acts
at the tip origin in base axes. Then virtual work holds: ``tau . q_dot = w . (J q_dot)``.

>>> import numpy as np, diffik as dk
>>> arm = dk.robots.planar2()
>>> J = arm.jacobian([0.3, 1.2])                    # (6, 2)
>>> tau = dk.statics.joint_torques(J, [1.0, 0.0, 0, 0, 0, 0])   # 1 N along x at the tip
>>> w = dk.statics.tip_wrench(J[:2], tau[:2])        # back from torques (position rows)
>>> bool(np.allclose(w.wrench, [1.0, 0.0])), w.near_singular
(True, False)

Frame changes (the adjoint and its dual): a twist given at frame A is, at frame B,
``w_B = R w_A`` and ``v_B = R v_A + p x (R w_A)``; a wrench ``f_B = R f_A``, ``m_B = R m_A + p x (R f_A)``,
with ``(R, p)`` the pose of A in B. Give that pose, or a ``robot``, ``q`` and the two frame names.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._diffik import _statics_ellipsoid as _ellipsoid
from ._diffik import _statics_joint_torques as _joint_torques
from ._diffik import _statics_tip_wrench as _tip_wrench
from ._diffik import _statics_twist_to_frame as _twist_to_frame
from ._diffik import _statics_wrench_to_frame as _wrench_to_frame
from ._errors import InvalidParameterError

__all__ = [
    "Ellipsoid",
    "TipWrench",
    "force_ellipsoid",
    "joint_torques",
    "relative_pose",
    "tip_wrench",
    "twist_to_frame",
    "velocity_ellipsoid",
    "wrench_to_frame",
]

#: Below this ``sigma_min / sigma_max`` :func:`tip_wrench` flags ``near_singular``.
NEAR_SINGULAR_RCOND = 1e-2


def joint_torques(J, wrench) -> np.ndarray:
    """``tau = J^T w``: J (m, n) and a wrench (m,) -> (n,); J (N, m, n) and (N, m) -> (N, n).

    Rows of ``wrench`` match J's rows (``[f; m]`` for a (6, n) Jacobian; N, N m). Joint torques in N m
    (revolute) or N (prismatic).
    """
    return _joint_torques(J, wrench)


@dataclass(frozen=True)
class TipWrench:
    """The tip wrench balanced by joint torques (see :func:`tip_wrench`).

    ``wrench`` (m,); ``residual`` (n,) = ``tau - J^T w`` (torque no tip wrench balances);
    ``singular_values`` of J; ``force_gain``: the largest ``|w| / |tau|`` the inverse can give;
    ``near_singular``: ``sigma_min <= near * sigma_max`` — small torques may mean huge forces.
    """

    wrench: np.ndarray
    residual: np.ndarray
    singular_values: np.ndarray
    force_gain: float
    near_singular: bool


def tip_wrench(
    J, tau, method: str = "pinv", rcond: float = 1e-10, damping: float = 0.05, near: float = NEAR_SINGULAR_RCOND
) -> TipWrench:
    """The tip wrench that joint torques ``tau`` (n,) hold in balance, for J (m, n).

    ``method="pinv"``: ``w = (J^+)^T tau``, the least-squares wrench of minimum norm (singular values
    ``<= rcond * sigma_max`` dropped), unbounded near a singularity; ``method="dls"``:
    ``w = J (J^T J + damping^2 I)^-1 tau``, bounded by ``|tau| / (2 damping)``.
    """
    return TipWrench(**_tip_wrench(J, tau, method, rcond, damping, near))


def relative_pose(robot, q, frame: str, relative_to: str | None = None) -> np.ndarray:
    """(4, 4) pose of ``frame`` in ``relative_to`` (default the base) at ``q``: ``T_rel^-1 T_frame``."""
    T = robot.fk(q, frame=frame)
    if relative_to is None:
        return T
    B = robot.fk(q, frame=relative_to)
    R, p = B[:3, :3], B[:3, 3]
    inv = np.eye(4)
    inv[:3, :3] = R.T
    inv[:3, 3] = -R.T @ p
    return inv @ T


def _pose(pose, robot, q, source, target, fn: str) -> np.ndarray:
    if pose is not None:
        if robot is not None or source is not None or target is not None:
            raise InvalidParameterError(f"{fn}: give either pose or robot, q, source and target, not both")
        return pose
    if robot is None or q is None or source is None:
        raise InvalidParameterError(
            f"{fn}: give pose (the (4, 4) pose of the source frame in the target frame), "
            "or robot, q, source (and target, default the base)"
        )
    return relative_pose(robot, q, source, target)


def wrench_to_frame(wrench, pose=None, *, robot=None, q=None, source=None, target=None) -> np.ndarray:
    """A wrench (6,) ``[f; m]`` measured in frame A (about A's origin, in A's axes) as the same load
    about B's origin in B's axes: ``f_B = R f``, ``m_B = R m + p x (R f)``.

    ``pose`` is A's (4, 4) pose in B; or give ``robot``, ``q`` and the frame names ``source`` (A) and
    ``target`` (B, default the base).
    """
    return _wrench_to_frame(wrench, _pose(pose, robot, q, source, target, "wrench_to_frame"))


def twist_to_frame(twist, pose=None, *, robot=None, q=None, source=None, target=None) -> np.ndarray:
    """A twist (6,) ``[v; w]`` of a rigid body given at frame A as the same motion at B's origin in B's
    axes: ``w_B = R w``, ``v_B = R v + p x (R w)`` (A and B taken as points of the same body).

    ``pose`` is A's (4, 4) pose in B; or give ``robot``, ``q``, ``source`` and ``target``.
    """
    return _twist_to_frame(twist, _pose(pose, robot, q, source, target, "twist_to_frame"))


@dataclass(frozen=True)
class Ellipsoid:
    """Principal ``axes`` (m, k) as unit columns and semi-axis ``lengths`` (k,)."""

    axes: np.ndarray
    lengths: np.ndarray


def force_ellipsoid(J) -> Ellipsoid:
    """``{w : |J^T w| <= 1}`` of J (m, n): the wrenches unit joint torques balance. Axes: the left
    singular vectors; lengths ``1 / sigma_i`` (``inf`` along a lost direction)."""
    axes, lengths = _ellipsoid(J, True)
    return Ellipsoid(axes, lengths)


def velocity_ellipsoid(J) -> Ellipsoid:
    """``{J q_dot : |q_dot| <= 1}`` of J (m, n): axes the left singular vectors, lengths ``sigma_i``."""
    axes, lengths = _ellipsoid(J, False)
    return Ellipsoid(axes, lengths)
