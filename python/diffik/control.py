"""Cartesian control: the lecture notes' loop ``desired pose -> error -> J# -> joint rates -> integrate``.

Every controller is built once and stepped many times (nothing is allocated per step in Rust):

- ``ResolvedRate(robot)``: ``q_dot = J# x_dot_d``, open loop; its Euler-integrated pose drifts.
- ``CLIK(robot)``: ``q_dot = J# (x_dot_d + K e)``, ``e = [p_d - p; e_o]``: the error decays as ``exp(-K t)``.
- ``JacobianTranspose(robot)``: ``q_dot = alpha J^T (x_dot_d + K e)``, no inverse at all.

``step(q, target, target_twist=None, *, dt)`` returns the rates (n,) over the control period ``dt``
(s, required); ``solve(...)`` the full ``ControlResult``. ``track(robot, trajectory, controller, dt, q0)``
runs a whole path. Units are SI; twists are ``[v; w]`` in base axes; poses (4, 4) in the base frame.

With ``q`` of shape (N, n), ``step`` steps N robots at once (parallel environments) and returns (N, n):
the first such call makes N copies of the controller in its current state, one per robot, and every
later call steps row ``r`` with copy ``r``, so each robot keeps its own previous rates, plan and solver
state, exactly as N controllers stepped one by one. A call with another N raises
``InvalidParameterError``: ``reset_batch()`` forgets the copies (the next batched call starts a batch
of any size), ``reset_batch(rows)`` starts those robots over from the controller's state;
``batch_size`` is N (0 before the first batched call). Settings (``set_obstacle_pose``,
``set_task_target``, ``set_reference``, ...) apply to the controller and to every copy. Single steps
(``q`` of shape (n,)), ``solve`` and ``track`` use the controller itself, not the copies.

Options (keywords; each class takes those its law uses and refuses the others by name):

==================  =========================================================================
``gain``            ``K`` (1/s), a number or (6,); default 10. Keep ``K dt`` well below 1.
``inverse``         ``"pinv"`` (default of ResolvedRate), ``"dls"`` (default), ``"adaptive"``,
                    ``"selective"``, ``"weighted"``
``damping``         DLS ``lambda`` (default 0.05), or the largest damping of ``"adaptive"``
``threshold``       ``sigma_min`` below which ``"adaptive"`` damps (default 0.05)
``joint_weights``   (n,) weights of ``"weighted"``: heavier joints move less
``alpha``           fixed step of the transpose law; default: the best step along ``J^T v``
``task``            ``"pose"`` (default), ``"position"``, ``"orientation"``, or six booleans
``error``           orientation error: ``"axis_angle"`` (default), ``"quaternion"``, ``"zyz"``, ``"rpy"``
``velocity_limits`` (n,) joint speed limits; default the model's. Rates above them are scaled down
                    uniformly, so the tip keeps its direction (``ControlResult.scale``).
``nullspace``       list of ``NullspaceTask``: secondary objectives through ``I - J^+ J``
==================  =========================================================================

>>> import numpy as np, diffik as dk
>>> robot = dk.robots.panda()
>>> ctrl = dk.control.CLIK(robot, gain=5.0)
>>> q = robot.neutral()
>>> target = robot.fk(q)
>>> target[0, 3] += 0.01                       # 1 cm ahead
>>> q_dot = ctrl.step(q, target, dt=0.01)
>>> q_dot.shape
(7,)
>>> bool(np.allclose(robot.jacobian(q)[:3] @ q_dot, [0.05, 0, 0], atol=1e-3))   # K e = 5 * 0.01 m
True
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from . import _diffik
from ._diffik import (
    AccelerationLimit,
    CollisionLimit,
    ComTask,
    Controller,
    ControlResult,
    DampingTask,
    FixedFrame,
    FrameTask,
    ManipulabilityTask,
    NullspaceTask,
    PositionLimit,
    PostureTask,
    RelativeFrameTask,
    SupportPolygonLimit,
    TrackResult,
    VelocityLimit,
)

__all__ = [
    "MPC",
    "MPCPlan",
    "REAL_TIME_MAX_ITERATIONS",
    "QP",
    "AccelerationLimit",
    "CollisionLimit",
    "ComTask",
    "DampingTask",
    "FixedFrame",
    "FrameTask",
    "ManipulabilityTask",
    "PositionLimit",
    "PostureTask",
    "RelativeFrameTask",
    "SupportPolygonLimit",
    "VelocityLimit",
    "CLIK",
    "ControlResult",
    "Controller",
    "JacobianTranspose",
    "NullspaceTask",
    "ResolvedRate",
    "TaskPriority",
    "TrackResult",
    "track",
]


def _given(**options: Any) -> dict[str, Any]:
    """The options the caller set (None means: the default)."""
    return {k: v for k, v in options.items() if v is not None}


class ResolvedRate(Controller):
    """Open-loop resolved-rate control ``q_dot = J# x_dot_d`` of ``frame`` (default: the tip).

    Integrated with Euler steps, the pose drifts from the path (the notes' reason for CLIK).
    """

    def __new__(
        cls,
        robot: _diffik.Model,
        frame: str | None = None,
        *,
        inverse: str | None = None,
        damping: float | None = None,
        threshold: float | None = None,
        joint_weights: ArrayLike | None = None,
        task: Any = None,
        velocity_limits: ArrayLike | None = None,
        nullspace: list[NullspaceTask] | None = None,
    ) -> ResolvedRate:
        options = _given(
            inverse=inverse,
            damping=damping,
            threshold=threshold,
            joint_weights=joint_weights,
            task=task,
            velocity_limits=velocity_limits,
            nullspace=nullspace,
        )
        return super().__new__(cls, "resolved_rate", robot, frame, options)


class CLIK(Controller):
    """Closed-loop inverse kinematics ``q_dot = J# (x_dot_d + K e)`` of ``frame`` (default: the tip)."""

    def __new__(
        cls,
        robot: _diffik.Model,
        frame: str | None = None,
        *,
        gain: float | ArrayLike | None = None,
        inverse: str | None = None,
        damping: float | None = None,
        threshold: float | None = None,
        joint_weights: ArrayLike | None = None,
        task: Any = None,
        error: str | None = None,
        velocity_limits: ArrayLike | None = None,
        nullspace: list[NullspaceTask] | None = None,
    ) -> CLIK:
        options = _given(
            gain=gain,
            inverse=inverse,
            damping=damping,
            threshold=threshold,
            joint_weights=joint_weights,
            task=task,
            error=error,
            velocity_limits=velocity_limits,
            nullspace=nullspace,
        )
        return super().__new__(cls, "clik", robot, frame, options)


class JacobianTranspose(Controller):
    """Jacobian-transpose control ``q_dot = alpha J^T (x_dot_d + K e)`` of ``frame``.

    With ``alpha=None`` each step takes ``alpha = (v . J J^T v) / |J J^T v|^2``: the rate along ``J^T v``
    whose tip velocity is closest to ``v``. At a fixed target ``d/dt |e|^2 / 2 = -alpha |J^T K e|^2 <= 0``
    for a scalar gain, so the error never grows; the tip path is curved, not the straight line of
    the pseudo-inverse.
    """

    def __new__(
        cls,
        robot: _diffik.Model,
        frame: str | None = None,
        *,
        gain: float | ArrayLike | None = None,
        alpha: float | None = None,
        task: Any = None,
        error: str | None = None,
        velocity_limits: ArrayLike | None = None,
        nullspace: list[NullspaceTask] | None = None,
    ) -> JacobianTranspose:
        options = _given(
            gain=gain, alpha=alpha, task=task, error=error, velocity_limits=velocity_limits, nullspace=nullspace
        )
        return super().__new__(cls, "transpose", robot, frame, options)


class QP(Controller):
    """The QP controller: the rates that best meet weighted ``tasks`` within hard ``limits``.

    ``QP(robot)`` alone is the safe default: ``FrameTask()`` on the tip (cost 1, gain 10/s), a light
    ``PostureTask()`` toward the neutral pose, and the model's ``PositionLimit()`` and ``VelocityLimit()``.
    ``tasks`` is a list (one level) or a list of lists (priority levels, highest first: a lower level
    cannot change the task velocities of a higher one). ``step(q, target, ...)`` sets the first
    ``FrameTask``'s target. ``damping`` (default 1e-6) weights ``|q_dot|^2`` in every level. A step whose
    hard limits conflict (an acceleration limit against braking at a position limit) reports
    ``status == "infeasible"`` and returns the safe rates that violate the acceleration limit least.
    A ``CollisionLimit(collision_model, influence, safety, gain)`` in ``limits`` adds velocity dampers
    for every pair closer than ``influence``; move its obstacles with ``set_obstacle_pose(name, pose)``.

    Whole robots (floating bases, mimic and ball joints) are taken: the rates are the velocity ``v``
    (nv,) (a free-flyer's ``[v; w]`` of its body in its own axes, as Pinocchio's), ``q`` is (nq,) and
    moves by ``robot.integrate(q, v * dt)``. ``ComTask``, ``RelativeFrameTask`` and
    ``PostureTask(joints=[...])`` are tasks of their own; ``FixedFrame(frame, mask=None)`` (a contact:
    the frame's twist is zero, kept in every status) and ``SupportPolygonLimit(frames, margin)`` are
    limits. Tasks built with ``target=`` (or retargeted with ``task.set_target(...)``, which every QP
    built from that task object picks up at its next step) need no target in ``step(q, dt=...)``;
    ``set_task_target(name, target)`` retargets one task of this QP by its frame name, ``"com"`` or
    ``"posture"``. See docs/wholebody.md.
    """

    def __new__(
        cls,
        robot: _diffik.Model,
        tasks: list[Any] | None = None,
        limits: list[Any] | None = None,
        damping: float | None = None,
    ) -> QP:
        return super().__new__(cls, "qp", robot, None, _given(tasks=tasks, limits=limits, damping=damping))


class MPCPlan(NamedTuple):
    """The plan of an MPC's last step: ``q`` (N+1, n) from the measured ``q_0``, the rates ``u``
    (N, n), the controlled frame's predicted positions ``tip`` (N+1, 3) (forward kinematics at each
    ``q_k``), and the horizon's step ``dt`` (s)."""

    q: np.ndarray
    u: np.ndarray
    tip: np.ndarray
    dt: float


#: ``MPC(max_iterations=...)`` for a step of the Panda at horizon 20 within 1 ms (docs/benchmarks.md).
REAL_TIME_MAX_ITERATIONS = 8


class MPC(Controller):
    """Receding-horizon kinematic MPC: the rates of the next ``horizon`` steps of ``dt`` (s) that best
    follow the target over the whole horizon within every limit at every step; the first rates are
    applied.

    The model is ``q_{k+1} = q_k + dt u_k`` (rates as inputs, as the QP's variables): the position
    limits hold at every predicted ``q_k``, the speed limits on every ``u_k``, an
    ``AccelerationLimit`` as ``|u_k - u_{k-1}| <= a dt``, and a ``CollisionLimit`` as
    ``d + J_d (q_k - qbar_k) >= safety`` at every predicted configuration for the pairs within
    ``influence``. ``tasks`` is one list (``FrameTask``, ``PostureTask``, ...) weighed at every step as
    position-level residuals (their gains are not used; the first ``FrameTask`` follows the target);
    ``MPC(robot)`` takes ``FrameTask()`` on the tip and ``PostureTask(cost=1e-6)``. ``input_cost``
    (default 1e-5) weighs ``|u_k|^2``, ``rate_cost`` (1e-6) ``|u_k - u_{k-1}|^2``, ``terminal_weight``
    (10) the last step; ``clearance_cost`` (default 0, none; needs a ``CollisionLimit``) weighs
    ``(influence - d)^2`` (m^-2, against m^2 of tip error) for every pair within the influence distance
    at every predicted configuration, so that the plan moves away from an obstacle as soon as the
    horizon sees it coming (0.1-0.3 on the Panda; docs/control.md). One QP per step, linearised along the shifted previous plan (real-time
    iteration); ``iterations > 1`` re-linearises (SQP). ``solver="banded"`` solves each QP over the
    predicted configurations with the band interior-point solver (a step costs O(N)); ``"dense"``
    condenses it to the rates and uses the active-set solver (O(N^3), faster for short horizons);
    ``"auto"`` (default) takes the dense one below 8 steps and the band one from there. Both solve the
    same problem, and a step the band solver cannot solve goes to the dense one's elastic mode;
    ``last_qp()`` returns the band solver's last QP as arrays.

    ``step(q, target, target_twist=None, *, dt)`` moves the reference on with the target's twist;
    ``set_reference(trajectory, t0=0.0)`` previews a ``Trajectory`` instead (the horizon sees corners
    and stops coming). Build it with the control period as ``dt``: a step with another ``dt``
    (relative 1e-9) raises ``InvalidParameterError``, since the plan's speed and acceleration limits
    hold at steps of its own ``dt`` only. ``plan`` is the last ``MPCPlan``.
    """

    def __new__(
        cls,
        robot: _diffik.Model,
        tasks: list[Any] | None = None,
        limits: list[Any] | None = None,
        horizon: int = 20,
        dt: float = 0.01,
        input_cost: float | None = None,
        rate_cost: float | None = None,
        terminal_weight: float | None = None,
        clearance_cost: float | None = None,
        iterations: int = 1,
        solver: str = "auto",
        max_iterations: int | None = None,
    ) -> MPC:
        options = _given(
            tasks=tasks,
            limits=limits,
            horizon=int(horizon),
            dt=float(dt),
            input_cost=input_cost,
            rate_cost=rate_cost,
            terminal_weight=terminal_weight,
            clearance_cost=clearance_cost,
            iterations=int(iterations),
            solver=str(solver),
            max_iterations=max_iterations,
        )
        return super().__new__(cls, "mpc", robot, None, options)

    @property
    def max_iterations(self) -> int | None:
        """The most interior-point iterations of the band solver a step may take over its QPs (``None``:
        no cap). Settable: ``None`` or 1 to 1000; ``REAL_TIME_MAX_ITERATIONS`` (8) keeps the Panda's step
        at horizon 20 within 1 ms (docs/benchmarks.md). A step that reaches it applies the solver's last
        iterate clamped into the first step's box and reports ``"iteration_limit"``."""
        return self._max_iterations()

    @max_iterations.setter
    def max_iterations(self, cap: int | None) -> None:
        self._set_max_iterations(cap)

    @property
    def solver_iterations(self) -> tuple[int, int, bool]:
        """The last step's ``(QP solves, solver iterations, capped)``; ``capped`` says it stopped at
        ``max_iterations``."""
        return self._solver_iterations()

    @property
    def plan(self) -> MPCPlan:
        """The last step's plan (``q``, ``u``, ``tip``, ``dt``)."""
        q, u, tip, dt = self._plan()
        return MPCPlan(q, u, tip, dt)


class TaskPriority(Controller):
    """Frame tasks in strict priority by the recursive formula, highest first, in the scaled coordinates
    ``x = W^(1/2) q_dot`` (``W`` the joint weights of ``inverse="weighted"``, else ``I``), ``Jt_k = J_k W^(-1/2)``:
    ``x_k = x_{k-1} + P_{k-1} (Jt_k P_{k-1})# (v_k - Jt_k x_{k-1})``, ``P_k = P_{k-1} - (Jt_k P_{k-1})^+ Jt_k P_{k-1}``.

    Each ``FrameTask(frame, position_cost, orientation_cost, gain)`` controls the components whose cost is
    not zero (the costs are not weights here). ``step(q, target, ...)`` sets the first task's target;
    ``set_task_target(k, pose, twist=None)`` the others'. A lower task acts only in the null space of the
    higher ones and never changes their velocities, with any ``inverse`` (tested to 1e-9): a level's
    singular values below ``rcond`` times the largest of its own, un-projected Jacobian count as zero, so a task
    that repeats or depends on a higher one adds nothing, and damping acts only within the level's range.
    Speed limits scale every level by one factor (``scale``). See docs/control.md.
    """

    def __new__(
        cls,
        robot: _diffik.Model,
        tasks: list[FrameTask],
        *,
        inverse: str | None = None,
        damping: float | None = None,
        threshold: float | None = None,
        joint_weights: ArrayLike | None = None,
        velocity_limits: ArrayLike | None = None,
    ) -> TaskPriority:
        options = _given(
            tasks=tasks,
            inverse=inverse,
            damping=damping,
            threshold=threshold,
            joint_weights=joint_weights,
            velocity_limits=velocity_limits,
        )
        return super().__new__(cls, "priority", robot, None, options)


def track(
    robot: _diffik.Model,
    trajectory: _diffik.Trajectory,
    controller: Controller,
    dt: float,
    q0: ArrayLike,
    progress: bool = False,
) -> TrackResult:
    """Runs ``controller`` along ``trajectory`` from ``q0`` (n,) with period ``dt`` (s).

    At each ``t_k = k dt`` up to the trajectory's duration the target is the trajectory's pose and
    twist at ``t_k``; the rates are computed at ``q_k`` and ``q_{k+1} = q_k + dt q_dot_k``
    (``robot.integrate(q_k, dt q_dot_k)`` on a whole robot: ``q`` is (K, nq), ``q_dot`` (K, nv)). Returns a
    ``TrackResult`` (arrays ``t``, ``q``, ``q_dot``, ``pose``, ``desired``, ``position_error``, ...,
    and ``summary()``). ``progress=True`` shows a bar (tqdm, if installed). Ctrl-C stops the run.
    """
    if controller.robot.name != robot.name or controller.robot.nq != robot.nq:
        raise _diffik_error("the controller was built for another robot; build it with this one")
    bar = None
    callback = None
    if progress:
        try:
            from tqdm import tqdm  # type: ignore[import-untyped]
        except ImportError:  # pragma: no cover - optional
            tqdm = None
        if tqdm is not None:
            bar = tqdm(total=int(trajectory.duration / dt) + 1, unit="step", leave=False)

            def callback(done: int, total: int) -> None:
                bar.update(done - bar.n)

    try:
        return _diffik._track(trajectory, controller, float(dt), np.asarray(q0, dtype=float), callback)
    finally:
        if bar is not None:
            bar.close()


def _diffik_error(message: str) -> Exception:
    from ._errors import InvalidParameterError

    return InvalidParameterError(message)
