"""Batched control steps keep each robot's state: a batch of N equals N controllers stepped alike, call
after call, to the last bit; an MPC refuses a period other than its own; no control call has a default
``dt``; a batch too big for memory is a MemoryError, not an abort."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from conftest import ball_scene

import diffik as dk

C = dk.control
DT = 0.01
ROWS = 4
CALLS = 6
Q0 = np.array([0.1, -0.3, 0.0, -2.0, 0.0, 1.8, 0.78])


@pytest.fixture(scope="module")
def panda() -> dk.Model:
    return dk.robots.panda()


def starts() -> np.ndarray:
    qs = np.tile(Q0, (ROWS, 1))
    qs[:, 0] += 0.05 * np.arange(ROWS)
    qs[:, 2] -= 0.03 * np.arange(ROWS)
    return qs


def targets(robot: dk.Model, qs0: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Each robot's target at call ``k``: 15 cm ahead of its start and moving on, and its twist."""
    speed = 0.05 * (1.0 + np.arange(ROWS))
    T = np.stack([robot.fk(q) for q in qs0])
    T[:, 0, 3] += 0.15 + speed * DT * k
    T[:, 1, 3] += 0.02 * np.arange(ROWS)
    T[:, 2, 3] -= 0.05
    twists = np.zeros((ROWS, 6))
    twists[:, 0] = speed
    return T, twists


def acceleration_limited_qp(robot: dk.Model) -> C.Controller:
    limits = [C.PositionLimit(), C.VelocityLimit(), C.AccelerationLimit(np.full(7, 5.0))]
    return C.QP(robot, limits=limits)


def collision_qp(robot: dk.Model) -> C.Controller:
    cm, _ = ball_scene(robot, robot.fk(starts()[2])[:3, 3] + [0.09, 0.0, -0.03], 0.03)
    limits = [C.PositionLimit(), C.VelocityLimit(), C.AccelerationLimit(np.full(7, 20.0))]
    return C.QP(robot, limits=[*limits, C.CollisionLimit(cm, 0.1, 0.02, 0.5)])


def priority(robot: dk.Model) -> C.Controller:
    c = C.TaskPriority(robot, [C.FrameTask(), C.FrameTask("panda_link4", orientation_cost=0.0)])
    elbow = robot.fk(Q0, frame="panda_link4")
    elbow[2, 3] += 0.05
    c.set_task_target(1, elbow)
    return c


def mpc(horizon: int):
    def make(robot: dk.Model) -> C.Controller:
        limits = [C.PositionLimit(), C.VelocityLimit(), C.AccelerationLimit(np.full(7, 10.0))]
        return C.MPC(robot, limits=limits, horizon=horizon, dt=DT)

    return make


def mpc_on_a_line(robot: dk.Model) -> C.Controller:
    c = mpc(12)(robot)
    start = robot.fk(Q0)
    end = start.copy()
    end[:3, 3] += [0.1, 0.05, 0.0]
    c.set_reference(dk.Trajectory.line(start, end, duration=0.3))
    return c


CONTROLLERS = {
    "qp-acceleration": acceleration_limited_qp,
    "qp-collision": collision_qp,
    "clik": lambda robot: C.CLIK(robot),
    "priority": priority,
    "mpc-band": mpc(12),
    "mpc-dense": mpc(5),
    "mpc-reference": mpc_on_a_line,
}


def run_both(robot: dk.Model, make, calls: int = CALLS, between=None) -> list[np.ndarray]:
    """Steps one controller as a batch of ROWS robots ``calls`` times and ROWS controllers one by one
    alike (every robot following its own rates); asserts the rates equal to the bit at every call.
    ``between(k, controller)`` changes a setting before call ``k`` on all of them. Returns the rates."""
    batch = make(robot)
    singles = [make(robot) for _ in range(ROWS)]
    qs = starts()
    qs0 = qs.copy()
    rates = []
    for k in range(calls):
        if between is not None:
            for c in [batch, *singles]:
                between(k, c)
        T, twists = targets(robot, qs0, k)
        many = batch.step(qs, T, twists, dt=DT)
        one = np.stack([c.step(qs[r], T[r], twists[r], dt=DT) for r, c in enumerate(singles)])
        np.testing.assert_array_equal(many, one, err_msg=f"call {k}")
        rates.append(one)
        qs = qs + DT * one
    assert batch.batch_size == ROWS
    return rates


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_a_batch_equals_single_controllers_stepped_alike(panda, name):
    run_both(panda, CONTROLLERS[name])


def test_settings_reach_every_robot_of_a_batch(panda):
    """An obstacle moved (QP) or a task retargeted (TaskPriority) after the batch was made moves for every
    robot."""

    def move_ball(k: int, c: C.Controller) -> None:
        if k == 3:
            pose = np.eye(4)
            pose[:3, 3] = panda.fk(starts()[1])[:3, 3] + [0.07, 0.0, 0.0]
            c.set_obstacle_pose("ball", pose)

    run_both(panda, collision_qp, between=move_ball)

    def retarget(k: int, c: C.Controller) -> None:
        if k == 2:
            elbow = panda.fk(Q0, frame="panda_link4")
            elbow[1, 3] -= 0.05
            c.set_task_target(1, elbow)

    run_both(panda, priority, between=retarget)


