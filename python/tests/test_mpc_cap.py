"""The MPC's iteration cap (``max_iterations``, docs/control.md "What the MPC guarantees"): a step stops
after that many interior-point iterations, applies the solver's last iterate clamped into the first step's
box and says so (``solver_iterations`` capped, status ``"iteration_limit"``, or ``"infeasible"`` where an
acceleration limit gave way too); the position, speed and acceleration limits hold on every capped step
as on every other; the cap is checked where it is set."""

import numpy as np
import pytest

import diffik as dk

C = dk.control
DT = 0.01
Q0 = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])


@pytest.fixture(scope="module")
def robot():
    return dk.robots.panda()


def hard_cases(robot):
    """(name, start q, trajectory): out of reach against an acceleration limit, a start outside a limit."""
    start = robot.fk(Q0)
    far = start.copy()
    far[:3, 3] += [0.8, 0.0, 0.3]
    outside = Q0.copy()
    outside[5] = robot.upper[5] + 0.05
    return [
        ("out of reach", Q0, dk.Trajectory.line(start, far, duration=2.0)),
        ("start outside a limit", outside, dk.Trajectory.line(start, start, duration=2.0)),
    ]


@pytest.mark.parametrize("cap", [1, 3])
def test_every_capped_step_keeps_position_speed_and_acceleration_limits(robot, cap):
    lo, hi, v = np.asarray(robot.lower), np.asarray(robot.upper), np.asarray(robot.velocity_limit)
    a = 4.0
    for name, q0, line in hard_cases(robot):
        limits = [C.PositionLimit(), C.VelocityLimit(), C.AccelerationLimit(np.full(7, a))]
        mpc = C.MPC(robot, horizon=20, dt=DT, limits=limits, max_iterations=cap)
        mpc.set_reference(line)
        q, prev, capped, outside_for = q0.copy(), np.zeros(7), 0, 0.0
        back_by = np.max(np.maximum(lo - q0, q0 - hi) / v) + 2 * DT
        for k in range(200):
            pose, twist, _ = line.sample(k * DT)
            r = mpc.solve(q, pose, twist, dt=DT)
            qd = np.asarray(r.q_dot)
            solves, its, cut = mpc.solver_iterations
            where = f"{name}, cap {cap}, step {k} ({r.status})"
            assert its <= cap, f"{where}: {its} iterations"
            if cut:
                capped += 1
                assert r.status in ("iteration_limit", "infeasible"), where
            assert np.all(np.isfinite(qd)), where
            assert np.all(np.abs(qd) <= v * (1 + 1e-12)), f"{where}: speed {np.max(np.abs(qd) / v):.6f} of the limit"
            gave_way = {j for kind, j in r.active if kind == "acceleration"} if r.status == "infeasible" else set()
            for j in set(range(7)) - gave_way:
                assert abs(qd[j] - prev[j]) <= a * DT * (1 + 1e-9), f"{where}: joint {j} accelerates past {a}"
            inside = (q >= lo) & (q <= hi)
            q, prev = q + DT * qd, qd
            assert np.all(((q >= lo) & (q <= hi))[inside]), f"{where}: a joint left its limits"
            if not robot.within_limits(q):
                outside_for += DT
                assert outside_for <= back_by, f"{where}: still outside after {outside_for:.2f} s"
        assert capped > 0, f"{name}, cap {cap}: no step reached the cap, so nothing was tested"


