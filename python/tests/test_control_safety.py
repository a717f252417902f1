"""The hard limits of the QP and the MPC hold in every status (docs/control.md, "What is guaranteed"):
a joint started outside its limit with a task pulling outward is back inside within distance / v_max + 2 dt;
the MPC keeps its position limits when its rows conflict (a target out of reach, a tight acceleration limit;
moving obstacles); the QP's collision limit keeps the clearance measured at every step's real configuration."""

import numpy as np
import pytest

import diffik as dk

C = dk.control


@pytest.fixture(scope="module")
def robot():
    return dk.robots.panda()


def test_qp_brings_a_joint_back_from_outside_whatever_the_task_wants(robot):
    qp = C.QP(robot)
    q = robot.neutral().copy()
    q[5] = robot.upper[5] + 0.05
    target = robot.fk(robot.neutral())  # the wrist's short way to it is outward
    dt, t = 0.01, 0.0
    bound = 0.05 / robot.velocity_limit[5] + 2 * dt
    while not robot.within_limits(q):
        q = q + dt * qp.step(q, target, dt=dt)
        t += dt
        assert t <= bound, f"still outside after {t:.2f} s"
    for _ in range(300):
        q = q + dt * qp.step(q, target, dt=dt)
        assert robot.within_limits(q)


def test_mpc_keeps_position_limits_with_a_target_out_of_reach(robot):
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    dt = 0.01
    mpc = C.MPC(
        robot, horizon=20, dt=dt, limits=[C.PositionLimit(), C.VelocityLimit(), C.AccelerationLimit(np.full(7, 4.0))]
    )
    q = robot.neutral().copy()
    start = robot.fk(q)
    end = start.copy()
    end[:3, 3] += [0.8, 0.0, 0.3]  # out of reach
    line = dk.Trajectory.line(start, end, duration=2.0)
    mpc.set_reference(line)
    for k in range(300):
        pose, twist, _ = line.sample(k * dt)
        result = mpc.solve(q, pose, twist, dt=dt)
        q = q + dt * np.asarray(result.q_dot)
        assert np.all(q >= lo) and np.all(q <= hi), (
            f"step {k} ({result.status}): outside by {np.max(np.maximum(lo - q, q - hi)):.3g} rad"
        )


def test_mpc_with_moving_balls_keeps_position_limits(robot):
    rng = np.random.default_rng(3)
    lo, hi = robot.lower, robot.upper
    cm = dk.collision.CollisionModel.builtin(robot)
    for i in range(2):
        P = np.eye(4)
        P[0, 3] = 5 + i
        cm.add_obstacle(f"b{i}", dk.collision.Sphere(0.06), P)
    mpc = C.MPC(
        robot,
        limits=[
            C.PositionLimit(),
            C.VelocityLimit(),
            C.AccelerationLimit(np.full(7, 10.0)),
            C.CollisionLimit(cm, 0.1, 0.02, 0.5),
        ],
        horizon=10,
        dt=0.01,
        clearance_cost=0.1,
    )
    x = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    target = robot.fk(x)
    for k in range(600):
        if k % 300 == 0:
            target = robot.fk(robot.random_configurations(1, seed=k)[0])
            target[:3, 3] += rng.normal(size=3) * rng.choice([0.0, 1.0])
            for i in range(2):
                P = np.eye(4)
                P[:3, 3] = robot.fk(x, rng.choice(robot.frame_names[3:]))[:3, 3] + rng.normal(size=3) * 0.2
                mpc.set_obstacle_pose(f"b{i}", P)
                mpc.set_obstacle_velocity(f"b{i}", rng.normal(size=3) * 0.2)
        r = mpc.solve(x, target, dt=0.01)
        x = x + 0.01 * np.asarray(r.q_dot)
        assert np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12), f"step {k} ({r.status}): left a joint limit"


