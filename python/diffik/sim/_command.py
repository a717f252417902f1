"""``diffik sim``: a circle tracked in MuJoCo by a chosen controller; a report, a plot and a short video."""

from __future__ import annotations

import pathlib
import time

import numpy as np

from .. import control, robots
from .._errors import InvalidParameterError
from ..analysis import analyze
from ._run import SimResult

#: A configuration of each arm away from singularities and limits, where the circle starts.
READY = {
    "panda": [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8],
    "ur5": [0.0, -1.9, 1.9, -1.57, -1.57, 0.0],
    "iiwa14": [0.0, 0.6, 0.0, -1.2, 0.0, 0.9, 0.0],
}

CONTROLLERS = {
    "qp": lambda robot: control.QP(robot),
    "clik": lambda robot: control.CLIK(robot),
    "transpose": lambda robot: control.JacobianTranspose(robot),
    "rmrc": lambda robot: control.ResolvedRate(robot, inverse="dls"),
}


def circle_of(robot, q0: np.ndarray, radius: float, duration: float):
    """A circle of ``radius`` (m) through the tip's pose at ``q0``, in the plane of the two directions the
    tip moves most easily there (the largest singular vectors of the position Jacobian)."""
    from .._diffik import Trajectory

    start = robot.fk(q0)
    u, _, _ = np.linalg.svd(robot.position_jacobian(q0))
    return Trajectory.circle(start, start[:3, 3] + radius * u[:, 0], u[:, 2], duration=duration)


def command(
    robot_name: str,
    controller: str = "qp",
    duration: float = 5.0,
    out: str | pathlib.Path = "diffik-sim",
    rate: float = 1000.0,
    actuator: str = "velocity",
    radius: float = 0.1,
    video: bool = True,
) -> int:
    """Runs, prints the figures, writes ``sim.png`` and ``sim.gif`` into ``out``; returns the exit status."""
    from . import run

    if controller not in CONTROLLERS:
        raise InvalidParameterError(f"unknown controller '{controller}'; choose one of {', '.join(CONTROLLERS)}")
    if not (np.isfinite(radius) and radius > 0):
        raise InvalidParameterError(f"radius = {radius} m; give a positive radius, e.g. 0.1")
    robot = robots.load(robot_name)
    q0 = np.array(READY.get(robot_name, robot.neutral()), dtype=float)
    if analyze(robot, q0, task="position").near_singular:
        raise InvalidParameterError(f"the start pose of '{robot_name}' is near a singularity; choose another robot")
    path = circle_of(robot, q0, radius, duration)
    started = time.perf_counter()
    res = run(robot, CONTROLLERS[controller](robot), path, rate=rate, q0=q0, actuator=actuator, progress=True)
    seconds = time.perf_counter() - started
    s = res.summary()
    print(f"diffik sim: {robot_name}, {controller} at {rate:g} Hz, {actuator} actuators, MuJoCo step {res.timestep} s")
    print(f"circle of radius {radius} m in {duration} s: {s['steps']} control steps, {seconds:.2f} s of wall time")
    print(f"position error (m):  RMS {s['rms_position_error']:.3e}   max {s['max_position_error']:.3e}")
    print(f"orientation error (rad):  max {s['max_orientation_error']:.3e}")
    print(f"largest joint rate: {s['max_joint_rate']:.3f} rad/s   smallest sigma: {s['min_sigma']:.4f}")
    print(f"joint-limit force: max {s['max_limit_force']:.3g}   contact steps: {s['contact_steps']}")
    within = bool(np.all(res.q >= robot.lower) and np.all(res.q <= robot.upper))
    print(f"joint limits {'held' if within else 'EXCEEDED'} in every simulated state")
    _pictures(res, pathlib.Path(out), robot_name, controller, video)
    return 0


def _pictures(res: SimResult, out: pathlib.Path, robot_name: str, controller: str, video: bool) -> None:
    from . import _media

    out.mkdir(parents=True, exist_ok=True)
    try:
        _media.plot(res, out / "sim.png", title=f"{robot_name}: {controller} in MuJoCo")
        print(f"plot: {out / 'sim.png'}")
    except ImportError as e:
        print(f"plot: not written ({e})")
    if not video:
        return
    try:
        frames = _media.video(res, out / "sim.gif")
        print(f"video: {out / 'sim.gif'} ({frames} frames, MuJoCo's offscreen renderer)")
    except Exception as e:  # the renderer needs an OpenGL context (EGL headless)
        print(f"video: not written: MuJoCo's offscreen renderer failed here ({type(e).__name__}: {e})")
