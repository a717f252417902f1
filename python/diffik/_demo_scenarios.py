"""The scenarios of ``diffik demo``: each builds its path and controllers with the library's API, runs
``dk.control.track`` and keeps what the table and the figures need. No control loop is written here.

Used by :mod:`diffik.demo`; not a public module.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import _diffik, control, spatial
from .analysis import analyze
from .ik import ik

F64 = NDArray[np.float64]
# Called after each finished run with a label (the progress bar).
Tick = Callable[[str], None]

NO_SPEED_LIMIT = np.full(7, np.inf)  # the notes' controllers run without speed limits (their rates are the point)
DAMPING = 0.05  # the DLS lambda of every damped controller in the demo
GAIN = 10.0  # CLIK's K, 1/s


@dataclass
class Run:
    """One controller on one path: its ``dk.control.TrackResult`` and, with an obstacle, the clearance."""

    method: str
    log: _diffik.TrackResult
    position_only: bool = False
    clearance: F64 | None = None  # (K,) m: signed distance between the robot's capsules and the obstacle

    @property
    def summary(self) -> dict[str, float]:
        return self.log.summary()

    @property
    def collisions(self) -> int | None:
        """Steps with the robot inside the obstacle (negative clearance); None without an obstacle."""
        return None if self.clearance is None else int(np.count_nonzero(self.clearance < 0.0))

    @property
    def rate_norm(self) -> F64:
        """(K,) |q_dot| per step, rad/s."""
        return np.linalg.norm(self.log.q_dot, axis=1)


@dataclass
class Scenario:
    key: str
    title: str
    runs: dict[str, Run] = field(default_factory=dict)
    skipped: str | None = None
    data: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Setup:
    """What the Panda scenarios need of a robot."""

    q_singular: tuple[float, ...]  # a configuration a hair from a wrist singularity
    # The configuration at the start of the line through it: an IK solution found once from q_singular,
    # kept here so that the scenario does not depend on which of the redundant arm's solutions a search
    # reaches first (that follows its damping and restart schedule).
    q_line_start: tuple[float, ...]
    q_circle: tuple[float, ...]  # the start of the drift circle
    q_obstacle: tuple[float, ...]  # the start of the obstacle arc
    forearm: tuple[str, tuple[float, float, float]]  # a point on the forearm near the elbow: frame, offset (m)
    obstacle_offset: tuple[float, float, float]  # ball centre from that point's position halfway along DLS's run, m


SETUPS = {
    "panda": Setup(
        q_singular=(0.0, 0.0, 0.0, -np.pi / 2, 0.0, 3.331, 0.0),
        q_line_start=(
            -1.3527706867455074,
            -0.018213321426710387,
            1.2973722535721186,
            -1.3700443288850093,
            1.516630668248221,
            2.9426161563031497,
            -1.4873528965606087,
        ),
        q_circle=(0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8),
        q_obstacle=(-0.75, 0.16, 0.3, -1.4, -0.4, 2.1, 0.1),
        forearm=("panda_link5", (0.0, 0.0, -0.26)),  # the centre of the forearm's capsule
        obstacle_offset=(-0.06, 0.02, 0.07),
    ),
}


def _pose(rotation: F64, position: F64) -> F64:
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = position
    return T


def _command_norm(log: _diffik.TrackResult, trajectory: _diffik.Trajectory, gain: float) -> F64:
    """(K,) |x_dot_d + K e| of CLIK at each step of ``log``: the |v| of the DLS bound |q_dot| <= |v| / (2 lambda)."""
    _, twist, _ = trajectory.sample(log.t)
    R, Rd = log.pose[:, :3, :3], log.desired[:, :3, :3]
    e = np.concatenate([log.desired[:, :3, 3] - log.pose[:, :3, 3], _diffik.orientation_error(R, Rd)], axis=1)
    return np.asarray(np.linalg.norm(twist + gain * e, axis=1))


def _qp(robot: _diffik.Model, q0: F64, extra_limits: list[Any]) -> control.QP:
    """The demo's QP: the tip's pose (cost 1, K = 10/s) and a light posture task toward the start
    (cost 1e-3), within the model's position and speed limits (and ``extra_limits``)."""
    tasks = [control.FrameTask(gain=GAIN), control.PostureTask(q_ref=q0, cost=1e-3)]
    limits = [control.PositionLimit(), control.VelocityLimit(), *extra_limits]
    return control.QP(robot, tasks=tasks, limits=limits)


