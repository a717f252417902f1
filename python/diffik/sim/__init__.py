"""Closed-loop simulation in MuJoCo (``pip install "diffik[sim]"``): any diffik ``Model`` as an MJCF,
and a controller run against its physics.

- :func:`mujoco_model` builds the MJCF of a model (bodies, joints with their limits and axes,
  inertias, the collision model's shapes as geoms, velocity or position actuators) and compiles it;
  ``MujocoModel.fk_error(Q)`` compares MuJoCo's forward kinematics with diffik's.
- :func:`run` steps MuJoCo's physics at its time step and calls the controller at ``rate`` with the
  measured joint values; it returns a :class:`SimResult` (the arrays of ``dk.control.track`` plus
  contact and constraint forces from MuJoCo).
- :func:`qpos_to_q`, :func:`q_to_qpos`, :func:`qvel_to_v`, :func:`v_to_qvel` convert MuJoCo's state to
  diffik's and back for a model loaded by ``dk.Model.from_mjcf`` (docs/guide.md, "Loading MJCF").
- :func:`replay` sets each configuration of a path as MuJoCo's state (no dynamics): the way to show a
  floating-base robot, whose balance is not this library's to control (docs/sim.md).
- :func:`plot` draws a result (tip path, position error, joints within their limits); :func:`video`
  renders it with MuJoCo's offscreen renderer into an animated GIF.

Units are SI; poses are (4, 4) in the robot's base frame (MuJoCo's world frame). See docs/sim.md.
Importing ``diffik`` does not import MuJoCo; ``diffik.sim`` imports it when first used.
"""

from __future__ import annotations

import warnings
from os import PathLike
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._diffik import Controller, Model, Trajectory
from .._errors import InvalidParameterError
from .._mjcf_model import q_to_qpos, qpos_to_q, qvel_to_v, v_to_qvel
from ._media import plot, video
from ._mjcf import (
    ACTUATORS,
    DEFAULT_LINK_INERTIA,
    DEFAULT_LINK_MASS,
    GEOM_DENSITY,
    POSITION_FREQUENCY,
    VELOCITY_TIME_CONSTANT,
    MujocoModel,
    compile_model,
    urdf_inertials,
)
from ._run import MAX_STEPS, SimResult, check_controller, replay, simulate

__all__ = [
    "ACTUATORS",
    "DEFAULT_LINK_INERTIA",
    "DEFAULT_LINK_MASS",
    "GEOM_DENSITY",
    "MAX_STEPS",
    "POSITION_FREQUENCY",
    "VELOCITY_TIME_CONSTANT",
    "MujocoModel",
    "SimResult",
    "default_collision",
    "mujoco_model",
    "plot",
    "q_to_qpos",
    "qpos_to_q",
    "qvel_to_v",
    "replay",
    "run",
    "urdf_inertials",
    "v_to_qvel",
    "video",
]


def default_collision(robot: Model) -> Any:
    """The built-in capsule set of a built-in robot (Panda, UR5, iiwa 14), else None (no geometry)."""
    from ..collision import CollisionModel

    try:
        return CollisionModel.builtin(robot)
    except Exception:
        return None


def mujoco_model(
    robot: Model,
    collision: Any = "builtin",
    *,
    obstacles: list[tuple[str, Any, ArrayLike]] | None = None,
    actuator: str = "velocity",
    timestep: float = 0.001,
    urdf: str | PathLike[str] | None = None,
    q0: ArrayLike | None = None,
    gravity: bool = True,
) -> MujocoModel:
    """The MuJoCo model of ``robot``: its MJCF (``.xml``) and the compiled ``mujoco.MjModel`` (``.model``).

    ``collision``: a ``dk.collision.CollisionModel`` whose shapes become geoms (capsules, spheres, boxes,
    convex hulls as meshes; its obstacles as mocap bodies; its self-collision pairs as contact pairs),
    ``"builtin"`` (default) for the built-in capsule set where the robot has one, or None. ``obstacles``
    adds (name, shape, pose (4, 4)) obstacles. Robot geoms touch obstacles and, as listed in the
    collision model's pairs, each other.

    Inertias: a link's ``<inertial>`` from ``urdf`` when given; else MuJoCo's inertia of its geoms at
    ``GEOM_DENSITY`` (1000 kg/m^3); a joint with neither gets ``DEFAULT_LINK_MASS`` (0.5 kg) and
    ``DEFAULT_LINK_INERTIA`` (1e-3 kg m^2). Every body is gravity-compensated (MuJoCo's ``gravcomp``),
    as a torque-controlled arm's own controller does.

    ``actuator="velocity"``: one velocity actuator per joint, force ``kv (u - q_dot)``, ``kv`` the
    joint's diagonal inertia at ``q0`` (default: the neutral pose) over ``VELOCITY_TIME_CONSTANT``
    (5 ms), command range the joint's speed limit. ``"position"``: a position actuator ``kp (u - q)``
    and a velocity actuator ``kv (u' - q_dot)`` per joint (PD, natural frequency ``POSITION_FREQUENCY``
    100 rad/s, critically damped). Effort limits clamp the total actuator force (``actuatorfrcrange``).
    Helical joints are refused (MuJoCo has none).
    """
    if not isinstance(robot, Model):
        raise InvalidParameterError(f"robot must be a dk.Model, got {type(robot).__name__}")
    if isinstance(collision, str):
        if collision != "builtin":
            raise InvalidParameterError(f"collision = {collision!r}; give a CollisionModel, 'builtin' or None")
        collision = default_collision(robot)
    q0 = robot.neutral() if q0 is None else _configuration(robot, q0, "q0")
    return compile_model(robot, collision, actuator, timestep, urdf, q0, gravity, obstacles)


