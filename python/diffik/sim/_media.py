"""Pictures of a simulated run: a plot of its tracking (matplotlib) and a short animation from MuJoCo's
offscreen renderer (an animated GIF written with Pillow)."""

from __future__ import annotations

import pathlib
from typing import Any

import numpy as np

from ._mjcf import _mujoco
from ._run import SimResult


def plot(res: SimResult, path: str | pathlib.Path | None = None, title: str | None = None) -> Any:
    """Three panels: the tip's path (desired and simulated, projected on the plane of the largest motion), the
    position error (mm) against time, and each joint's place within its limits (0 = lower, 1 = upper).
    Saves a PNG to ``path`` when given; returns the matplotlib figure."""
    from ..plots import _pyplot

    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13.0, 4.8), dpi=100)
    p, d = res.pose[:, :3, 3], res.desired[:, :3, 3]
    a, b = np.argsort(np.ptp(d, axis=0))[::-1][:2]
    names = "xyz"
    ax = axes[0]
    ax.plot(d[:, a], d[:, b], "--", color="0.4", lw=1.5, label="desired")
    ax.plot(p[:, a], p[:, b], color="tab:orange", lw=1.5, label="simulated (MuJoCo)")
    ax.set_xlabel(f"{names[a]} (m)")
    ax.set_ylabel(f"{names[b]} (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("tip path")
    ax.legend(fontsize=8)
    ax = axes[1]
    ax.plot(res.t, 1e3 * res.position_error, color="tab:orange")
    if res.contacts.any():
        ax.fill_between(res.t, 0, 1e3 * res.position_error.max(), where=res.contacts > 0, color="tab:red", alpha=0.2)
        ax.plot([], [], color="tab:red", alpha=0.3, lw=6, label="in contact with an obstacle")
        ax.legend(fontsize=8)
    rms = 1e3 * float(np.sqrt(np.mean(res.position_error**2)))
    ax.set_title(f"position error (RMS {rms:.2f} mm)")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("mm")
    ax = axes[2]
    robot = res.sim.robot if res.sim is not None else None
    if robot is not None:
        lo, hi = robot.lower, robot.upper
        finite = np.isfinite(lo) & np.isfinite(hi)
        for i in np.flatnonzero(finite):
            ax.plot(res.t, (res.q[:, i] - lo[i]) / (hi[i] - lo[i]), lw=1.2, label=robot.joint_names[i])
        if finite.any():
            ax.axhline(0.0, color="k", lw=0.8)
            ax.axhline(1.0, color="k", lw=0.8)
            _joint_legend(ax, robot.nq)
            ax.set_title("joints within their limits")
            ax.set_ylabel("(q - lower) / (upper - lower)")
        else:  # continuous joints: their values
            for j in range(robot.nq):
                ax.plot(res.t, res.q[:, j], lw=1.2, label=robot.joint_names[j])
            _joint_legend(ax, robot.nq)
            ax.set_title("joint values (no limits)")
            ax.set_ylabel("rad or m")
    ax.set_xlabel("t (s)")
    fig.suptitle(title or "closed loop in MuJoCo")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path)
    return fig


def _joint_legend(ax: Any, n: int) -> None:
    """The joints' legend under the panel, in a readable size (inside it would hide the curves)."""
    ax.legend(fontsize=8, ncol=min(4, n), loc="upper center", bbox_to_anchor=(0.5, -0.15), frameon=False)


#: Frames per second of ``diffik sim``'s GIF: 15 keep the motion smooth at a third fewer frames than 25.
FPS = 15


def video(
    res: SimResult,
    path: str | pathlib.Path,
    fps: int = FPS,
    size: tuple[int, int] = (480, 360),
    camera: dict[str, Any] | None = None,
    progress: bool = False,
) -> int:
    """Renders the simulated states at ``fps`` frames per second with MuJoCo's offscreen renderer into an
    animated GIF at ``path``, with the desired tip path drawn in blue; returns the number of frames. Headless
    machines need ``MUJOCO_GL=egl`` (set before MuJoCo is imported; ``diffik sim`` does). Shadows and reflections are off: with a software renderer they cost two thirds of each frame.
    ``camera``: MuJoCo free-camera settings (``lookat``, ``distance``, ``azimuth``, ``elevation``).
    ``progress`` shows a bar (tqdm) on stderr."""
    from PIL import Image

    mujoco = _mujoco()
    if res.sim is None:
        raise ValueError("this result has no MuJoCo model to render")
    model = res.sim.model
    data = mujoco.MjData(model)
    width, height = size
    cam = mujoco.MjvCamera()
    settings = {"lookat": [0.3, 0.0, 0.4], "distance": 1.9, "azimuth": 140.0, "elevation": -20.0, **(camera or {})}
    cam.lookat[:] = settings["lookat"]
    cam.distance, cam.azimuth, cam.elevation = settings["distance"], settings["azimuth"], settings["elevation"]
    every = max(1, int(round(res.rate / fps)))
    steps = range(0, len(res.t), every)
    desired = res.desired[:, :3, 3]
    path_points = desired[np.linspace(0, len(desired) - 1, min(len(desired), 60)).astype(int)]
    bar = _bar(len(steps)) if progress else None
    frames = []
    renderer = mujoco.Renderer(model, height, width)
    try:
        for k in steps:
            data.qpos[:] = res.sim.q_to_qpos(res.q[k])  # quaternions reordered, mimic joints placed
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=cam)
            scene = renderer.scene
            scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            _draw_path(mujoco, scene, path_points)
            frames.append(Image.fromarray(renderer.render()))
            if bar is not None:
                bar.update(1)
    finally:
        renderer.close()
        if bar is not None:
            bar.close()
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=int(1000 / fps), loop=0)
    return len(frames)


def _draw_path(mujoco: Any, scene: Any, points: np.ndarray) -> None:
    """Adds the desired tip path to ``scene``: blue lines (two pixels wide; lines cost little to draw)."""
    for a, b in zip(points[:-1], points[1:], strict=True):
        if scene.ngeom >= scene.maxgeom:
            return
        geom = scene.geoms[scene.ngeom]
        scene.ngeom += 1
        rgba = np.array([0.1, 0.35, 0.95, 1.0], dtype=np.float32)
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), rgba)
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_LINE, 2.0, a, b)


def _bar(total: int) -> Any:
    try:
        from tqdm import tqdm  # type: ignore[import-untyped,unused-ignore]
    except ImportError:  # pragma: no cover - optional
        return None
    return tqdm(total=total, desc="video", unit="frame", leave=False)
