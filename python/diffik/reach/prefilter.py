"""The exact pre-filter: poses that no configuration reaches, proved so without running IK.

For a pose ``(R, p)`` of the IK frame, the origin of the last joint moving that frame is the point
``w = p + R @ offset`` (``offset`` fixed in the frame, :meth:`diffik.Model.wrist_reach`), and that origin
can never be farther than ``radius`` from the first joint's origin ``c`` (the sum of the link lengths
before it, plus prismatic travels). So ``|w - c| > radius + margin`` proves the pose out of reach; the
filter never rejects a pose the solver could reach. ``margin = position_tolerance + |offset| *
rotation_tolerance`` covers the tolerance within which IK calls a pose reached. For approach
orientations (roll about the tool z axis free), ``w`` lies on a circle about the tool axis and the
nearest point of that circle is tested. For full poses a second test follows when the last joint is
revolute: the origin of the joint before it lies on a circle about the last joint's axis that the pose
fixes, and that circle's nearest point must be within the reach of the joints before it
(:meth:`diffik.Model.elbow_reach`). It is a bound, not the workspace: poses it keeps may still be
out of reach, and IK decides them.
"""

from __future__ import annotations

import numpy as np

_FLAGS = {"full": (1, 1, 1, 1, 1, 1), "position": (1, 1, 1, 0, 0, 0), "orientation": (0, 0, 0, 1, 1, 1)}


def _mode(options) -> str:
    task = options.task
    flags = _FLAGS[task] if isinstance(task, str) else tuple(int(bool(f)) for f in task)
    if flags == (1, 1, 1, 1, 1, 1):
        return "full"
    if flags == (1, 1, 1, 1, 1, 0) and options.axes == "target":
        return "approach"
    if flags[:3] == (1, 1, 1):
        return "position"
    return "none"


class WristBound:
    """The test above for one robot, IK frame (None: the tip) and IK options (their task and tolerances).

    Full poses use the last joint's origin; the approach task (the roll about the target's z free) the
    circle that origin sweeps; other tasks that match the whole position the frame's reach sphere
    (``robot.reach``); tasks that leave part of the position free are not filtered.
    """

    def __init__(self, robot, frame, options):
        self.mode = _mode(options)
        if self.mode == "position":
            centre, radius = robot.reach(frame)
            offset = np.zeros(3)
        else:
            offset, centre, radius = robot.wrist_reach(frame)
        self.offset = np.asarray(offset, dtype=float)
        self.centre = np.asarray(centre, dtype=float)
        tp, tr = options.position_tolerance, options.rotation_tolerance
        margin = tp + float(np.linalg.norm(self.offset)) * tr
        self.limit = radius + margin + 1e-12 * max(1.0, radius)
        self.elbow = robot.elbow_reach(frame) if self.mode == "full" else None
        if self.elbow is not None:
            axis, along, rho, elbow_radius = self.elbow
            # every point of the circle is within |offset| + hypot(along, rho) of the frame's origin
            lever = float(np.linalg.norm(self.offset)) + float(np.hypot(along, rho))
            self.elbow_limit = elbow_radius + tp + lever * tr + 1e-12 * max(1.0, elbow_radius)

    def distance(self, targets: np.ndarray) -> np.ndarray:
        """(N,) distances, m, of the nearest possible joint origin from the centre, for poses (N, 4, 4)."""
        R, p = targets[:, :3, :3], targets[:, :3, 3]
        if self.mode in ("full", "position", "none"):
            w = p + R @ self.offset
            return np.linalg.norm(w - self.centre, axis=1)
        axis = R[:, :, 2]
        o = p + axis * self.offset[2]  # centre of the circle the roll sweeps
        rho = float(np.hypot(self.offset[0], self.offset[1]))
        d = self.centre - o
        along = np.sum(d * axis, axis=1)
        across = np.linalg.norm(d - along[:, None] * axis, axis=1)
        return np.hypot(along, across - rho)

    def elbow_distance(self, targets: np.ndarray) -> np.ndarray:
        """(N,) distances, m, of the nearest possible origin of the joint before the last from the centre
        (full poses, a revolute last joint: :meth:`diffik.Model.elbow_reach`)."""
        axis, along, rho, _ = self.elbow
        R, p = targets[:, :3, :3], targets[:, :3, 3]
        a = R @ np.asarray(axis, dtype=float)
        o = p + R @ self.offset + along * a
        d = self.centre - o
        along_d = np.sum(d * a, axis=1)
        across = np.linalg.norm(d - along_d[:, None] * a, axis=1)
        return np.hypot(along_d, across - rho)

    def may_reach(self, targets: np.ndarray) -> np.ndarray:
        """(N,) bools: False where the pose is proved out of reach."""
        if self.mode == "none":
            return np.ones(len(targets), dtype=bool)
        keep = self.distance(targets) <= self.limit
        if self.elbow is not None:
            keep &= self.elbow_distance(targets) <= self.elbow_limit
        return np.asarray(keep, dtype=bool)


__all__ = ["WristBound"]
