"""Property tests of the control, trajectory and collision API under hostile values, shapes and dtypes.

Every controller's constructor (ResolvedRate, CLIK, JacobianTranspose, TaskPriority, QP, MPC, with their
options, tasks and limits), ``step`` and ``solve`` (single and batched), the Trajectory constructors and
``sample``, the collision shapes, models and queries: the outcome is a finite result of the documented
shape, or a ``dk.DiffikError`` subclass or ``MemoryError`` — never another exception, never NaN. Values mix
NaN, +-inf, subnormals, huge numbers and -0 with ordinary ones; arrays come in near-miss shapes and in
float32, float16, int, bool and complex dtypes (test_api_hypothesis.py's generators).

Each property runs in a child process (conftest.run_child: a time limit, a 2 GiB address space), which
prints every example before calling diffik with it, so a crash fails one test and names its input.
Examples per property: ``DIFFIK_HYPOTHESIS_EXAMPLES`` (default 50); seed: ``DIFFIK_TEST_SEED``.
"""

from __future__ import annotations

import os
import pathlib
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

import diffik as dk
from diffik.ik import target_pose

from .conftest import HYPOTHESIS_EXAMPLES, SEED, run_child
from .test_api_hypothesis import SPECIAL, arrays, configurations, finite, near_shapes

C = dk.control
ALLOWED = (dk.DiffikError, MemoryError)
SETTINGS = settings(
    max_examples=HYPOTHESIS_EXAMPLES,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
)
ROBOTS = {"panda": dk.robots.panda(), "planar2": dk.robots.planar2()}
EXAMPLE = "@@EXAMPLE "
DT = 0.01

#: Hostile scalars: the special values, ordinary magnitudes of either sign, anything a float can be; as
#: Python numbers and as numpy scalars of the real dtypes (complex scalars: test_complex_scalars below).
_NUMBERS = st.one_of(
    st.sampled_from(SPECIAL),
    st.floats(-5.0, 5.0),
    st.floats(1e-4, 1e3),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-3, 3),
)


def _as(dtype):
    def convert(x):
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            return dtype(x)

    return convert


SCALARS = st.one_of(
    _NUMBERS,
    _NUMBERS,
    _NUMBERS.map(_as(np.float64)),
    _NUMBERS.map(_as(np.float32)),
    _NUMBERS.map(_as(np.float16)),
    st.integers(-3, 3).map(np.int64),
    st.booleans().map(np.bool_),
)


def _log(label: str, **values) -> None:
    """One line per example before diffik sees it: the last one names the input of a crash."""
    with np.printoptions(threshold=64, precision=17):
        text = ", ".join(f"{k}={v!r}" for k, v in values.items())
    print(EXAMPLE + label + ": " + " ".join(text.split())[:4000], flush=True)


