"""``diffik sim``: a circle tracked in MuJoCo by a chosen controller; a report, a plot and a short video."""

from __future__ import annotations

import pathlib
import time

import numpy as np

from .. import control
from .._errors import InvalidParameterError
from ..analysis import analyze
from ._run import SimResult

#: A configuration of each arm away from singularities and limits, where the circle starts.
READY = {
    "panda": [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8],
    "ur5": [0.0, -1.9, 1.9, -1.57, -1.57, 0.0],
    "iiwa14": [0.0, 0.6, 0.0, -1.2, 0.0, 0.9, 0.0],
    "puma560": [0.0, 0.785, -3.14, 0.0, 0.785, 0.0],
    "planar2": [0.3, 1.2],
    "planar3": [0.3, 0.8, 0.8],
    "three_link": [0.0, 0.5, 1.0],
}


#: The largest circle ``diffik sim`` draws (m): far beyond any arm's reach, and far below where the errors'
#: squares overflow (a radius of 1e300 gave "RMS inf").
MAX_RADIUS = 10.0


def _qp(robot, position_only: bool):
    if not position_only:
        return control.QP(robot)
    tasks = [control.FrameTask(position_cost=1.0, orientation_cost=0.0), control.PostureTask()]
    return control.QP(robot, tasks=tasks)


#: The controllers of ``--controller``, each given the robot and whether to control the tip's position only
#: (arms with fewer than six joints cannot hold the orientation too).
CONTROLLERS = {
    "qp": _qp,
    "clik": lambda robot, p: control.CLIK(robot, task="position" if p else "pose"),
    "transpose": lambda robot, p: control.JacobianTranspose(robot, task="position" if p else "pose"),
    "rmrc": lambda robot, p: control.ResolvedRate(robot, inverse="dls", task="position" if p else "pose"),
}


def circle_of(robot, q0: np.ndarray, radius: float, duration: float):
    """A circle of ``radius`` (m) through the tip's pose at ``q0``, in the plane of the two directions the
    tip moves most easily there (the largest singular vectors of the position Jacobian)."""
    from .._diffik import Trajectory

    start = robot.fk(q0)
    u, _, _ = np.linalg.svd(robot.position_jacobian(q0))
    return Trajectory.circle(start, start[:3, 3] + radius * u[:, 0], u[:, 2], duration=duration)


_ROWS = ("vx", "vy", "vz", "wx", "wy", "wz")


def controlled_sigma_min(robot, q: np.ndarray, q0: np.ndarray, position_only: bool) -> tuple[str, float]:
    """The smallest singular value met along ``q`` (K, n) of the Jacobian rows the controller acts on: the
    tip's position (the rows the arm can move at all: a planar arm's x and y) or its whole pose."""
    movable = np.abs(robot.jacobian(q0)).max(axis=1) > 1e-12
    flags = [bool(movable[i]) for i in range(3)] + [not position_only and bool(movable[i]) for i in range(3, 6)]
    sigma = np.asarray(analyze(robot, q, task=flags).singular_values)
    return ", ".join(r for r, f in zip(_ROWS, flags, strict=True) if f), float(sigma.min(axis=1).min())


def command(
    robot_name: str,
    controller: str = "qp",
    duration: float = 5.0,
    out: str | pathlib.Path = "diffik-sim",
    rate: float = 1000.0,
    actuator: str = "velocity",
    radius: float = 0.1,
    video: bool = True,
    base: str | None = None,
    tip: str | None = None,
) -> int:
    """Runs, prints the figures, writes ``sim.png`` and ``sim.gif`` into ``out``; returns the exit status.
    ``robot_name`` is a built-in robot or the path of a URDF file (its chain from ``base`` to ``tip``)."""
    from .. import _cli_input
    from . import run

    if controller not in CONTROLLERS:
        raise InvalidParameterError(f"unknown controller '{controller}'; choose one of {', '.join(CONTROLLERS)}")
    if not (np.isfinite(radius) and 0 < radius <= MAX_RADIUS):
        raise InvalidParameterError(
            f"radius = {radius:.3g} m; give a positive radius of at most {MAX_RADIUS:g} m (the circle starts at the "
            "tip), e.g. 0.1"
        )
    robot = _cli_input.load(robot_name, base, tip)
    if not _cli_input.is_builtin(robot_name):
        robot_name = pathlib.Path(robot_name).name
    q0 = np.array(READY.get(robot_name, robot.neutral()), dtype=float)
    report = analyze(robot, q0, task="position")
    if report.near_singular or report.rank < 2:
        raise InvalidParameterError(
            f"'{robot_name}' cannot move its tip round a circle from {np.round(q0, 3).tolist()}: its position Jacobian "
            f"there has rank {report.rank}; choose another robot"
        )
    path = circle_of(robot, q0, radius, duration)
    started = time.perf_counter()
    position_only = robot.nq < 6
    res = run(
        robot, path, CONTROLLERS[controller](robot, position_only), rate=rate, q0=q0, actuator=actuator, progress=True
    )
    seconds = time.perf_counter() - started
    s = res.summary()
    print(f"diffik sim: {robot_name}, {controller} at {rate:g} Hz, {actuator} actuators, MuJoCo step {res.timestep} s")
    print(f"circle of radius {radius} m in {duration} s: {s['steps']} control steps, {seconds:.2f} s of wall time")
    print(f"position error (m):  RMS {s['rms_position_error']:.3e}   max {s['max_position_error']:.3e}")
    if position_only:
        print(f"orientation: not controlled ({robot.nq} joints: the tip's position only)")
    else:
        print(f"orientation error (rad):  max {s['max_orientation_error']:.3e}")
    rows, sigma = controlled_sigma_min(robot, res.q, q0, position_only)
    print(f"largest joint rate: {s['max_joint_rate']:.3f} rad/s   smallest sigma ({rows}): {sigma:.3e}")
    print(f"joint-limit force: max {s['max_limit_force']:.3g}   contact steps: {s['contact_steps']}")
    within = bool(np.all(res.q >= robot.lower) and np.all(res.q <= robot.upper))
    print(f"joint limits {'held' if within else 'EXCEEDED'} in every simulated state")
    title = (
        f"{robot_name}: {controller} at {rate:g} Hz along a {radius:g} m circle in {duration:g} s, "
        f"simulated in MuJoCo ({actuator} actuators)"
    )
    _pictures(res, pathlib.Path(out), title, video)
    return 0


def _pictures(res: SimResult, out: pathlib.Path, title: str, video: bool) -> None:
    from . import _media

    out.mkdir(parents=True, exist_ok=True)
    try:
        _media.plot(res, out / "sim.png", title=title)
        print(f"plot: {out / 'sim.png'}")
    except ImportError as e:
        print(f"plot: not written ({e})")
    if not video:
        return
    try:
        frames = _media.video(res, out / "sim.gif", progress=True)
        print(f"video: {out / 'sim.gif'} ({frames} frames, MuJoCo's offscreen renderer)")
    except Exception as e:  # the renderer needs an OpenGL context (EGL headless)
        print(f"video: not written: MuJoCo's offscreen renderer failed here ({type(e).__name__}: {e})")