def test_qp_collision_limit_keeps_the_clearance_and_does_not_chatter(robot):
    q = np.array([0.10055, -0.18227, 0.15328, -2.09524, -0.0281, 1.83048, 0.65136])
    start = robot.fk(q)
    end = start.copy()
    end[:3, 3] += [0.32722, 0.12189, 0.0]
    line = dk.Trajectory.waypoints(np.stack([start, end, end]), duration=2.0)
    ball = np.eye(4)
    ball[:3, 3] = 0.5 * (start[:3, 3] + end[:3, 3]) - [0, 0, 0.1099]
    cm = dk.collision.CollisionModel.builtin(robot)
    cm.add_obstacle("ball", dk.collision.Sphere(0.04593), ball)
    safety = 0.02
    qp = C.QP(
        robot,
        limits=[C.PositionLimit(), C.VelocityLimit(), C.CollisionLimit(cm, influence=0.1, safety=safety, gain=0.5)],
    )
    rates = []
    for k in range(401):
        pose, tw, _ = line.sample(0.01 * k)
        v = qp.step(q, pose, tw, dt=0.01)
        q = q + 0.01 * v
        rates.append(v)
        # the distance at the configuration the robot is really in, from a query of its own
        assert cm.min_distance(q) >= safety - 1e-7, f"step {k}: {cm.min_distance(q)}"
    last = np.asarray(rates[200:])
    flips = sum(
        1
        for a, b in zip(last[1:], last[:-1], strict=True)
        if a @ b < -0.5 * np.linalg.norm(a) * np.linalg.norm(b) and np.linalg.norm(a) > 0.3
    )
    assert flips <= 5, f"the rates reversed {flips} times in the last 2 s"


def test_mpc_started_in_collision_leads_out(robot):
    # the elbow inside a ball: three pairs inside it, pulling apart under the linearisation
    q = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    cm = dk.collision.CollisionModel.builtin(robot)
    P = np.eye(4)
    P[:3, 3] = robot.fk(q, "panda_link4")[:3, 3]
    cm.add_obstacle("ball", dk.collision.Sphere(0.06), P)
    limits = [C.PositionLimit(), C.VelocityLimit(), C.CollisionLimit(cm, 0.1, 0.02, 0.5)]
    mpc = C.MPC(robot, limits=limits, horizon=10, dt=0.01)
    target = robot.fk(q)
    ball = [i for i, pair in enumerate(cm.pairs) if pair[1] == "ball"]
    x = q.copy()
    for _ in range(300):
        r = mpc.solve(x, target, dt=0.01)
        x = x + 0.01 * np.asarray(r.q_dot)
        assert robot.within_limits(x)
    clearance = min(cm.distances(x).distance[i] for i in ball)
    assert clearance >= 0.02 - 1e-6, f"still {clearance:.3f} m from the ball after 3 s"


def test_a_second_frame_task_of_a_qp_and_an_mpc_can_be_retargeted(robot):
    # the hand and the elbow (link 4) each with a target: moving the elbow's target moves the elbow
    q = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    hand = C.FrameTask(position_cost=1.0, orientation_cost=0.0)
    elbow = C.FrameTask("panda_link4", position_cost=1.0, orientation_cost=0.0)
    goal = robot.fk(q, "panda_link4").copy()
    goal[:3, 3] += [0.0, 0.1, 0.0]
    for make in (lambda: C.QP(robot, tasks=[hand, elbow]), lambda: C.MPC(robot, tasks=[hand, elbow], dt=0.01)):
        ctl = make()
        ctl.set_task_target(1, goal)
        x = q.copy()
        for _ in range(200):
            x = x + 0.01 * ctl.step(x, robot.fk(q), dt=0.01)
        before = np.linalg.norm(robot.fk(q, "panda_link4")[:3, 3] - goal[:3, 3])
        after = np.linalg.norm(robot.fk(x, "panda_link4")[:3, 3] - goal[:3, 3])
        assert after < 0.5 * before, f"{type(ctl).__name__}: the elbow stayed ({before:.3f} -> {after:.3f} m)"
        with pytest.raises(dk.InvalidParameterError, match="frame task 2 does not exist"):
            ctl.set_task_target(2, goal)
