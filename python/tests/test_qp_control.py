"""dk.control.QP from Python: its rates equal an independent solve of the same QP by clarabel, its limits
hold, priority levels do not disturb each other, and bad input is refused with the valid names."""

from __future__ import annotations

import clarabel
import numpy as np
import pytest
from conftest import ball_scene
from scipy import sparse

import diffik as dk

DT = 0.01


@pytest.fixture(scope="module")
def panda() -> dk.Model:
    return dk.robots.panda()


def clarabel_qp(H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """min 1/2 x^T H x + g^T x subject to lower <= x <= upper, by clarabel's interior point method."""
    n = len(g)
    A = sparse.vstack([sparse.eye(n), -sparse.eye(n)]).tocsc()
    b = np.r_[upper, -lower]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-12
    solver = clarabel.DefaultSolver(
        sparse.triu(sparse.csc_matrix(H)).tocsc(), g, A, b, [clarabel.NonnegativeConeT(2 * n)], settings
    )
    solution = solver.solve()
    assert str(solution.status) == "Solved"
    return np.array(solution.x)


def default_qp_by_hand(robot: dk.Model, q: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The default QP(robot) written out in numpy: tip task (cost 1, gain 10/s), posture (cost 1e-3,
    gain 1/s, toward the neutral pose), damping 1e-6, position limits (gain 0.5) and velocity limits."""
    J = robot.jacobian(q)
    T = robot.fk(q)
    e = np.r_[target[:3, 3] - T[:3, 3], dk.orientation_error(T[:3, :3], target[:3, :3])]
    v = 10.0 * e
    q_ref = robot.neutral()
    H = J.T @ J + 1e-3 * np.eye(7) + 1e-6 * np.eye(7)
    g = -(J.T @ v) - 1e-3 * (1.0 * (q_ref - q))
    vmax = robot.velocity_limit
    lo = np.maximum(-vmax, np.minimum(0.5 * (robot.lower - q) / DT, vmax))
    hi = np.minimum(vmax, np.maximum(0.5 * (robot.upper - q) / DT, -vmax))
    return clarabel_qp(H, g, lo, hi)


def test_default_qp_equals_clarabel_on_the_same_problem(panda):
    rng = np.random.default_rng(11)
    qp = dk.control.QP(panda)
    active_seen = 0
    for _ in range(100):
        q = rng.uniform(panda.lower, panda.upper)
        target = panda.fk(rng.uniform(panda.lower, panda.upper))
        r = qp.solve(q, target, dt=DT)
        expected = default_qp_by_hand(panda, q, target)
        np.testing.assert_allclose(r.q_dot, expected, atol=1e-6 * (1 + np.abs(expected).max()))
        assert np.all(np.abs(r.q_dot) <= panda.velocity_limit)
        active_seen += len(r.active)
    assert active_seen > 0, "some targets should be far enough to press on the speed limits"


def test_active_constraints_name_the_limit(panda):
    qp = dk.control.QP(panda)
    q = panda.neutral()
    far = panda.fk(q)
    far[:3, 3] += [0.5, 0.5, -0.3]
    r = qp.solve(q, far, dt=DT)
    kinds = {kind for kind, _ in r.active}
    assert "velocity" in kinds, r.active
    for kind, joint in r.active:
        if kind == "velocity":
            assert abs(r.q_dot[joint]) == panda.velocity_limit[joint]


def test_acceleration_limits_hold_along_a_run(panda):
    acc = np.full(7, 5.0)
    limits = [dk.control.PositionLimit(), dk.control.VelocityLimit(), dk.control.AccelerationLimit(acc)]
    qp = dk.control.QP(panda, limits=limits)
    q = np.array([0.2, -0.4, 0.1, -2.0, 0.3, 1.7, 0.5])
    target = panda.fk(q)
    target[:3, 3] += [0.3, -0.2, 0.1]
    prev = np.zeros(7)
    for _ in range(60):
        r = qp.solve(q, target, dt=DT)
        assert r.status == "ok"
        assert np.all(np.abs(r.q_dot - prev) <= acc * DT * (1 + 1e-12))
        prev = r.q_dot
        q = q + DT * r.q_dot
    assert np.abs(prev).max() > 0.2, "the run should have sped up"


def test_a_second_priority_level_keeps_the_first_level_s_task_velocity(panda):
    position = dk.control.FrameTask(position_cost=1.0, orientation_cost=0.0)
    one = dk.control.QP(panda, tasks=[position])
    two = dk.control.QP(panda, tasks=[[position], [dk.control.PostureTask(cost=1.0, gain=5.0)]])
    rng = np.random.default_rng(5)
    for _ in range(50):
        q = rng.uniform(panda.lower, panda.upper)
        target = panda.fk(q)
        target[:3, 3] += rng.uniform(-0.05, 0.05, 3)
        a, b = one.step(q, target, dt=DT), two.step(q, target, dt=DT)
        Jp = panda.jacobian(q)[:3]
        np.testing.assert_allclose(Jp @ b, Jp @ a, atol=1e-9 * (1 + np.abs(Jp @ a).max()))


def test_bad_input_lists_the_valid_names(panda):
    with pytest.raises(dk.InvalidParameterError, match="FrameTask, PostureTask"):
        dk.control.QP(panda, tasks=["tip"])
    with pytest.raises(dk.InvalidParameterError, match="PositionLimit, VelocityLimit"):
        dk.control.QP(panda, limits=[1.0])
    with pytest.raises(dk.InvalidParameterError, match="valid options: tasks, limits, damping"):
        dk.control.Controller("qp", panda, None, {"solver": "daqp"})
    with pytest.raises(dk.UnknownNameError, match="panda_link"):
        dk.control.QP(panda, tasks=[dk.control.FrameTask("nope")])
    with pytest.raises(dk.InvalidParameterError, match="damping"):
        dk.control.QP(panda, damping=0.0)
    with pytest.raises(dk.InvalidParameterError, match="empty priority level"):
        dk.control.QP(panda, tasks=[[]])
    with pytest.raises(dk.ShapeError):
        dk.control.QP(panda, limits=[dk.control.AccelerationLimit(np.ones(3))])


def test_collision_limit_keeps_the_arm_off_a_ball_on_its_path(panda):
    q = np.array([0.0, -0.2, 0.0, -2.0, 0.0, 1.9, 0.8])
    start = panda.fk(q)
    target = start.copy()
    target[:3, 3] += [0.0, 0.5, 0.0]
    cm, clearance = ball_scene(panda, start[:3, 3] + [0.0, 0.25, 0.0], 0.05)
    assert clearance(q) > 0.1
    limits = [dk.control.PositionLimit(), dk.control.VelocityLimit(), dk.control.CollisionLimit(cm, 0.1, 0.02, 0.5)]
    guarded, free = dk.control.QP(panda, limits=limits), dk.control.QP(panda)
    closest = {}
    for name, ctrl in [("guarded", guarded), ("free", free)]:
        qq, d = q.copy(), np.inf
        for _ in range(150):
            qq = qq + DT * ctrl.step(qq, target, dt=DT)
            d = min(d, clearance(qq))
        closest[name] = d
    assert closest["guarded"] >= 0.02, closest
    assert closest["free"] < 0.0, closest
    # the obstacle moves through the controller's own copy
    away = np.eye(4)
    away[:3, 3] = start[:3, 3] + [2.0, 0.25, 0.0]
    guarded.set_obstacle_pose("ball", away)
    with pytest.raises(dk.UnknownNameError, match="ball"):
        guarded.set_obstacle_pose("cube", away)
    with pytest.raises(dk.InvalidParameterError, match="no CollisionLimit"):
        free.set_obstacle_pose("ball", away)


def test_manipulability_and_damping_tasks_do_what_they_say(panda):
    """At a fixed position target, a ManipulabilityTask (NEO's linear term) ends with more manipulability
    than the same QP without it, and a DampingTask gives smaller rates."""
    position = dk.control.FrameTask(position_cost=1.0, orientation_cost=0.0)
    q0 = np.array([0.3, 0.2, -0.2, -2.4, 0.1, 2.0, 0.4])
    target = panda.fk(q0)

    def run(tasks):
        qp, q = dk.control.QP(panda, tasks=tasks), q0.copy()
        rates = []
        for _ in range(200):
            q_dot = qp.step(q, target, dt=DT)
            rates.append(np.abs(q_dot).max())
            q = q + DT * q_dot
        return q, max(rates)

    def w(q):
        return float(np.sqrt(np.linalg.det(panda.jacobian(q) @ panda.jacobian(q).T)))

    plain, _ = run([position])
    lifted, _ = run([position, dk.control.ManipulabilityTask(gain=0.01)])
    assert w(lifted) > w(plain) * 1.05, (w(plain), w(lifted))
    assert np.linalg.norm(panda.fk(lifted)[:3, 3] - target[:3, 3]) < 1e-3

    far = target.copy()
    far[:3, 3] += [0.1, 0.1, 0.0]
    free = dk.control.QP(panda, tasks=[position]).step(q0, far, dt=DT)
    damped = dk.control.QP(panda, tasks=[position, dk.control.DampingTask(1.0)]).step(q0, far, dt=DT)
    assert np.linalg.norm(damped) < np.linalg.norm(free)
