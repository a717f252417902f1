"""The exact pre-filter: poses that no configuration reaches, proved so without running IK.

For a pose ``(R, p)`` of the IK frame, the origin of the last joint moving that frame is the point
``w = p + R @ offset`` (``offset`` fixed in the frame, :meth:`diffik.Model.wrist_reach`), and that origin
can never be farther than ``radius`` from the first joint's origin ``c`` (the sum of the link lengths
before it, plus prismatic travels). So ``|w - c| > radius + margin`` proves the pose out of reach; the
filter never rejects a pose the solver could reach. ``margin = position_tolerance + |offset| *
rotation_tolerance`` covers the tolerance within which IK calls a pose reached. For approach
orientations (roll about the tool z axis free), ``w`` lies on a circle about the tool axis and the
nearest point of that circle is tested. It is a bound, not the workspace: poses it keeps may still be
out of reach, and IK decides them.
"""

from __future__ import annotations

import numpy as np


class WristBound:
    """The test above for one robot, IK frame (None: the tip) and IK options (for the tolerances)."""

    def __init__(self, robot, frame, options, kind: str = "full"):
        offset, centre, radius = robot.wrist_reach(frame)
        self.offset = np.asarray(offset, dtype=float)
        self.centre = np.asarray(centre, dtype=float)
        margin = options.position_tolerance + float(np.linalg.norm(self.offset)) * options.rotation_tolerance
        self.limit = radius + margin + 1e-12 * max(1.0, radius)
        self.kind = kind

    def distance(self, targets: np.ndarray) -> np.ndarray:
        """(N,) distances, m, of the nearest possible joint origin from the centre, for poses (N, 4, 4)."""
        R, p = targets[:, :3, :3], targets[:, :3, 3]
        if self.kind == "full":
            w = p + R @ self.offset
            return np.linalg.norm(w - self.centre, axis=1)
        axis = R[:, :, 2]
        o = p + axis * self.offset[2]  # centre of the circle the roll sweeps
        rho = float(np.hypot(self.offset[0], self.offset[1]))
        d = self.centre - o
        along = np.sum(d * axis, axis=1)
        across = np.linalg.norm(d - along[:, None] * axis, axis=1)
        return np.hypot(along, across - rho)

    def may_reach(self, targets: np.ndarray) -> np.ndarray:
        """(N,) bools: False where the pose is proved out of reach."""
        return np.asarray(self.distance(targets) <= self.limit, dtype=bool)


__all__ = ["WristBound"]
