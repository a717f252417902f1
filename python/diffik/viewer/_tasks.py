"""Several task frames in the viewer: the frames that follow gizmos, solved together by multi-target IK (or the
QP controller) with the fixed frames held; the centre of mass, its ground projection and the support polygon;
a readout line per task frame.

Poses are (4, 4) in the world frame (the page's), metres. The support polygon is the convex hull of the fixed
frames' soles (a square of half-side ``sole`` m in each frame's own x, y axes, as ``SupportPolygonLimit``'s
default; ``sole=0`` takes the frames' origins) projected on the ground plane ``z = ground``, the lowest fixed
frame's height.
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .._diffik import Model
from .._errors import InvalidParameterError

#: Half-side (m) of the square sole drawn at each fixed frame (``SupportPolygonLimit``'s default sole).
SOLE = 0.05
COM_RGB = (200, 30, 160)
POLYGON_RGB = (30, 160, 60)
COM_RADIUS = 0.03


def _names(robot: Model, names: Any, what: str) -> list[str]:
    if isinstance(names, str):
        names = [n for n in names.split(",") if n]
    if not isinstance(names, Sequence) or not all(isinstance(n, str) for n in names):
        raise InvalidParameterError(f"{what} must be a list of frame names, e.g. ['left_sole_link']")
    out = list(names)
    for n in out:
        if n not in robot.frame_names:
            raise InvalidParameterError(f"{what}: '{n}' is not a frame of '{robot.name}'; name one of frame_names")
    if len(set(out)) != len(out):
        raise InvalidParameterError(f"{what} names a frame twice: {out}")
    return out


class TaskFrames:
    """The task frames ``frames`` (each followed to a target) and the ``fixed`` frames of a whole robot.

    ``masks``: None (full poses), ``"position"`` / ``"orientation"`` / ``"pose"`` for every frame, or a dict
    {frame: mask} as ``dk.IkSolver`` takes. ``sole``: half-side (m) of each fixed frame's square sole."""

    def __init__(
        self,
        robot: Model,
        frames: Any,
        fixed: Any = None,
        masks: str | Mapping[str, Any] | None = None,
        sole: float = SOLE,
    ) -> None:
        from ..ik import IkSolver

        self.robot = robot
        self.frames = _names(robot, frames, "frames")
        if not self.frames:
            raise InvalidParameterError("frames is empty; name the frames that follow a target")
        self.fixed = _names(robot, fixed if fixed is not None else [], "fixed")
        both = set(self.frames) & set(self.fixed)
        if both:
            raise InvalidParameterError(f"{sorted(both)} both follow a target and are fixed; name each in one list")
        if isinstance(masks, str):
            masks = {f: masks for f in self.frames}
        self.masks = dict(masks or {})
        if not (np.isfinite(sole) and sole >= 0.0):
            raise InvalidParameterError(f"sole = {sole} m; give a half-side >= 0 (0: the fixed frames' origins)")
        self.sole = float(sole)
        self.solver = IkSolver(robot, frames=self.frames, fixed=self.fixed or None, masks=self.masks or None)
        self.has_com = robot.mass > 0.0

    def position_only(self, frame: str) -> bool:
        """True when ``frame``'s orientation is not a task (its gizmo then has no rings)."""
        m = self.masks.get(frame, "pose")
        return m == "position" or (not isinstance(m, str) and not any(list(m)[3:]))

    def poses(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """Each task frame's pose (4, 4) at ``q``."""
        return {f: self.robot.fk(q, f) for f in self.frames}

    def solve(self, targets: Mapping[str, np.ndarray], q: np.ndarray) -> Any:
        """Multi-target IK from ``q`` (the fixed frames held where they are at ``q``): a ``MultiIkResult``."""
        return self.solver.solve(dict(targets), q)

    def controller(self, targets: Mapping[str, np.ndarray], q: np.ndarray) -> Any:
        """The QP controller following ``targets``: a ``FrameTask`` per frame (orientation cost 0 for a position
        mask), a light posture at ``q``, the joint limits, and each fixed frame a ``FixedFrame`` (drift fed
        back, gain 0.5)."""
        from ..control import QP, FixedFrame, FrameTask, PositionLimit, PostureTask, VelocityLimit

        tasks: list[Any] = [
            FrameTask(f, orientation_cost=0.0 if self.position_only(f) else None, target=targets[f])
            for f in self.frames
        ]
        tasks.append(PostureTask(q, cost=1e-3))
        limits: list[Any] = [PositionLimit(), VelocityLimit()]
        limits += [FixedFrame(f, gain=0.5) for f in self.fixed]
        return QP(self.robot, tasks=tasks, limits=limits)

    def com(self, q: np.ndarray) -> np.ndarray | None:
        """The centre of mass (3,) at ``q``, m; None when the model has no inertials."""
        return self.robot.com(q) if self.has_com else None

    def ground(self, q: np.ndarray) -> float:
        """The ground's height (m): the lowest fixed frame's z, else 0."""
        if not self.fixed:
            return 0.0
        return float(min(self.robot.fk(q, f)[2, 3] for f in self.fixed))

    def support_points(self, q: np.ndarray) -> np.ndarray:
        """(K, 3) the fixed frames' sole corners (their origins when ``sole`` is 0) at ``q``, world frame."""
        s = self.sole
        corners = np.array([[s, s, 0.0], [-s, s, 0.0], [-s, -s, 0.0], [s, -s, 0.0]]) if s > 0 else np.zeros((1, 3))
        out = []
        for f in self.fixed:
            T = self.robot.fk(q, f)
            out.append(corners @ T[:3, :3].T + T[:3, 3])
        return np.concatenate(out) if out else np.zeros((0, 3))

    def support_polygon(self, q: np.ndarray) -> np.ndarray:
        """(K, 3) the convex hull, counter-clockwise seen from above, of the fixed frames' soles projected on the
        ground plane z = ``ground(q)``; (0, 3) without fixed frames."""
        points = self.support_points(q)
        if len(points) == 0:
            return points
        hull = convex_hull(points[:, :2])
        return np.column_stack([hull, np.full(len(hull), self.ground(q))])

    def readings(self, q: np.ndarray, targets: Mapping[str, np.ndarray]) -> dict[str, dict[str, Any]]:
        """Per task frame: ``position_error`` (m, to its target), ``manipulability``, ``near_singular`` of its
        position Jacobian (3 x nv) and ``explain``, the analysis's summary line."""
        from ..analysis import analyze

        out = {}
        for f, T in self.poses(q).items():
            rep = analyze(self.robot, q, frame=f, task="position")
            first = rep.explain().splitlines()[0]
            out[f] = {
                "position_error": float(np.linalg.norm(T[:3, 3] - targets[f][:3, 3])),
                "manipulability": float(rep.manipulability),
                "near_singular": bool(rep.near_singular),
                "explain": first.split("): ", 1)[-1],  # without the header's q
            }
        return out

    def state(self, q: np.ndarray, targets: Mapping[str, np.ndarray], status: str | None) -> dict[str, Any]:
        """The viewer's readings at ``q``: ``frames`` (``readings``), ``com``, ``com_ground`` (its projection on
        the ground plane), ``support_polygon``, ``status``; and as a viewer of one frame has them, ``tip`` (the
        first frame's pose), ``position_error`` (the largest frame's), ``manipulability`` and ``explain`` (the
        first frame's), ``near_singular`` (any frame's), ``sigma_min`` and ``condition_number`` (NaN)."""
        frames = self.readings(q, targets)
        com = self.com(q)
        ground = self.ground(q)
        polygon = self.support_polygon(q)
        first = frames[self.frames[0]]
        return {
            "tip": self.robot.fk(q, self.frames[0]),
            "position_error": max(r["position_error"] for r in frames.values()),
            "sigma_min": float("nan"),
            "manipulability": first["manipulability"],
            "condition_number": float("nan"),
            "near_singular": any(r["near_singular"] for r in frames.values()),
            "explain": first["explain"],
            "frames": frames,
            "com": com,
            "com_ground": None if com is None else np.array([com[0], com[1], ground]),
            "support_polygon": polygon,
            "com_margin": None if com is None or len(polygon) < 3 else inside_distance(polygon[:, :2], com[:2]),
            "status": status,
        }


def convex_hull(points: np.ndarray, tolerance: float = 1e-9) -> np.ndarray:
    """(H, 2) the convex hull of ``points`` (N, 2), counter-clockwise (Andrew's monotone chain, exact turns),
    then without the vertices within ``tolerance`` (m) of the line through their neighbours (the middle
    corners of two soles side by side); one point or a segment's two ends when that is all there is."""
    pts = sorted({(float(x), float(y)) for x, y in np.asarray(points, dtype=float)})
    if len(pts) <= 2:
        return np.array(pts, dtype=float).reshape(-1, 2)

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def chain(seq: list[tuple[float, float]]) -> list[tuple[float, float]]:
        out: list[tuple[float, float]] = []
        for p in seq:
            while len(out) >= 2 and cross(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out

    hull = chain(pts)[:-1] + chain(pts[::-1])[:-1]
    k = 0
    while len(hull) > 2 and k < len(hull):
        a, b, c = hull[k - 1], hull[k], hull[(k + 1) % len(hull)]
        span = float(np.hypot(c[0] - a[0], c[1] - a[1]))
        if span > 0 and abs(cross(a, b, c)) / span < tolerance:
            del hull[k]
            k = max(k - 1, 0)
        else:
            k += 1
    return np.array(hull, dtype=float)


def inside_distance(polygon: np.ndarray, p: np.ndarray) -> float:
    """The signed distance (m) from ``p`` (2,) to the edges of the convex ``polygon`` (K, 2), counter-clockwise:
    positive inside, negative outside (the largest violated edge's)."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    normals = np.column_stack([edges[:, 1], -edges[:, 0]]) / np.linalg.norm(edges, axis=1)[:, None]  # outward
    return float(-np.max(np.einsum("kj,kj->k", normals, p - polygon)))


def draw(scene: Any, com: np.ndarray | None, foot: np.ndarray | None, polygon: np.ndarray) -> dict[str, Any]:
    """The centre of mass (a sphere), its ground projection ``foot`` (a flat disc and a line down to it) and the
    support polygon (a closed line loop) in viser's ``scene``: their handles {"com", "com_ground", "com_line",
    "support_polygon"} (those drawn)."""
    out: dict[str, Any] = {}
    if com is not None and foot is not None:
        out["com"] = scene.add_icosphere("/com", radius=COM_RADIUS, color=COM_RGB, position=com, cast_shadow=False)
        out["com_ground"] = scene.add_icosphere(
            "/com_ground", radius=COM_RADIUS, color=COM_RGB, scale=(1.0, 1.0, 0.15), position=foot, cast_shadow=False
        )
        out["com_line"] = scene.add_line_segments("/com_line", np.array([[com, foot]]), COM_RGB, thickness=0.004)
    if len(polygon) >= 2:
        loop = np.stack([polygon, np.roll(polygon, -1, axis=0)], axis=1)
        out["support_polygon"] = scene.add_line_segments("/support_polygon", loop, POLYGON_RGB, thickness=0.008)
    return out


def readout_html(r: Mapping[str, Any]) -> str:
    """The panel from ``TaskFrames.state``: a line per task frame (its error in mm, its manipulability, the
    analysis's summary), red near a singularity; the centre of mass and how far inside the support polygon its
    ground projection is; the last solve's status."""
    readings, com, status, margin = r["frames"], r["com"], r["status"], r["com_margin"]
    lines = []
    for f, r in readings.items():
        colour = "#d21e1e" if r["near_singular"] else "#1a7f37"
        lines.append(
            f'<b style="color: {colour}">{html.escape(f)}</b>: {1e3 * r["position_error"]:.1f} mm, '
            f"manipulability {r['manipulability']:.3g}<br>"
            f'<span style="font-family: sans-serif">{html.escape(r["explain"])}</span>'
        )
    if com is not None:
        lines.append(f"centre of mass: ({com[0]:.3f}, {com[1]:.3f}, {com[2]:.3f}) m")
    if margin is not None:
        where = "inside" if margin >= 0 else '<b style="color: #d21e1e">outside</b>'
        lines.append(f"its ground projection {abs(1e3 * margin):.0f} mm {where} the support polygon")
    if status is not None:
        lines.append(f"last solve: {html.escape(status)}")
    body = "<br>".join(lines)
    return f'<div style="font-family: monospace; font-size: 0.8em; padding: 0 0.5em">{body}</div>'