def test_a_capped_plan_still_follows_the_path(robot):
    # the last iterate, not the old plan, is applied and continued: tracking close to the uncapped one
    start = robot.fk(Q0)
    end = start.copy()
    end[:3, 3] += [0.1, 0.1, 0.0]
    line = dk.Trajectory.line(start, end, duration=1.0)
    errors = {}
    for cap in (None, 2):
        limits = [C.PositionLimit(), C.VelocityLimit(), C.AccelerationLimit(np.full(7, 10.0))]
        mpc = C.MPC(robot, horizon=20, dt=DT, limits=limits, max_iterations=cap)
        mpc.set_reference(line)
        q, worst, capped = Q0.copy(), 0.0, 0
        for k in range(150):
            pose, twist, _ = line.sample(k * DT)
            r = mpc.solve(q, pose, twist, dt=DT)
            capped += mpc.solver_iterations[2]
            worst = max(worst, r.position_error)
            q = q + DT * np.asarray(r.q_dot)
        errors[cap] = (worst, capped)
    assert errors[2][1] > 0, "cap 2 was never reached"
    assert errors[2][0] <= 2.0 * errors[None][0] + 1e-3, errors


def test_a_capped_mpc_started_in_collision_leads_out(robot):
    q = Q0.copy()
    cm = dk.collision.CollisionModel.builtin(robot)
    P = np.eye(4)
    P[:3, 3] = robot.fk(q, "panda_link4")[:3, 3]
    cm.add_obstacle("ball", dk.collision.Sphere(0.06), P)
    limits = [C.PositionLimit(), C.VelocityLimit(), C.CollisionLimit(cm, 0.1, 0.02, 0.5)]
    mpc = C.MPC(robot, limits=limits, horizon=20, dt=DT, max_iterations=2)
    target = robot.fk(q)
    ball = [i for i, pair in enumerate(cm.pairs) if pair[1] == "ball"]
    statuses = set()
    for _ in range(300):
        r = mpc.solve(q, target, dt=DT)
        statuses.add(r.status)
        q = q + DT * np.asarray(r.q_dot)
        assert robot.within_limits(q)
    assert "iteration_limit" in statuses, statuses
    clearance = min(cm.distances(q).distance[i] for i in ball)
    assert clearance >= 0.02 - 1e-6, f"still {clearance:.3f} m from the ball after 3 s"


def test_the_cap_is_checked_where_it_is_set(robot):
    assert C.MPC(robot, dt=DT).max_iterations is None
    assert C.MPC(robot, dt=DT, max_iterations=C.REAL_TIME_MAX_ITERATIONS).max_iterations == 8
    for bad in (0, -1, 1001, 2.5, "8", True):
        with pytest.raises(dk.InvalidParameterError, match="max_iterations"):
            C.MPC(robot, dt=DT, max_iterations=bad)
    mpc = C.MPC(robot, dt=DT)
    mpc.max_iterations = 5
    assert mpc.max_iterations == 5
    for bad in (0, 1001, -3, 1.5, "x", False):
        with pytest.raises(dk.InvalidParameterError, match="max_iterations"):
            mpc.max_iterations = bad
    assert mpc.max_iterations == 5, "a refused cap left the old one"
    mpc.max_iterations = None
    assert mpc.max_iterations is None
    with pytest.raises(dk.InvalidParameterError, match="only an MPC"):
        C.QP(robot)._set_max_iterations(3)


def test_a_cap_set_on_a_batched_mpc_reaches_every_robot(robot):
    def make():
        return C.MPC(robot, dt=DT, limits=[C.PositionLimit(), C.VelocityLimit(), C.AccelerationLimit(np.full(7, 4.0))])

    far = robot.fk(Q0).copy()
    far[:3, 3] += [0.8, 0.0, 0.3]
    batched, single = make(), make()
    qs, q = np.stack([Q0, Q0]), Q0.copy()
    capped = 0
    for k in range(6):
        if k == 1:  # set after the batch's copies were made: it must reach them
            batched.max_iterations = 1
            single.max_iterations = 1
        rows = batched.step(qs, far, dt=DT)
        one = single.step(q, far, dt=DT)
        capped += single.solver_iterations[2]
        np.testing.assert_array_equal(rows[0], one)
        np.testing.assert_array_equal(rows[1], one)
        qs, q = qs + DT * rows, q + DT * one
    assert capped > 0, "the single controller never reached cap 1"
