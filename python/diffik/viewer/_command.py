"""``diffik view``: the viewer of a built-in robot or a URDF file, served until Ctrl-C."""

from __future__ import annotations

import pathlib
import sys
import time
from typing import Any, Literal

import numpy as np

from .._diffik import Model
from .._errors import DiffikError, InvalidParameterError
from . import Viewer, check_port


def load(
    source: str,
    base: str | None = None,
    tip: str | None = None,
    package_dirs: list[str] | None = None,
    floating_base: Literal["free", "planar"] | None = None,
) -> tuple[Model, Any, Any, str]:
    """A built-in robot by name, or a URDF file: ``(robot, collision, visuals, description)``. A URDF is its
    whole tree (the chain ``base`` -> ``tip`` when a tip is given; on a ``floating_base`` "free" or "planar"
    as in ``Model.from_urdf``), drawn from its visual meshes when every one of its links' is found and
    readable, else its collision geometry, else sticks; ``description`` says which."""
    from .. import robots
    from ..collision import CollisionModel
    from ._meshes import urdf_visuals

    path = pathlib.Path(source)
    if not path.suffix.lower() == ".urdf" and source in robots.names():
        return robots.load(source), "builtin", None, f"the built-in {source}"
    if not path.is_file():
        raise InvalidParameterError(
            f"'{source}' is neither a built-in robot ({', '.join(robots.names())}) nor a URDF file"
        )
    robot = Model.from_urdf(str(path), base=base, tip=tip, floating_base=floating_base)
    dirs = package_dirs or [str(p) for p in list(path.resolve().parents)[:6]]
    collision, note = None, "no collision elements"
    try:
        collision = CollisionModel(robot, urdf=path, package_dirs=dirs)
        if not collision.geometry_names:
            collision = None
    except DiffikError as e:
        note = f"collision geometry not loaded: {e}"
    visuals = urdf_visuals(robot, path, dirs)
    if visuals:
        return robot, collision, visuals, f"{path.name} with its visual meshes"
    if collision is not None:
        return robot, collision, None, f"{path.name} with its collision geometry"
    return robot, None, None, f"{path.name} ({note}; drawn as sticks)"


def command(
    source: str,
    port: int = 8080,
    host: str = "127.0.0.1",
    controller: str = "ik",
    base: str | None = None,
    tip: str | None = None,
    package_dirs: list[str] | None = None,
    floating_base: Literal["free", "planar"] | None = None,
    frames: list[str] | None = None,
    fixed: list[str] | None = None,
) -> int:
    """``diffik view``: serves until Ctrl-C. ``frames``: several frames following targets at once, ``fixed``
    frames held (on a free-flyer the base is first raised so that the lowest fixed frame stands on z = 0)."""
    check_port(port)
    robot, collision, visuals, what = load(source, base, tip, package_dirs, floating_base)
    q0 = on_the_ground(robot, fixed or []) if frames else None
    viewer = Viewer(
        robot, collision, host=host, port=port, follow=controller, visuals=visuals, frames=frames, fixed=fixed, q0=q0
    )
    if frames:
        held = f", {', '.join(fixed)} fixed" if fixed else ""
        print(f"diffik view: {what}, {', '.join(frames)} following their targets by {controller}{held}")
    elif viewer.following:
        print(f"diffik view: {what}, following the target by {controller}")
    else:
        print(f"diffik view: {what}, {len(robot.joint_names)} joints; {viewer.note}")
    print(f"open {viewer.url} in a browser (Ctrl-C stops)", flush=True)
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        if sys.stdout.isatty():
            print()  # the terminal's ^C is left without a line end
    finally:
        viewer.close()  # viser says "(viser) Server stopped" here, on a line of its own
    print("diffik view: stopped", flush=True)
    return 0


def on_the_ground(robot: Model, fixed: list[str]) -> np.ndarray:
    """The neutral configuration, on a free-flyer raised (or lowered) so that the lowest of the ``fixed`` frames
    is at z = 0; else the neutral configuration itself."""
    q = robot.neutral()
    names = [n for n in fixed if n in robot.frame_names]
    if names and robot.joint_kinds and robot.joint_kinds[0] == "free-flyer":
        i = robot.idx_q(robot.joint_names[0])
        q[i + 2] -= min(robot.fk(q, n)[2, 3] for n in names)
    return q
