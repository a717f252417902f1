"""The viewer's panel and sliders: why a model cannot follow a target, the joint sliders' slots, the base's
yaw, and the readouts' HTML."""

from __future__ import annotations

import html
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._diffik import Model
from .._errors import DiffikError, InvalidParameterError
from ._meshes import rotation_from_wxyz as _rotation

#: Range (m) of the sliders of a floating base's position.
BASE_RANGE = 2.0


def check_port(port: Any) -> int:
    """``port`` as a TCP port number (0 to 65535; 0 lets the system choose), or InvalidParameterError: checked
    before a server or a thread starts (viser searches upward from a port it cannot bind, so a port of -1
    would never return)."""
    if isinstance(port, (bool, np.bool_)) or not isinstance(port, (int, np.integer)) or not 0 <= port <= 65535:
        shown = repr(port) if len(repr(port)) <= 40 else repr(port)[:40] + "..."
        raise InvalidParameterError(f"port = {shown}; give a TCP port number from 0 to 65535, e.g. 8080")
    return int(port)


def follow_note(robot: Model) -> str | None:
    """Why ``robot`` cannot follow a target (None when it can): IK and the controllers take models whose
    joints each have one value, and a frame to place."""
    if not robot.has_one_value_joints:
        kinds = sorted({k for k in robot.joint_kinds if k not in ("revolute", "continuous", "prismatic", "helical")})
        what = f"a {' and a '.join(kinds)} joint" if kinds else "mimic joints"
        return (
            f"following a target needs a model whose joints each have one value, and this one has {what}; the "
            "sliders move it. To follow a target, load it with a fixed base (and mimic=False) and name a frame "
            "(frame=..., diffik view --tip LINK)"
        )
    try:
        robot.fk(robot.neutral())
    except DiffikError:
        return (
            "this tree has several end frames: following a target needs a frame, so name it (frame=..., "
            "diffik view --tip LINK); the sliders move every joint"
        )
    return None


def slots(robot: Model) -> list[tuple[str, str, int, float, float]]:
    """The sliders: (label, "value" or "yaw", index into q, min, max), in q's order; none for a mimic joint
    (its master's moves it) or a spherical joint."""
    out: list[tuple[str, str, int, float, float]] = []
    seen: set[int] = set()
    for name, kind in zip(robot.joint_names, robot.joint_kinds, strict=True):
        i = robot.idx_q(name)
        if i in seen:
            continue
        seen.add(i)
        if kind == "free-flyer":
            out += [(f"{name} {a} (m)", "value", i + k, -BASE_RANGE, BASE_RANGE) for k, a in enumerate("xyz")]
            out.append((f"{name} yaw (rad)", "yaw", i + 3, -np.pi, np.pi))
        elif kind == "planar":
            out += [(f"{name} {a} (m)", "value", i + k, -BASE_RANGE, BASE_RANGE) for k, a in enumerate("xy")]
            out.append((f"{name} yaw (rad)", "value", i + 2, -np.pi, np.pi))
        elif kind != "spherical":
            lo, hi = robot.lower[i], robot.upper[i]
            wide = 1.0 if kind == "prismatic" else np.pi
            out.append((name, "value", i, lo if np.isfinite(lo) else -wide, hi if np.isfinite(hi) else wide))
    return out


def quat_matrix(xyzw: np.ndarray) -> np.ndarray:
    x, y, z, w = xyzw
    return _rotation(np.array([w, x, y, z]))


def yaw_of(xyzw: np.ndarray) -> float:
    """The yaw (rad) of a quaternion (x, y, z, w): the heading of its x axis in the world's x-y plane."""
    R = quat_matrix(np.asarray(xyzw, dtype=float))
    return float(np.arctan2(R[1, 0], R[0, 0]))


def yaw(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def note_html(note: str) -> str:
    return (
        '<div style="font-family: sans-serif; font-size: 0.8em; padding: 0 0.5em; color: #8a5a00">'
        f"{html.escape(note)}</div>"
    )


def readout_html(r: dict[str, Any]) -> str:
    colour = "#d21e1e" if r["near_singular"] else "#1a7f37"
    word = "near a singularity" if r["near_singular"] else "regular"
    explain = html.escape(r["explain"]).replace("\n", "<br>")
    return (
        f'<div style="font-family: monospace; font-size: 0.8em; padding: 0 0.5em">'
        f'<b style="color: {colour}">{word}</b><br>'
        f'sigma_min: <span style="color: {colour}">{r["sigma_min"]:.4f}</span><br>'
        f"manipulability: {r['manipulability']:.4g}<br>"
        f"condition number: {r['condition_number']:.4g}<br>"
        f"tip to target: {1e3 * r['position_error']:.1f} mm<br>"
        f'<div style="font-family: sans-serif; margin-top: 0.4em">{explain}</div></div>'
    )


def pose(pose: ArrayLike) -> np.ndarray:
    """``pose`` as a finite (4, 4) array, or InvalidParameterError."""
    T = np.asarray(pose, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InvalidParameterError("the target must be a finite (4, 4) pose")
    return T


def camera(robot: Model, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The first view (look-at point, camera position): from the front right, above, at a distance that shows
    the whole reach (for a tree or a floating base, the box of its frames at ``q``)."""
    try:
        centre, radius = robot.reach()
    except DiffikError:
        points = robot.fk_all(q)[:, :3, 3]
        lo, hi = points.min(axis=0), points.max(axis=0)
        centre, radius = 0.5 * (lo + hi), max(0.5 * float(np.linalg.norm(hi - lo)), 0.3)
    look = np.asarray(centre, dtype=float) * [1.0, 1.0, 0.6]
    return look, look + 1.5 * max(radius, 0.3) * np.array([0.9, 0.75, 0.55])
