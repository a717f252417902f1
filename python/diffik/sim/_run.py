"""The closed loop: MuJoCo's physics stepped at its time step, a diffik controller called at ``rate``
with the measured joint values, its command sent to the actuators."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._diffik import Controller, Model, Trajectory
from .._errors import InvalidParameterError
from ._mjcf import MujocoModel, _mujoco

#: The most control steps one run logs (each keeps a few hundred bytes of arrays).
MAX_STEPS = 1e7

#: The most MuJoCo time steps one run takes, over all its control steps (a day of simulated time at 1 ms,
#: hours of wall time): a rate of 1e-300 Hz would ask for 1e303 of them.
MAX_PHYSICS_STEPS = 1e8

#: The most MuJoCo time steps between two control steps (10 s at 1 ms): a slower controller is no control
#: loop, and each of its steps would run for seconds without a way to stop.
MAX_SUBSTEPS = 1e4


@dataclass
class SimResult:
    """Every control step of a simulated run, as arrays (K steps, n joints); base frame, SI units.

    The fields of :func:`diffik.control.track`'s result, measured in MuJoCo: ``t`` (K,) s; ``q`` (K, n) the
    simulated joint values when the controller was called; ``q_dot`` (K, n) the commanded rates;
    ``pose`` (K, 4, 4) MuJoCo's pose of the controlled frame; ``desired`` (K, 4, 4); ``position_error``
    (K,) m and ``orientation_error`` (K,) rad between them; ``sigma_min``, ``manipulability``, ``scale``
    (K,) and ``status`` (K strings) from the controller. From MuJoCo, the worst over the physics steps
    since the previous control step: ``contacts`` (K,) robot-obstacle contacts, ``self_contacts`` (K,),
    ``penetration`` (K,) m (deepest contact, 0 when none), ``contact_force`` (K,) N (sum of normal
    forces), ``limit_force`` (K,) N m or N (sum of joint-limit constraint forces), and
    ``velocity`` (K, n) the simulated joint rates, ``actuator_force`` (K, n).
    """

    t: np.ndarray
    q: np.ndarray
    q_dot: np.ndarray
    pose: np.ndarray
    desired: np.ndarray
    position_error: np.ndarray
    orientation_error: np.ndarray
    sigma_min: np.ndarray
    manipulability: np.ndarray
    scale: np.ndarray
    status: list[str]
    velocity: np.ndarray
    actuator_force: np.ndarray
    contacts: np.ndarray
    self_contacts: np.ndarray
    penetration: np.ndarray
    contact_force: np.ndarray
    limit_force: np.ndarray
    timestep: float = 0.001
    rate: float = 1000.0
    sim: MujocoModel | None = field(default=None, repr=False)

    def __len__(self) -> int:
        return len(self.t)

    def summary(self) -> dict[str, float]:
        """Steps, RMS and largest position error (m), largest orientation error (rad), largest joint rate,
        contact and constraint figures."""
        return {
            "steps": len(self.t),
            "rms_position_error": float(np.sqrt(np.mean(self.position_error**2))),
            "max_position_error": float(self.position_error.max()),
            "max_orientation_error": float(self.orientation_error.max()),
            "max_joint_rate": float(np.abs(self.velocity).max()),
            "min_sigma": float(self.sigma_min.min()),
            "contact_steps": int(np.count_nonzero(self.contacts)),
            "self_contact_steps": int(np.count_nonzero(self.self_contacts)),
            "max_penetration": float(self.penetration.max()),
            "max_contact_force": float(self.contact_force.max()),
            "max_limit_force": float(self.limit_force.max()),
            "failed_steps": sum(s not in ("ok", "scaled") for s in self.status),
        }


def _rotation_angle(R: np.ndarray) -> float:
    """The angle (rad) of a rotation matrix, accurate near 0 and pi."""
    s = 0.5 * np.linalg.norm([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    c = 0.5 * (np.trace(R) - 1.0)
    return float(math.atan2(s, c))


def simulate(
    sim: MujocoModel,
    controller: Controller,
    trajectory: Trajectory,
    q0: np.ndarray,
    rate: float,
    duration: float,
    frame: str | None = None,
    progress: bool = False,
) -> SimResult:
    """Runs the loop on a built model; see :func:`diffik.sim.run`."""
    mujoco = _mujoco()
    model, robot = sim.model, sim.robot
    n, nv = robot.nq, robot.nv
    timestep = float(model.opt.timestep)
    if not (math.isfinite(rate) and rate > 0):
        raise InvalidParameterError(f"rate = {rate} Hz; give a positive control rate, e.g. 1000")
    substeps = 1.0 / (rate * timestep)
    if not (math.isfinite(substeps) and substeps <= MAX_SUBSTEPS):
        raise InvalidParameterError(
            f"rate = {rate:.3g} Hz with MuJoCo's time step {timestep} s is {substeps:.3g} time steps per control "
            f"step; at most {MAX_SUBSTEPS:g} are run between two control steps: give a rate of at least "
            f"{1.0 / (MAX_SUBSTEPS * timestep):.3g} Hz, e.g. {1.0 / timestep:g}"
        )
    if substeps < 1 - 1e-9 or abs(substeps - round(substeps)) > 1e-6:
        raise InvalidParameterError(
            f"rate = {rate} Hz with MuJoCo's time step {timestep} s: the control period must be a whole number "
            f"of time steps; use e.g. rate = {1.0 / timestep:g}, {0.5 / timestep:g} or {0.1 / timestep:g}"
        )
    substeps = int(round(substeps))
    if not (math.isfinite(duration) and duration > 0):
        raise InvalidParameterError(f"duration = {duration} s; give a positive duration")
    dt = 1.0 / rate
    if duration * rate > MAX_STEPS:
        raise InvalidParameterError(
            f"duration = {duration} s at {rate:g} Hz is {duration * rate:.3g} control steps; at most {MAX_STEPS:g} "
            "are logged: shorten the run or lower the rate"
        )
    steps = int(math.floor(duration * rate + 1e-9)) + 1
    if steps * substeps > MAX_PHYSICS_STEPS:
        raise InvalidParameterError(
            f"duration = {duration:.3g} s at {rate:g} Hz with MuJoCo's time step {timestep} s is "
            f"{steps * substeps:.3g} time steps; at most {MAX_PHYSICS_STEPS:g} are run: shorten the run"
        )
    data = mujoco.MjData(model)
    data.qpos[:] = sim.q_to_qpos(q0)
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    body = sim.frame_bodies[frame or robot.tip]
    obstacle_geoms = set(sim.obstacle_geoms)
    robot_geoms = set(sim.robot_geoms)
    limit_type = int(mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT)
    position = sim.actuator == "position"
    q_ref = np.array(q0, dtype=float)

    t_all = np.arange(steps) * dt
    desired, twists, _ = trajectory.sample(np.minimum(t_all, trajectory.duration))
    twists = np.where((t_all <= trajectory.duration)[:, None], twists, 0.0)
    log = {k: np.zeros(steps) for k in ("pe", "oe", "sig", "man", "scale", "pen", "cf", "lf")}
    contacts = np.zeros(steps, dtype=np.int64)
    self_contacts = np.zeros(steps, dtype=np.int64)
    Q = np.zeros((steps, n))
    QD, V, F = (np.zeros((steps, nv)) for _ in range(3))
    dofs = sim.actuated_dofs()
    poses = np.zeros((steps, 4, 4))
    status: list[str] = []
    force6 = np.zeros(6)

    bar = _bar(steps) if progress else None
    try:
        for k in range(steps):
            q = sim.qpos_to_q(data.qpos)
            Q[k], V[k], F[k] = q, sim.qvel_to_v(data.qpos, data.qvel), data.qfrc_actuator[dofs]
            T = np.eye(4)
            T[:3, :3] = data.xmat[body].reshape(3, 3)
            T[:3, 3] = data.xpos[body]
            poses[k] = T
            log["pe"][k] = np.linalg.norm(desired[k][:3, 3] - T[:3, 3])
            log["oe"][k] = _rotation_angle(desired[k][:3, :3].T @ T[:3, :3])
            res = controller.solve(q, desired[k], twists[k], dt=dt)
            q_dot = np.asarray(res.q_dot)
            QD[k] = q_dot
            log["sig"][k], log["man"][k], log["scale"][k] = res.sigma_min, res.manipulability, res.scale
            status.append(res.status)
            if position:
                q_ref = q_ref + dt * q_dot
                data.ctrl[0::2] = q_ref
                data.ctrl[1::2] = q_dot
            else:
                data.ctrl[:] = q_dot
            for _ in range(substeps):
                mujoco.mj_step(model, data)
                hits = selfs = 0
                deepest = total = 0.0
                for i in range(data.ncon):
                    c = data.contact[i]
                    g1, g2 = int(c.geom1), int(c.geom2)
                    if g1 in obstacle_geoms or g2 in obstacle_geoms:
                        hits += 1
                        mujoco.mj_contactForce(model, data, i, force6)
                        total += abs(force6[0])
                    elif g1 in robot_geoms and g2 in robot_geoms:
                        selfs += 1
                    deepest = max(deepest, -float(c.dist))
                contacts[k] = max(contacts[k], hits)
                self_contacts[k] = max(self_contacts[k], selfs)
                log["pen"][k] = max(log["pen"][k], deepest)
                log["cf"][k] = max(log["cf"][k], total)
                limits = data.efc_type[: data.nefc] == limit_type
                log["lf"][k] = max(log["lf"][k], float(np.abs(data.efc_force[: data.nefc][limits]).sum()))
            if bar is not None and k % 100 == 0:
                bar.update(min(100, steps - bar.n))
    finally:
        if bar is not None:
            bar.close()
    return SimResult(
        t=t_all,
        q=Q,
        q_dot=QD,
        pose=poses,
        desired=desired,
        position_error=log["pe"],
        orientation_error=log["oe"],
        sigma_min=log["sig"],
        manipulability=log["man"],
        scale=log["scale"],
        status=status,
        velocity=V,
        actuator_force=F,
        contacts=contacts,
        self_contacts=self_contacts,
        penetration=log["pen"],
        contact_force=log["cf"],
        limit_force=log["lf"],
        timestep=timestep,
        rate=float(rate),
        sim=sim,
    )


def _bar(total: int) -> Any:
    try:
        from tqdm import tqdm  # type: ignore[import-untyped]
    except ImportError:  # pragma: no cover - optional
        return None
    return tqdm(total=total, unit="step", leave=False)


def check_controller(robot: Model, controller: Controller) -> None:
    if not isinstance(controller, Controller):
        raise InvalidParameterError(
            f"controller must be a dk.control controller (CLIK, QP, ...), got {type(controller).__name__}"
        )
    if controller.robot.name != robot.name or controller.robot.nq != robot.nq:
        raise InvalidParameterError("the controller was built for another robot; build it with this one")


def replay(sim: MujocoModel, qs: Any, *, rate: float = 50.0, frame: str | None = None, target: Any = None) -> SimResult:
    """A kinematic replay: each configuration ``qs[k]`` (K, nq) set as MuJoCo's qpos (a floating base placed
    from q) and ``mj_forward`` run; no dynamics, no controller, so it is the way to show a floating-base robot.

    ``rate`` (Hz) is the rate of the rows (``t = k / rate``). ``frame`` (default: the model's tip) is the frame
    whose MuJoCo pose goes to ``pose``; ``desired`` is ``target`` (K, 4, 4) when given, else diffik's own
    ``fk`` of that frame (so ``position_error`` is MuJoCo's forward kinematics against diffik's). The result
    is a :class:`SimResult` with ``q = qs``, the rates by finite differences (``Model.difference``), MuJoCo's
    contacts at each row, and zero actuator and limit forces.
    """
    mujoco = _mujoco()
    robot, model = sim.robot, sim.model
    Q = np.asarray(qs, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != robot.nq or not np.all(np.isfinite(Q)) or len(Q) == 0:
        raise InvalidParameterError(
            f"qs must be finite configurations of shape (K, {robot.nq}) with K >= 1, got shape {Q.shape}"
        )
    if not (math.isfinite(rate) and rate > 0):
        raise InvalidParameterError(f"rate = {rate} Hz; give the positive rate of the rows, e.g. 50")
    frame = frame or robot.tip
    if frame not in sim.frame_bodies:
        raise InvalidParameterError(f"frame '{frame}' is not a frame of '{robot.name}'; name one of model.frame_names")
    body = sim.frame_bodies[frame]
    steps = len(Q)
    fk_poses = np.array([robot.fk_all(q)[robot.frame_names.index(frame)] for q in Q])
    desired = fk_poses if target is None else np.asarray(target, dtype=float)
    if desired.shape != (steps, 4, 4):
        raise InvalidParameterError(f"target must be ({steps}, 4, 4) poses, one per row of qs; got {desired.shape}")
    data = mujoco.MjData(model)
    poses = np.zeros((steps, 4, 4))
    pe, oe = np.zeros(steps), np.zeros(steps)
    contacts = np.zeros(steps, dtype=np.int64)
    self_contacts = np.zeros(steps, dtype=np.int64)
    pen = np.zeros(steps)
    obstacle_geoms, robot_geoms = set(sim.obstacle_geoms), set(sim.robot_geoms)
    for k, q in enumerate(Q):
        data.qpos[:] = sim.q_to_qpos(q)
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        T = np.eye(4)
        T[:3, :3] = data.xmat[body].reshape(3, 3)
        T[:3, 3] = data.xpos[body]
        poses[k] = T
        pe[k] = np.linalg.norm(desired[k][:3, 3] - T[:3, 3])
        oe[k] = _rotation_angle(desired[k][:3, :3].T @ T[:3, :3])
        for i in range(data.ncon):
            c = data.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if g1 in obstacle_geoms or g2 in obstacle_geoms:
                contacts[k] += 1
            elif g1 in robot_geoms and g2 in robot_geoms:
                self_contacts[k] += 1
            pen[k] = max(pen[k], -float(c.dist))
    rates = np.zeros((steps, robot.nv))
    for k in range(steps - 1):
        rates[k] = rate * robot.difference(Q[k], Q[k + 1])
    if steps > 1:
        rates[-1] = rates[-2]
    nan = np.full(steps, np.nan)
    return SimResult(
        t=np.arange(steps) / rate,
        q=Q.copy(),
        q_dot=rates,
        pose=poses,
        desired=desired,
        position_error=pe,
        orientation_error=oe,
        sigma_min=nan,
        manipulability=nan.copy(),
        scale=np.ones(steps),
        status=["replay"] * steps,
        velocity=rates.copy(),
        actuator_force=np.zeros((steps, robot.nv)),
        contacts=contacts,
        self_contacts=self_contacts,
        penetration=pen,
        contact_force=np.zeros(steps),
        limit_force=np.zeros(steps),
        timestep=float(model.opt.timestep),
        rate=float(rate),
        sim=sim,
    )