def test_a_batched_acceleration_limit_lets_each_robot_speed_up(panda):
    """Forgetting the previous rates at every call held every robot within ``a dt`` of rest forever."""
    a = 5.0
    rates = np.array(run_both(panda, acceleration_limited_qp, calls=12))
    accelerations = np.abs(np.diff(np.concatenate([np.zeros((1, ROWS, 7)), rates]), axis=0)) / DT
    assert accelerations.max() <= a * (1 + 1e-9)
    assert np.abs(rates).max() > 5 * a * DT, np.abs(rates).max()


def test_another_batch_size_is_refused_until_reset_batch(panda):
    qp = acceleration_limited_qp(panda)
    T = panda.fk(Q0)
    T[0, 3] += 0.2
    assert qp.batch_size == 0
    qp.step(np.tile(Q0, (3, 1)), T, dt=DT)
    assert qp.batch_size == 3
    with pytest.raises(dk.InvalidParameterError, match=r"batch of 3 robots.*given 4.*reset_batch\(\)"):
        qp.step(np.tile(Q0, (4, 1)), T, dt=DT)
    qp.reset_batch()
    assert qp.batch_size == 0
    first = qp.step(np.tile(Q0, (4, 1)), T, dt=DT)
    second = qp.step(np.tile(Q0, (4, 1)), T, dt=DT)
    assert np.abs(second).max() > np.abs(first).max()
    # row 2 starts over from the controller's own state (fresh: at rest), the others go on
    qp.reset_batch([2])
    third = qp.step(np.tile(Q0, (4, 1)), T, dt=DT)
    np.testing.assert_array_equal(third[2], first[2])
    assert np.abs(third[0]).max() > np.abs(second[0]).max()
    with pytest.raises(dk.InvalidParameterError, match="row 4 is not in the batch of 4"):
        qp.reset_batch([4])
    # single steps use the controller itself, not the batch's copies
    np.testing.assert_array_equal(qp.step(Q0, T, dt=DT), first[0])
    # no rows: nothing to keep, no error
    assert qp.step(np.zeros((0, 7)), T, dt=DT).shape == (0, 7)


def test_an_mpc_refuses_a_period_other_than_its_own(panda):
    m = C.MPC(panda, horizon=5, dt=DT)
    T = panda.fk(Q0)
    T[0, 3] += 0.05
    message = r"built with dt=0\.01 s .*stepped with dt=0\.001 s.*control period"
    with pytest.raises(dk.InvalidParameterError, match=message):
        m.step(Q0, T, dt=0.001)
    with pytest.raises(dk.InvalidParameterError, match=message):
        m.solve(Q0, T, dt=0.001)
    with pytest.raises(dk.InvalidParameterError, match=message):
        m.step(np.tile(Q0, (2, 1)), T, dt=0.001)
    line = dk.Trajectory.line(panda.fk(Q0), T, duration=0.05)
    with pytest.raises(dk.InvalidParameterError, match=message):
        C.track(panda, line, m, 0.001, Q0)
    m.step(Q0, T, dt=DT * (1 + 1e-12))
    assert C.MPC(panda, horizon=5, dt=0.001).solve(Q0, T, dt=0.001).status == "ok"


@pytest.mark.parametrize("method", ["step", "solve"])
def test_no_control_call_has_a_default_period(panda, method):
    c = C.CLIK(panda)
    T = panda.fk(Q0)
    with pytest.raises(TypeError, match="dt"):
        getattr(c, method)(Q0, T)
    with pytest.raises(TypeError):
        getattr(c, method)(Q0, T, None, 0.01)
    getattr(c, method)(Q0, T, None, dt=0.01)
    getattr(c, method)(q=Q0, target=T, target_twist=None, dt=0.01)


def test_a_batch_too_big_for_memory_is_a_memory_error(tmp_path):
    """A million MPCs (a few MB each) in a process limited to 2 GB: a MemoryError naming the sizes, raised
    before the copies are made, and the process goes on."""
    code = textwrap.dedent(
        """
        import resource
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))
        import numpy as np, diffik as dk
        robot = dk.robots.panda()
        q = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
        m = dk.control.MPC(robot, horizon=20)
        try:
            m.step(np.tile(q, (1_000_000, 1)), robot.fk(q), dt=0.01)
            print("STEPPED")
        except MemoryError as e:
            print("MEMORY", e)
        print("BATCH", m.batch_size, m.step(np.tile(q, (3, 1)), robot.fk(q), dt=0.01).shape)
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "MEMORY a batch of 1000000 robots keeps one copy of the controller per robot" in out.stdout
    assert "BATCH 0 (3, 7)" in out.stdout, out.stdout