def _call(fn):
    """fn() or None when it raised an allowed error; any other exception propagates (and fails)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return fn()
    except ALLOWED:
        return None


def _no_nan(x) -> bool:
    return not bool(np.isnan(np.asarray(x, dtype=float)).any())


def _check_result(r, n: int) -> None:
    assert r.q_dot.shape == (n,) and finite(r.q_dot), r.q_dot
    assert r.error.shape == (6,) and finite(r.error), r.error
    assert r.pose.shape == (4, 4) and finite(r.pose), r.pose
    for name in ("position_error", "orientation_error", "sigma_min", "manipulability", "scale", "damping"):
        assert _no_nan(getattr(r, name)), f"{name} is NaN"
    assert isinstance(r.status, str) and isinstance(r.active, list)


def _exercise(controller, robot) -> None:
    """A controller that was built answers a valid step with finite rates, or refuses with a DiffikError."""
    q = robot.neutral()
    target = robot.fk(q)
    target[0, 3] += 0.05
    r = _call(lambda: controller.solve(q, target, np.zeros(6), dt=DT))
    if r is not None:
        _check_result(r, robot.nq)
    out = _call(lambda: controller.step(np.tile(q, (2, 1)), target, None, dt=DT))
    if out is not None:
        assert out.shape == (2, robot.nq) and finite(out), out


# -- strategies -------------------------------------------------------------------------------------------


def vectors(n: int):
    """An (n,) array, often of ordinary positive values, else hostile ones in a near-miss shape."""
    ordinary = st.lists(st.floats(0.1, 5.0), min_size=n, max_size=n).map(np.array)
    return st.one_of(ordinary, near_shapes((n,)).flatmap(arrays))


def maybe(strategy):
    """None (the default) three times in four, so that most examples hold one or two hostile options."""
    return st.one_of(st.none(), st.none(), st.none(), strategy)


@st.composite
def frame_tasks(draw, robot):
    costs = st.one_of(SCALARS, near_shapes((3,)).flatmap(arrays))
    frame = draw(maybe(st.sampled_from(robot.frame_names + ["bogus", ""])))
    position, orientation = draw(maybe(costs)), draw(maybe(costs))
    gain = draw(st.one_of(st.just(10.0), st.just(10.0), SCALARS))
    error = draw(st.sampled_from(["axis_angle", "quaternion", "zyz", "rpy", "bogus"]))
    return lambda: C.FrameTask(frame, position_cost=position, orientation_cost=orientation, gain=gain, error=error)


@st.composite
def qp_tasks(draw, robot):
    n = robot.nq
    kind = draw(st.sampled_from(["frame", "frame", "posture", "damping", "manipulability"]))
    if kind == "frame":
        return draw(frame_tasks(robot))
    if kind == "posture":
        q_ref, cost, gain = draw(maybe(vectors(n))), draw(SCALARS), draw(SCALARS)
        return lambda: C.PostureTask(q_ref, cost=cost, gain=gain)
    if kind == "damping":
        cost = draw(SCALARS)
        return lambda: C.DampingTask(cost)
    frame, gain = draw(maybe(st.sampled_from(robot.frame_names))), draw(SCALARS)
    return lambda: C.ManipulabilityTask(frame, gain=gain)


def collision_model(robot, balls):
    cm = dk.collision.CollisionModel.builtin(robot)
    for i, (centre, radius) in enumerate(balls):
        cm.add_obstacle(f"b{i}", dk.collision.Sphere(radius), _at(centre))
    return cm


def _at(centre) -> np.ndarray:
    P = np.eye(4)
    P[:3, 3] = centre
    return P


@st.composite
def qp_limits(draw, robot):
    n = robot.nq
    kind = draw(st.sampled_from(["position", "velocity", "acceleration", "collision"]))
    if kind == "position":
        gain = draw(SCALARS)
        return lambda: C.PositionLimit(gain)
    if kind == "velocity":
        v = draw(maybe(vectors(n)))
        return lambda: C.VelocityLimit(v)
    if kind == "acceleration":
        a = draw(vectors(n))
        return lambda: C.AccelerationLimit(a)
    if robot.name != "panda":
        return lambda: C.PositionLimit()
    influence, safety, gain = (draw(st.one_of(st.sampled_from([0.1, 0.02, 0.5]), SCALARS)) for _ in range(3))
    centre = draw(st.sampled_from([[0.5, 0.0, 0.4], [0.3, 0.0, 0.6], [5.0, 5.0, 5.0]]))
    return lambda: C.CollisionLimit(collision_model(robot, [(centre, 0.06)]), influence, safety, gain)


def build_all(makers):
    return [m() for m in makers]


@SETTINGS
@seed(SEED)
@given(name=st.sampled_from(sorted(ROBOTS)), data=st.data())
def prop_simple_controllers(name, data):
    robot = ROBOTS[name]
    n = robot.nq
    kind = data.draw(st.sampled_from(["ResolvedRate", "CLIK", "JacobianTranspose"]), label="class")
    options = {
        "velocity_limits": data.draw(maybe(vectors(n)), label="velocity_limits"),
        "task": data.draw(
            maybe(st.one_of(st.sampled_from(["pose", "position", "orientation", "bogus"]), arrays((6,)))), label="task"
        ),
    }
    if kind != "JacobianTranspose":
        options["inverse"] = data.draw(
            maybe(st.sampled_from(["pinv", "dls", "adaptive", "selective", "weighted", "bogus"])), label="inverse"
        )
        options["damping"] = data.draw(maybe(SCALARS), label="damping")
        options["threshold"] = data.draw(maybe(SCALARS), label="threshold")
        options["joint_weights"] = data.draw(maybe(vectors(n)), label="joint_weights")
    if kind != "ResolvedRate":
        options["gain"] = data.draw(maybe(st.one_of(SCALARS, near_shapes((6,)).flatmap(arrays))), label="gain")
        options["error"] = data.draw(maybe(st.sampled_from(["axis_angle", "quaternion", "zyz", "rpy", "bogus"])))
    if kind == "JacobianTranspose":
        options["alpha"] = data.draw(maybe(SCALARS), label="alpha")
    frame = data.draw(maybe(st.sampled_from(robot.frame_names + ["bogus"])), label="frame")
    ns = data.draw(
        st.lists(
            st.tuples(
                st.sampled_from(["posture", "joint_limits", "manipulability", "avoid_point"]),
                SCALARS,
                vectors(n),
                near_shapes((3,)).flatmap(arrays),
            ),
            max_size=2,
        ),
        label="nullspace",
    )
    _log(kind, robot=name, frame=frame, options=options, nullspace=ns)

    def nullspace():
        out = []
        for task, g, q_rest, point in ns:
            if task == "posture":
                out.append(C.NullspaceTask.posture(q_rest, g))
            elif task == "avoid_point":
                out.append(C.NullspaceTask.avoid_point(robot.frame_names[-1], point, None, 0.2, g))
            else:
                out.append(getattr(C.NullspaceTask, task)(g))
        return out or None

    controller = _call(lambda: getattr(C, kind)(robot, frame, nullspace=nullspace(), **options))
    if controller is not None:
        _exercise(controller, robot)


@SETTINGS
@seed(SEED)
@given(name=st.sampled_from(sorted(ROBOTS)), data=st.data())
def prop_task_priority(name, data):
    robot = ROBOTS[name]
    n = robot.nq
    tasks = data.draw(st.lists(frame_tasks(robot), min_size=0, max_size=3), label="tasks")
    options = {
        "inverse": data.draw(maybe(st.sampled_from(["pinv", "dls", "adaptive", "selective", "weighted", "bogus"]))),
        "damping": data.draw(maybe(SCALARS), label="damping"),
        "threshold": data.draw(maybe(SCALARS), label="threshold"),
        "joint_weights": data.draw(maybe(vectors(n)), label="joint_weights"),
        "velocity_limits": data.draw(maybe(vectors(n)), label="velocity_limits"),
    }
    _log("TaskPriority", robot=name, tasks=len(tasks), options=options)
    controller = _call(lambda: C.TaskPriority(robot, build_all(tasks), **options))
    if controller is not None:
        _exercise(controller, robot)
        if len(tasks) > 1:
            pose = robot.fk(robot.neutral())
            _call(lambda: controller.set_task_target(1, pose, np.zeros(6)))
            _exercise(controller, robot)


@SETTINGS
@seed(SEED)
@given(name=st.sampled_from(sorted(ROBOTS)), data=st.data())
def prop_qp(name, data):
    robot = ROBOTS[name]
    tasks = data.draw(maybe(st.lists(qp_tasks(robot), max_size=3)), label="tasks")
    levels = data.draw(st.booleans(), label="levels")
    limits = data.draw(maybe(st.lists(qp_limits(robot), max_size=4)), label="limits")
    damping = data.draw(maybe(SCALARS), label="damping")
    _log("QP", robot=name, tasks=tasks and len(tasks), levels=levels, limits=limits and len(limits), damping=damping)

    def make():
        t = None if tasks is None else build_all(tasks)
        if t is not None and levels:
            t = [t[:1], t[1:]] if len(t) > 1 else [t]
        return C.QP(robot, tasks=t, limits=None if limits is None else build_all(limits), damping=damping)

    controller = _call(make)
    if controller is not None:
        _exercise(controller, robot)


@SETTINGS
@seed(SEED)
@given(name=st.sampled_from(sorted(ROBOTS)), data=st.data())
def prop_mpc(name, data):
    robot = ROBOTS[name]
    tasks = data.draw(maybe(st.lists(qp_tasks(robot), max_size=2)), label="tasks")
    limits = data.draw(maybe(st.lists(qp_limits(robot), max_size=4)), label="limits")
    options = {
        "horizon": data.draw(st.sampled_from([1, 3, 8, 12, 0, -1, 201, 2**63]), label="horizon"),
        "dt": data.draw(st.one_of(st.just(DT), SCALARS), label="dt"),
        "input_cost": data.draw(maybe(SCALARS), label="input_cost"),
        "rate_cost": data.draw(maybe(SCALARS), label="rate_cost"),
        "terminal_weight": data.draw(maybe(SCALARS), label="terminal_weight"),
        "clearance_cost": data.draw(maybe(SCALARS), label="clearance_cost"),
        "iterations": data.draw(st.sampled_from([1, 1, 2, 0, -1, 2**40]), label="iterations"),
        "solver": data.draw(st.sampled_from(["auto", "banded", "dense", "bogus"]), label="solver"),
    }
    _log("MPC", robot=name, tasks=tasks and len(tasks), limits=limits and len(limits), options=options)

    def make():
        return C.MPC(
            robot,
            tasks=None if tasks is None else build_all(tasks),
            limits=None if limits is None else build_all(limits),
            **options,
        )

    controller = _call(make)
    if controller is None:
        return
    q = robot.neutral()
    target = robot.fk(q)
    target[0, 3] += 0.05
    dt = options["dt"]
    r = _call(lambda: controller.solve(q, target, np.zeros(6), dt=dt))
    if r is not None:
        _check_result(r, robot.nq)
        plan = controller.plan
        assert all(finite(a) for a in plan[:3]) and np.isfinite(plan.dt), plan
        assert plan.q.shape[1] == robot.nq and plan.u.shape == (plan.q.shape[0] - 1, robot.nq)
    out = _call(lambda: controller.step(np.tile(q, (2, 1)), target, None, dt=dt))
    if out is not None:
        assert out.shape == (2, robot.nq) and finite(out), out


# -- step and solve with hostile arguments ---------------------------------------------------------------


def _panda_cm():
    return collision_model(ROBOTS["panda"], [([0.5, 0.0, 0.4], 0.06)])


MADE = {
    "ResolvedRate": lambda r: C.ResolvedRate(r),
    "CLIK": lambda r: C.CLIK(r),
    "JacobianTranspose": lambda r: C.JacobianTranspose(r),
    "TaskPriority": lambda r: C.TaskPriority(r, [C.FrameTask(), C.FrameTask(r.frame_names[-3], 1.0, 0.0)]),
    "QP": lambda r: C.QP(r),
    "QP+collision": lambda r: (
        C.QP(r, limits=[C.PositionLimit(), C.VelocityLimit(), C.CollisionLimit(_panda_cm(), 0.1, 0.02, 0.5)])
        if r.name == "panda"
        else C.QP(r, limits=[C.PositionLimit(), C.VelocityLimit(), C.AccelerationLimit(np.full(r.nq, 5.0))])
    ),
    "MPC": lambda r: C.MPC(
        r, limits=[C.PositionLimit(), C.VelocityLimit(), C.AccelerationLimit(np.full(r.nq, 10.0))], horizon=5
    ),
}


def _rigid(v) -> np.ndarray:
    a, b, c, p = v
    return target_pose([p, -p, 0.5 * p], rpy=[a, b, c])


@st.composite
def step_targets(draw, n_batch):
    rigid = st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3), st.floats(-1, 1)).map(_rigid)
    kind = draw(st.sampled_from(["rigid", "rigid", "batch", "hostile"]))
    if kind == "rigid":
        return draw(rigid), True
    if kind == "batch":
        k = draw(st.sampled_from([n_batch, n_batch, 0, 1, 3]))
        return np.stack([draw(rigid) for _ in range(k)]) if k else np.zeros((0, 4, 4)), k == n_batch
    return draw(near_shapes((4, 4)).flatmap(arrays)), False


@SETTINGS
@seed(SEED)
@given(name=st.sampled_from(sorted(ROBOTS)), kind=st.sampled_from(sorted(MADE)), data=st.data())
def prop_step_and_solve(name, kind, data):
    robot = ROBOTS[name]
    n = robot.nq
    controller = MADE[kind](robot)
    q = data.draw(configurations(n), label="q")
    batch = q.ndim == 2 and q.shape[1] == n
    n_batch = q.shape[0] if batch else None
    target, target_ok = data.draw(step_targets(n_batch if batch else 1), label="target")
    if not batch and target.ndim == 3:
        target_ok = False
    twist_shape = (n_batch, 6) if batch else (6,)
    twist = data.draw(
        st.one_of(st.none(), st.just(np.zeros(twist_shape)), near_shapes(twist_shape).flatmap(arrays)), label="twist"
    )
    dt = data.draw(st.one_of(st.just(DT), SCALARS), label="dt")
    method = data.draw(st.sampled_from(["step", "solve"]), label="method")
    _log(kind, robot=name, method=method, q=q, target=target, twist=twist, dt=dt)
    valid = (
        (q.shape == (n,) or batch)
        and q.dtype.kind in "fiu"
        and bool(np.all(np.abs(q.astype(float)) < 10))
        and target_ok
        and (twist is None or (twist.dtype.kind in "fiu" and twist.shape == twist_shape and finite(twist)))
        and twist_ok_magnitude(twist)
        and dt == DT
        and not (method == "solve" and batch)
    )
    try:
        out = getattr(controller, method)(q, target, twist, dt=dt)
    except ALLOWED as e:
        assert not valid, f"a valid step was refused: {type(e).__name__}: {e}"
        return
    if method == "solve":
        assert q.shape == (n,), f"solve accepted q of shape {q.shape}"
        _check_result(out, n)
    else:
        lead = q.shape[:1] if batch else ()
        assert out.shape == lead + (n,), (out.shape, q.shape)
        assert finite(out), "non-finite rates"


def twist_ok_magnitude(twist) -> bool:
    return twist is None or bool(np.all(np.abs(np.asarray(twist, dtype=float)) < 1e3))


# -- trajectories ---------------------------------------------------------------------------------------------


@SETTINGS
@seed(SEED)
@given(data=st.data())
def prop_trajectories(data):
    robot = ROBOTS["panda"]
    start = robot.fk(robot.neutral())
    rigid_poses = st.one_of(st.just(start), st.tuples(*[st.floats(-3, 3)] * 3, st.floats(-1, 1)).map(_rigid))
    poses = st.one_of(rigid_poses, rigid_poses, near_shapes((4, 4)).flatmap(arrays))
    timing = st.one_of(
        st.just({"duration": 1.0}),
        st.just({"v_max": 0.5, "a_max": 2.0}),
        st.fixed_dictionaries({"duration": SCALARS}),
        st.fixed_dictionaries({"v_max": st.one_of(st.just(0.5), SCALARS), "a_max": st.one_of(st.just(2.0), SCALARS)}),
        st.fixed_dictionaries({}, optional={"duration": SCALARS, "v_max": SCALARS, "a_max": SCALARS}),
    )
    kind = data.draw(st.sampled_from(["line", "circle", "waypoints"]), label="kind")
    options = data.draw(timing, label="timing")
    if kind == "line":
        options |= data.draw(st.fixed_dictionaries({}, optional={"w_max": SCALARS, "alpha_max": SCALARS}))
        args = (data.draw(poses, label="start"), data.draw(poses, label="end"))
    elif kind == "circle":
        args = (
            data.draw(poses, label="start"),
            data.draw(
                st.one_of(st.just(start[:3, 3] + [0, 0.1, 0]), near_shapes((3,)).flatmap(arrays)), label="centre"
            ),
            data.draw(st.one_of(st.just(np.array([1.0, 0, 0])), near_shapes((3,)).flatmap(arrays)), label="axis"),
            data.draw(st.one_of(st.just(2 * np.pi), SCALARS), label="angle"),
        )
    else:
        k = data.draw(st.integers(0, 4), label="k")
        args = (
            data.draw(
                st.one_of(
                    st.lists(rigid_poses, min_size=k, max_size=k).map(
                        lambda p: np.array(p) if p else np.zeros((0, 4, 4))
                    ),
                    near_shapes((k, 4, 4)).flatmap(arrays),
                ),
                label="poses",
            ),
        )
    times = data.draw(
        st.one_of(SCALARS, st.just(0.5), near_shapes((5,)).flatmap(arrays), st.just(np.linspace(-1, 3, 9))), label="t"
    )
    _log(kind, args=args, options=options, t=times)
    trajectory = _call(lambda: getattr(dk.Trajectory, kind)(*args, **options))
    if trajectory is None:
        return
    assert np.isfinite(trajectory.duration) and trajectory.duration >= 0, trajectory.duration
    for t in (times, 0.0, trajectory.duration, np.array([0.0, trajectory.duration / 2])):
        out = _call(lambda t=t: trajectory.sample(t))
        if out is None:
            continue
        pose, twist, acc = out
        tt = np.asarray(t)
        lead = tt.shape if tt.ndim == 1 else ()
        assert tt.ndim <= 1, f"sample accepted t of shape {tt.shape}"
        assert pose.shape == lead + (4, 4) and twist.shape == lead + (6,) and acc.shape == lead + (6,)
        assert finite(pose) and finite(twist) and finite(acc), "non-finite sample"


# -- collision ---------------------------------------------------------------------------------------------------


@st.composite
def shapes(draw):
    kind = draw(st.sampled_from(["sphere", "capsule", "capsule_ab", "box", "half-space", "hull"]))
    s = SCALARS
    v3 = st.one_of(
        st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3).map(np.array), near_shapes((3,)).flatmap(arrays)
    )
    if kind == "sphere":
        r = draw(s)
        return kind, (r,), lambda: dk.collision.Sphere(r)
    if kind == "capsule":
        r, length = draw(s), draw(maybe(s))
        return kind, (r, length), lambda: dk.collision.Capsule(r, length)
    if kind == "capsule_ab":
        r, a, b = draw(s), draw(v3), draw(v3)
        return kind, (r, a, b), lambda: dk.collision.Capsule(r, a=a, b=b)
    if kind == "box":
        h = draw(st.one_of(st.just(np.array([0.05, 0.1, 0.2])), v3))
        return kind, (h,), lambda: dk.collision.Box(h)
    if kind == "half-space":
        normal, offset = draw(st.one_of(st.just(np.array([0.0, 0, 1])), v3)), draw(s)
        return kind, (normal, offset), lambda: dk.collision.HalfSpace(normal, offset)
    k = draw(st.integers(0, 8))
    pts = draw(
        st.one_of(
            st.just(np.random.default_rng(k).normal(size=(max(k, 4), 3)) * 0.1), near_shapes((k, 3)).flatmap(arrays)
        )
    )
    return kind, (pts,), lambda: dk.collision.ConvexHull(pts)


def _check_distances(d, nv: int | None = None) -> None:
    P = len(d)
    dist = np.asarray(d.distance)
    assert dist.shape == (P,) and _no_nan(dist), dist
    computed = np.asarray(d.computed)
    assert computed.shape == (P,) and computed.dtype == np.bool_
    assert finite(dist[computed]), "non-finite distance of a computed pair"
    for arr in (d.points_a, d.points_b, d.normals):
        arr = np.asarray(arr)
        assert arr.shape == (P, 3) and finite(arr[computed]), "non-finite witness points or normals"
    assert len(d.names) == P


@SETTINGS
@seed(SEED)
@given(data=st.data())
def prop_collision(data):
    robot = ROBOTS["panda"]
    n = robot.nq
    label, params, shape = data.draw(shapes(), label="shape")
    pose = data.draw(
        st.one_of(
            st.just(_at([0.5, 0.0, 0.4])),
            st.tuples(*[st.floats(-3, 3)] * 3, st.floats(-1, 1)).map(_rigid),
            near_shapes((4, 4)).flatmap(arrays),
        ),
        label="pose",
    )
    on_robot = data.draw(st.booleans(), label="on_robot")
    q = data.draw(st.one_of(st.just(robot.neutral()), configurations(n)), label="q")
    max_distance = data.draw(maybe(st.one_of(st.just(0.1), SCALARS)), label="max_distance")
    _log(label, params=params, pose=pose, on_robot=on_robot, q=q, max_distance=max_distance)
    s = _call(shape)
    if s is None:
        return
    assert isinstance(s.kind, str)

    def model():
        if on_robot and label != "half-space":
            return dk.collision.CollisionModel(robot, geometries=[("panda_link5", s, pose), ("panda_link1", s)])
        cm = dk.collision.CollisionModel.builtin(robot)
        cm.add_obstacle("x", s, pose)
        cm.set_obstacle_pose("x", pose)
        return cm

    cm = _call(model)
    if cm is None:
        return
    kw = {} if max_distance is None else {"max_distance": max_distance}
    d = _call(lambda: cm.distances(q, **kw))
    if d is not None:
        assert q.shape == (n,), f"distances accepted q of shape {q.shape}"
        _check_distances(d)
    m = _call(lambda: cm.min_distance(q))
    if m is not None:
        assert _no_nan(m), "NaN min_distance"
    c = _call(lambda: cm.in_collision(q))
    if c is not None:
        assert isinstance(c, bool), type(c)
    J = _call(lambda: cm.distance_jacobian(q, **kw))
    if J is not None:
        assert J.shape == (len(cm.pairs), n) and finite(J), J.shape


# -- the tests: each property in a child ------------------------------------------------------------------------

PROPERTIES = {
    "simple_controllers": prop_simple_controllers,
    "task_priority": prop_task_priority,
    "qp": prop_qp,
    "mpc": prop_mpc,
    "step_and_solve": prop_step_and_solve,
    "trajectories": prop_trajectories,
    "collision": prop_collision,
}
TESTS = pathlib.Path(__file__).resolve().parents[1]
CHILD = """
import sys
sys.path.insert(0, {tests!r})
from hostile import test_control_hypothesis as m
m.PROPERTIES[{name!r}]()
print("@@DONE", flush=True)
"""


@pytest.mark.parametrize("name", sorted(PROPERTIES))
def test_property_in_a_child(name):
    env = dict(os.environ, DIFFIK_HYPOTHESIS_EXAMPLES=str(HYPOTHESIS_EXAMPLES), DIFFIK_TEST_SEED=str(SEED))
    out = run_child(
        CHILD.format(tests=str(TESTS), name=name),
        prelude=False,
        timeout=60 + 2.0 * HYPOTHESIS_EXAMPLES,
        env=env,
    )
    examples = [line for line in out.stdout.splitlines() if line.startswith(EXAMPLE)]
    if out.timed_out or out.returncode != 0 or "@@DONE" not in out.stdout:
        last = examples[-1][len(EXAMPLE) :] if examples else "(none)"
        pytest.fail(f"{name}: the last example: {last}\n{out.describe()}", pytrace=False)
    assert examples, "no example ran"


# -- complex scalars ----------------------------------------------------------------------------------------------

COMPLEX_SCALARS = """
C = dk.control
robot = dk.robots.panda(); q = robot.neutral(); T = robot.fk(q)
for z, kind in ((np.complex128(1 + 1j), "numpy complex"), (np.array(1 + 1j), "0-d complex array")):
    report(lambda: C.FrameTask(gain=z), "FrameTask gain, " + kind)
    report(lambda: C.CLIK(robot, damping=z), "CLIK damping, " + kind)
    report(lambda: C.JacobianTranspose(robot, alpha=z), "JacobianTranspose alpha, " + kind)
    report(lambda: C.PositionLimit(z), "PositionLimit gain, " + kind)
    report(lambda: dk.collision.Sphere(z), "Sphere radius, " + kind)
    report(lambda: C.MPC(robot, dt=z), "MPC dt, " + kind)
    report(lambda: C.QP(robot).step(q, T, dt=z), "QP.step dt, " + kind)
    report(lambda: dk.Trajectory.line(T, T, duration=z), "Trajectory.line duration, " + kind)
"""


@pytest.mark.xfail(
    strict=True,
    reason="complex scalars are a TypeError (0-d arrays) or lose their imaginary part (numpy complex), "
    "where complex arrays are an InvalidParameterError",
)
def test_complex_scalars_are_refused_as_complex_arrays_are():
    outs = run_child(COMPLEX_SCALARS).ok()
    wrong = [
        f"{o['label']}: {o['outcome']} {o.get('type', '')}" for o in outs if not (o.get("diffik") or o.get("memory"))
    ]
    assert not wrong, "\n".join(wrong)