def singularity(robot: _diffik.Model, setup: Setup, dt: float, tick: Tick) -> Scenario:
    """1 and 5: a straight line through the wrist singularity near ``q_singular``, along its lost direction.

    ``u_min``, the left singular vector of the smallest singular value of J(q_s), is the tip twist the
    arm can barely make there; the line is ``pose(s) = (exp(0.3 s w) R_s, p_s + 0.1 s v)``, s in [-1, 1],
    ``(v, w)`` = u_min, timed by a 2 s quintic. Its sign is fixed (largest entry positive) so the path
    does not depend on the SVD routine.
    """
    sc = Scenario("singularity", "line through a wrist singularity (Panda, 2 s)")
    q_s = np.array(setup.q_singular)
    T_s = robot.fk(q_s)
    U, S, _ = np.linalg.svd(robot.jacobian(q_s))
    u = U[:, int(np.argmin(S))]
    u = u if u[np.argmax(np.abs(u))] > 0 else -u
    lin, ang = u[:3], u[3:]

    def at(s: float) -> F64:
        return _pose(spatial.exp_so3(0.3 * s * ang) @ T_s[:3, :3], T_s[:3, 3] + 0.1 * s * lin)

    start, end = at(-1.0), at(1.0)
    line = _diffik.Trajectory.line(start, end, duration=2.0)
    found = ik(robot, start, q0=np.array(setup.q_line_start))
    if not found.success:  # pragma: no cover - the built-in model and options are fixed
        raise RuntimeError(f"IK of the line's start did not converge ({found.status})")
    q0 = found.q
    controllers = {
        "CLIK pinv": control.CLIK(robot, gain=GAIN, inverse="pinv", velocity_limits=NO_SPEED_LIMIT),
        "CLIK DLS": control.CLIK(robot, gain=GAIN, inverse="dls", damping=DAMPING, velocity_limits=NO_SPEED_LIMIT),
        "CLIK adaptive": control.CLIK(
            robot, gain=GAIN, inverse="adaptive", damping=DAMPING, velocity_limits=NO_SPEED_LIMIT
        ),
        "transpose": control.JacobianTranspose(robot, gain=GAIN, velocity_limits=NO_SPEED_LIMIT),
        "QP": _qp(robot, q0, []),
    }
    for name, c in controllers.items():
        sc.runs[name] = Run(name, control.track(robot, line, c, dt, q0))
        tick(f"1 singular line: {name}")
    dls = sc.runs["CLIK DLS"]
    v = _command_norm(dls.log, line, GAIN)
    report = analyze(robot, q_s)
    # 5: the singular values of J along the line, at the configurations of the run that follows it exactly
    along = analyze(robot, sc.runs["CLIK pinv"].log.q)
    tick("5 singular values along the line")
    sc.data = {
        "q_singular": q_s,
        "sigma_singular": float(S.min()),
        "explain": report.explain().splitlines()[0],
        "start": start,
        "end": end,
        "dls_command": v,  # (K,) |v| of the DLS run
        "dls_bound": v / (2.0 * DAMPING),  # (K,) rad/s
        "damping": DAMPING,
        "desired_twist": line.sample(dls.log.t)[1],  # (K, 6)
        "singular_values": np.asarray(along.singular_values),  # (K, 6)
        "manipulability": np.asarray(along.manipulability),  # (K,)
    }
    return sc


def drift(robot: _diffik.Model, setup: Setup, dt: float, tick: Tick) -> Scenario:
    """2: resolved rate (open loop) against CLIK on a 0.1 m circle in 2 s, as examples/06_resolved_rate.py."""
    sc = Scenario("drift", "RMRC drift vs CLIK on a 0.1 m circle (Panda, 2 s)")
    q0 = np.array(setup.q_circle)
    start = robot.fk(q0)
    centre = start[:3, 3] + [0.0, 0.1, 0.0]
    circle = _diffik.Trajectory.circle(start, centre, [1.0, 0.0, 0.0], duration=2.0)
    controllers = {
        "RMRC pinv": control.ResolvedRate(robot, inverse="pinv", velocity_limits=NO_SPEED_LIMIT),
        "CLIK pinv": control.CLIK(robot, gain=GAIN, inverse="pinv", velocity_limits=NO_SPEED_LIMIT),
    }
    for name, c in controllers.items():
        sc.runs[name] = Run(name, control.track(robot, circle, c, dt, q0))
        tick(f"2 circle: {name}")
    sc.data = {"centre": centre, "axis": np.array([1.0, 0.0, 0.0]), "radius": 0.1}
    return sc


def collision_available() -> bool:
    """True when this build has the collision layer and the QP's collision limit."""
    try:
        from . import collision  # noqa: F401
    except ImportError:
        return False
    return hasattr(control, "CollisionLimit")


OBSTACLE = {"radius": 0.05, "influence": 0.10, "safety": 0.02, "gain": 0.5}


