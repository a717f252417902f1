"""Position inverse kinematics: joint values that place a frame at a target pose.

:func:`ik`, :func:`ik_all`, :class:`IkSolver` and :class:`IkOptions` are compiled (no Python layer in
between, so a single call costs the solve plus about a microsecond); this module adds target builders and
the success check used by the benchmark and the CLI.

>>> import numpy as np, diffik as dk
>>> robot = dk.robots.panda()
>>> target = robot.fk(robot.random_configurations(1, seed=3)[0])   # (4, 4), base frame, m
>>> res = dk.ik(robot, target, seed=0)
>>> bool(res.success), res.status, bool(robot.within_limits(res.q))
(True, 'converged', True)
>>> float(np.abs(robot.fk(res.q) - target).max()) < 1e-5
True

Options live in one :class:`IkOptions` (every field documented, with units; checked once when made,
reusable): ``dk.ik(robot, target, q0, options)``, and keyword overrides for one call,
``dk.ik(robot, target, seed=3, task="position")``. By default there is no time limit
(``max_time=None``): iterations and restarts bound the work, so results do not depend on the machine's
load. :class:`IkSolver` keeps one robot, one set of options and its workspace between calls, for a
control loop: ``solver = dk.IkSolver(robot, options); solver.solve(target, q0)``.

Several frames at once, on a whole robot (a tree, a floating base): ``dk.ik(robot, targets={frame: T,
...}, masks={frame: "position"}, weights={frame: 2.0}, fixed=[frames])`` returns a :class:`MultiIkResult`
(``q``, ``status``, ``success``, ``errors`` and ``met`` per frame). The stacked, masked, weighted pose
errors of all targets are driven to zero by damped least squares, each step moved with
``robot.integrate`` (a base quaternion stays unit); ``fixed`` frames (masks apply to them too) stay where
they are at ``q0`` to 1e-10 m and rad, as equality constraints of every step; joint limits are kept.

One solve returns an :class:`IkResult` (scalar fields, ``q`` (n,)); a batch of targets (N, 4, 4) an
:class:`IkBatchResult` (arrays, ``len``, ``batch[i]`` an IkResult).

Statuses: ``"converged"`` (the only success), ``"max_iterations"``, ``"stalled"`` (the step became
shorter than ``step_tolerance`` away from the target: a local minimum, a limit or an unreachable target),
``"timeout"`` and ``"collision"`` (with a collision model: the pose nearest the target found is in
collision or held against ``min_distance``). Not converging is a status, never an exception; bad input
raises a :class:`~diffik.DiffikError` subclass.

Collision-free IK: ``dk.ik(robot, target, collision=cm, min_distance=0.01)`` with a
:class:`diffik.collision.CollisionModel` of the robot keeps every pair of it (self pairs and obstacles)
at least ``min_distance`` (m) apart in every success; the distances are constraints of each step.

Objectives: ``objective="nearest"`` (to ``q0``), ``"manipulability"`` or ``"limit_margin"`` search the
whole restart budget and return the best distinct solution by the criterion, the others in
``result.alternatives`` (k, n); ``"first"`` (the default) returns the first solution found.
"""

from __future__ import annotations

import numpy as np

from ._diffik import IkBatchResult, IkOptions, IkResult, IkSolver, MultiIkResult, ik, ik_all
from ._errors import InvalidParameterError, ShapeError

#: Every status an :class:`IkResult` can report; only "converged" is a success.
STATUSES = ("converged", "max_iterations", "stalled", "timeout", "collision")


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation (3, 3) from roll-pitch-yaw angles (rad): ``R = Rz(yaw) Ry(pitch) Rx(roll)``, the URDF convention."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation (3, 3) from a quaternion ``(x, y, z, w)`` (scipy's order); it is normalised first.

    Raises :class:`~diffik.InvalidParameterError` for a zero or non-finite quaternion.
    """
    qv = np.array([x, y, z, w], dtype=float)
    norm = float(np.linalg.norm(qv))
    if not np.isfinite(norm) or norm < 1e-12:
        raise InvalidParameterError(
            f"invalid quaternion: got (x, y, z, w) = {tuple(qv.tolist())}; it must be finite and non-zero"
        )
    x, y, z, w = qv / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def target_pose(xyz, rpy=None, quat=None) -> np.ndarray:
    """A (4, 4) target pose from a position ``xyz`` (m, base frame) and at most one of ``rpy`` (roll,
    pitch, yaw in rad, ``R = Rz Ry Rx``) or ``quat`` ``(x, y, z, w)``; identity rotation when neither.
    """
    p = np.asarray(xyz, dtype=float).reshape(-1)
    if p.shape != (3,):
        raise ShapeError(f"expected 3 position values (x, y, z), got {p.size}")
    if rpy is not None and quat is not None:
        raise InvalidParameterError("give the orientation as rpy or as quat, not both")
    T = np.eye(4)
    T[:3, 3] = p
    if rpy is not None:
        a = np.asarray(rpy, dtype=float).reshape(-1)
        if a.shape != (3,):
            raise ShapeError(f"expected 3 roll-pitch-yaw values, got {a.size}")
        T[:3, :3] = rpy_matrix(*a)
    elif quat is not None:
        a = np.asarray(quat, dtype=float).reshape(-1)
        if a.shape != (4,):
            raise ShapeError(f"expected 4 quaternion values (x, y, z, w), got {a.size}")
        T[:3, :3] = quaternion_matrix(*a)
    return T


def rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> np.ndarray:
    """Angle (rad) of the rotation between ``R_a`` and ``R_b``, (3, 3) or batches (N, 3, 3).

    Computed as ``atan2(|vee(R - R^T)| / 2, (tr R - 1) / 2)`` of ``R = R_a^T R_b``, accurate near 0 and pi.
    """
    R = np.swapaxes(R_a, -1, -2) @ R_b
    s = 0.5 * np.sqrt(
        (R[..., 2, 1] - R[..., 1, 2]) ** 2 + (R[..., 0, 2] - R[..., 2, 0]) ** 2 + (R[..., 1, 0] - R[..., 0, 1]) ** 2
    )
    c = 0.5 * (R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2] - 1.0)
    return np.arctan2(s, c)


def solved(robot, q, targets, position_tolerance: float = 1e-5, rotation_tolerance: float = 1e-4, frame=None):
    """The benchmark's success test, re-checked with diffik's FK: position error below
    ``position_tolerance`` (m), rotation angle below ``rotation_tolerance`` (rad) and every joint within the
    limits. ``q`` (n,) or (N, n) with ``targets`` (4, 4) or (N, 4, 4); returns a bool or a bool array (N,).
    """
    q = np.asarray(q, dtype=float)
    targets = np.asarray(targets, dtype=float)
    T = robot.fk(q, frame=frame)
    dp = np.linalg.norm(T[..., :3, 3] - targets[..., :3, 3], axis=-1)
    da = rotation_angle(T[..., :3, :3], targets[..., :3, :3])
    inside = np.all((q >= robot.lower) & (q <= robot.upper), axis=-1)
    ok = (dp < position_tolerance) & (da < rotation_tolerance) & inside
    return bool(ok) if ok.ndim == 0 else ok


__all__ = [
    "STATUSES",
    "IkBatchResult",
    "IkOptions",
    "IkResult",
    "IkSolver",
    "MultiIkResult",
    "ik",
    "ik_all",
    "quaternion_matrix",
    "rotation_angle",
    "rpy_matrix",
    "solved",
    "target_pose",
]