def _configuration(robot: Model, q: ArrayLike, what: str) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape != (robot.nq,) or not np.all(np.isfinite(q)):
        raise InvalidParameterError(f"{what} must be {robot.nq} finite joint values, got shape {q.shape}")
    return q


def run(
    robot: Model,
    trajectory: Trajectory,
    controller: Controller,
    *,
    rate: float = 1000.0,
    duration: float | None = None,
    obstacles: list[tuple[str, Any, ArrayLike]] | None = None,
    actuator: str = "velocity",
    q0: ArrayLike | None = None,
    collision: Any = "builtin",
    timestep: float = 0.001,
    urdf: str | PathLike[str] | None = None,
    sim: MujocoModel | None = None,
    progress: bool = False,
) -> SimResult:
    """Runs ``controller`` along ``trajectory`` against MuJoCo's physics of ``robot`` (the argument order of
    :func:`diffik.control.track`; the options are keywords).

    MuJoCo steps at ``timestep`` (s); every ``1 / rate`` s (a whole number of time steps) the controller
    is called with the simulated joint values and the trajectory's pose and twist at that time
    (held at the end after its duration), and its rates go to the actuators (``"velocity"``: as the
    velocity command; ``"position"``: integrated into the position command, the rate as the velocity
    command). ``duration`` defaults to the trajectory's. ``q0`` (n,) is the initial configuration
    (default: the IK solution of the trajectory's start pose from the neutral pose), at rest.
    ``obstacles``, ``collision``, ``timestep``, ``urdf``: as in :func:`mujoco_model`, or pass a built
    ``sim``. ``progress=True`` shows a bar (tqdm). Ctrl-C stops the run.

    >>> import numpy as np, diffik as dk
    >>> robot = dk.robots.panda()
    >>> q0 = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    >>> start = robot.fk(q0)
    >>> circle = dk.Trajectory.circle(start, start[:3, 3] + [0.0, 0.1, 0.0], [1.0, 0.0, 0.0], duration=2.0)
    >>> res = dk.sim.run(robot, circle, dk.control.QP(robot), rate=500, duration=0.2, q0=q0)
    >>> res.q.shape, bool(res.position_error.max() < 0.01)
    ((101, 7), True)
    """
    if isinstance(controller, Trajectory) and not isinstance(trajectory, Trajectory):
        # the order before this one: still taken, with a warning naming the new one
        warnings.warn(
            "dk.sim.run(robot, controller, trajectory) is the old order; pass run(robot, trajectory, controller, "
            "...), the order of dk.control.track",
            DeprecationWarning,
            stacklevel=2,
        )
        trajectory, controller = controller, trajectory
    check_controller(robot, controller)
    if not isinstance(trajectory, Trajectory):
        raise InvalidParameterError(f"trajectory must be a dk.Trajectory, got {type(trajectory).__name__}")
    if q0 is None:
        from ..ik import ik

        start = trajectory.sample(0.0)[0]
        found = ik(robot, start, robot.neutral())
        if not found.success:
            raise InvalidParameterError(
                f"no IK solution of the trajectory's start pose from the neutral pose ({found.status}); give q0"
            )
        q0 = found.q
    q0 = _configuration(robot, q0, "q0")
    if not robot.within_limits(q0):
        outside = [
            n for n, v, lo, hi in zip(robot.joint_names, q0, robot.lower, robot.upper, strict=True) if not lo <= v <= hi
        ]
        raise InvalidParameterError(
            f"q0 is outside the joint limits at {', '.join(outside)}; the simulation starts within them"
        )
    if sim is None:
        sim = mujoco_model(
            robot, collision, obstacles=obstacles, actuator=actuator, timestep=timestep, urdf=urdf, q0=q0
        )
    elif sim.robot.name != robot.name or sim.robot.nq != robot.nq:
        raise InvalidParameterError("sim was built for another robot; build it with mujoco_model(robot)")
    duration = trajectory.duration if duration is None else float(duration)
    return simulate(sim, controller, trajectory, q0, float(rate), duration, progress=progress)