def obstacle(robot: _diffik.Model, setup: Setup, dt: float, tick: Tick) -> Scenario:
    """3: the tip sweeps a 1.2 rad arc about the base axis; a ball sits where DLS's forearm passes, near the elbow.

    DLS (pose task, no obstacle in its law) goes through it; the QP with a ``CollisionLimit`` (velocity
    damper ``d_dot >= -gain (d - safety) / (influence - safety)``) moves the arm round it.
    """
    sc = Scenario("obstacle", "a ball on the forearm's path: DLS vs QP with a collision limit (Panda, 2 s)")
    if not collision_available():
        sc.skipped = "collision limits not available in this build"
        tick("3 obstacle: skipped")
        tick("3 obstacle: skipped")
        return sc
    from . import collision

    q0 = np.array(setup.q_obstacle)
    start = robot.fk(q0)
    arc = _diffik.Trajectory.circle(start, [0.0, 0.0, start[2, 3]], [0.0, 0.0, 1.0], angle=1.2, duration=2.0)
    dls = control.track(
        robot, arc, control.CLIK(robot, gain=GAIN, damping=DAMPING, velocity_limits=NO_SPEED_LIMIT), dt, q0
    )
    frame, point = setup.forearm

    def forearm(Q: F64) -> F64:
        T = robot.fk(Q, frame=frame)
        return np.asarray(T[..., :3, :3] @ np.array(point) + T[..., :3, 3])

    ball = _pose(np.eye(3), forearm(dls.q[len(dls.q) // 2]) + np.array(setup.obstacle_offset))
    cm = collision.CollisionModel.builtin(robot)
    cm.add_obstacle("ball", collision.Sphere(OBSTACLE["radius"]), ball)
    names = cm.distances(q0).names
    ball_pairs = [i for i, (_, b) in enumerate(names) if b == "ball"]

    def clearance(Q: F64) -> F64:
        """(K,) m: the signed distance between the arm's capsules and the ball at each q."""
        return np.array([cm.distances(q).distance[ball_pairs].min() for q in Q])

    def witness(q: F64) -> F64:
        """(2, 3): the closest points of the arm's capsules and of the ball at q."""
        d = cm.distances(q)
        i = ball_pairs[int(np.argmin(d.distance[ball_pairs]))]
        return np.array([d.points_a[i], d.points_b[i]])

    dls_clearance = clearance(dls.q)
    sc.runs["CLIK DLS"] = Run("CLIK DLS", dls, clearance=dls_clearance)
    tick("3 obstacle: CLIK DLS")
    limit = control.CollisionLimit(
        cm, influence=OBSTACLE["influence"], safety=OBSTACLE["safety"], gain=OBSTACLE["gain"]
    )
    log = control.track(robot, arc, _qp(robot, q0, [limit]), dt, q0)
    sc.runs["QP"] = Run("QP", log, clearance=clearance(log.q))
    tick("3 obstacle: QP")
    closest = int(np.argmin(dls_clearance))
    sc.data = {
        "ball": ball[:3, 3],
        **OBSTACLE,
        "closest": closest,  # the step where DLS goes deepest into the ball
        # (K, 2, 3) per run: the closest points of the arm's capsules and of the ball at every step
        "witness": {name: np.array([witness(q) for q in r.log.q]) for name, r in sc.runs.items()},
    }
    return sc


PLANAR_TASK = [True, True, False, False, False, False]


def planar(dt: float, tick: Tick) -> Scenario:
    """4: the planar 3-link arm under 2-D position CLIK along a line toward the edge of its reach."""
    sc = Scenario("planar", "planar 3-link arm, 2-D position CLIK along a line")
    arm = _diffik.robot("planar3", [1.0, 1.0, 1.0])
    q0 = np.array([0.3, 1.2, 0.9])
    start = arm.fk(q0)
    end = start.copy()
    end[:3, 3] = [2.85, 0.6, 0.0]
    line = _diffik.Trajectory.line(start, end, duration=2.0)
    ctrl = control.CLIK(arm, gain=GAIN, damping=DAMPING, task=PLANAR_TASK)
    log = control.track(arm, line, ctrl, dt, q0)
    sc.runs["CLIK DLS"] = Run("CLIK DLS", log, position_only=True)
    tick("4 planar arm")
    picks = np.linspace(0, len(log.q) - 1, 6).round().astype(int)
    frames = ["base", "link1", "link2", "link3"]
    joints = []  # (4, 2) joint positions per pick
    ellipses = []  # (2, 2) J_xy J_xy^T per pick
    for k in picks:
        poses = dict(zip(arm.frame_names, arm.fk_all(log.q[k]), strict=True))
        joints.append(np.array([poses[f][:2, 3] for f in frames]))
        J = arm.jacobian(log.q[k])[:2]
        ellipses.append(J @ J.T)
    report = analyze(arm, log.q, task=PLANAR_TASK)
    sc.data = {
        "picks": picks,
        "joints": np.array(joints),
        "ellipses": np.array(ellipses),
        "reach": 3.0,
        "singular_values": np.asarray(report.singular_values),  # (K, 2)
        "manipulability": np.asarray(report.manipulability),
    }
    return sc
