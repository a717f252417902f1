"""The QP controller's collision limit on a whole robot: Talos on a free flyer, both feet fixed, the
centre of mass held, its hands driven through each other (each hand's target where the other one
starts), with a sphere on each gripper; and a hand driven through a ball in the world. At every step
the clearance is measured independently of diffik's collision code (sphere centres from ``robot.fk``)
and must keep the guarantee docs/control.md states for status ``"ok"``: at least the safety distance
less 1e-7 m. The same QP without the collision limit goes through (so the check can fail)."""

from __future__ import annotations

import numpy as np
import pytest
from _pin_pairs import urdf

import diffik as dk
from diffik.control import QP, CollisionLimit, ComTask, FixedFrame, FrameTask, PositionLimit, PostureTask, VelocityLimit

DT = 0.01
FEET = ("left_sole_link", "right_sole_link")
HANDS = ("gripper_left_base_link", "gripper_right_base_link")
RADIUS = 0.06  # m, the sphere on each gripper
INFLUENCE, SAFETY, GAIN = 0.1, 0.02, 0.5
PROMISE = 1e-7  # m, the collision limit's tolerance (docs/control.md)


def talos() -> tuple[dk.Model, np.ndarray]:
    robot = dk.Model.from_urdf(urdf("talos"), floating_base="free")
    q = robot.neutral()
    q[2] = 1.02
    for side in ("left", "right"):
        for k, v in (("3", -0.411354), ("4", 0.859395), ("5", -0.448041)):
            q[robot.idx_q(f"leg_{side}_{k}_joint")] = v
        q[robot.idx_q(f"arm_{side}_4_joint")] = -0.8  # elbows bent
    return robot, q


def qp(robot, q0, targets, collision=None):
    hands = [FrameTask(h, orientation_cost=0.0, gain=5.0, target=T) for h, T in zip(HANDS, targets, strict=True)]
    limits = [PositionLimit(), VelocityLimit(), FixedFrame(FEET[0]), FixedFrame(FEET[1])]
    if collision is not None:
        limits.append(CollisionLimit(collision, INFLUENCE, SAFETY, GAIN))
    tasks = [*hands, ComTask(cost=10.0, gain=2.0), PostureTask(q0, cost=1e-3)]
    return QP(robot, tasks=tasks, limits=limits)


def run(robot, ctrl, q, clearance, steps=150):
    """(smallest clearance, statuses, largest foot speed) over `steps` steps from q."""
    smallest, statuses, foot = np.inf, set(), 0.0
    for _ in range(steps):
        r = ctrl.solve(q, dt=DT)
        statuses.add(r.status)
        foot = max(foot, *(np.abs(robot.jacobian(q, f) @ r.q_dot).max() for f in FEET))
        q = robot.integrate(q, r.q_dot * DT)
        smallest = min(smallest, clearance(q))
    return smallest, statuses, foot


def test_talos_hands_are_kept_apart_on_a_free_flyer():
    robot, q0 = talos()
    spheres = [(h, dk.collision.Sphere(RADIUS)) for h in HANDS]
    cm = dk.collision.CollisionModel(robot, geometries=spheres)
    assert len(cm.pairs) == 1, cm.pairs  # the two hands are paired on the tree

    def clearance(q):
        return float(np.linalg.norm(robot.fk(q, HANDS[0])[:3, 3] - robot.fk(q, HANDS[1])[:3, 3]) - 2 * RADIUS)

    start = [robot.fk(q0, h) for h in HANDS]
    targets = [start[1].copy(), start[0].copy()]  # each hand where the other one starts
    targets[0][:3, :3], targets[1][:3, :3] = start[0][:3, :3], start[1][:3, :3]
    assert clearance(q0) > INFLUENCE
    guarded, statuses, foot = run(robot, qp(robot, q0, targets, cm), q0.copy(), clearance)
    free, _, _ = run(robot, qp(robot, q0, targets), q0.copy(), clearance)
    assert statuses == {"ok"}, statuses
    assert guarded >= SAFETY - PROMISE, guarded
    assert guarded <= SAFETY + 0.01, f"the hands stopped {guarded} m apart, far from the safety distance"
    assert free < 0.0, f"without the limit the hands should pass through each other, came to {free} m"
    assert foot <= 1e-9, foot


def test_talos_hand_is_kept_off_a_ball_in_the_world():
    robot, q0 = talos()
    cm = dk.collision.CollisionModel(robot, geometries=[(HANDS[0], dk.collision.Sphere(RADIUS))])
    start = [robot.fk(q0, h) for h in HANDS]
    ball_r = 0.05
    centre = start[0][:3, 3] + [0.2, 0.0, 0.0]
    pose = np.eye(4)
    pose[:3, 3] = centre
    cm.add_obstacle("ball", dk.collision.Sphere(ball_r), pose)

    def clearance(q):
        return float(np.linalg.norm(robot.fk(q, HANDS[0])[:3, 3] - centre) - RADIUS - ball_r)

    targets = [start[0].copy(), start[1]]
    targets[0][:3, 3] += [0.4, 0.0, 0.0]  # through the ball
    guarded, statuses, foot = run(robot, qp(robot, q0, targets, cm), q0.copy(), clearance)
    free, _, _ = run(robot, qp(robot, q0, targets), q0.copy(), clearance)
    assert statuses == {"ok"}, statuses
    assert guarded >= SAFETY - PROMISE, guarded
    assert free < 0.0, free
    assert foot <= 1e-9, foot


def test_a_collision_limit_with_a_support_polygon_is_refused():
    robot, q0 = talos()
    cm = dk.collision.CollisionModel(robot, geometries=[(HANDS[0], dk.collision.Sphere(RADIUS))])
    limits = [CollisionLimit(cm), dk.control.SupportPolygonLimit(list(FEET)), FixedFrame(FEET[0])]
    with pytest.raises(dk.InvalidParameterError, match="support polygon"):
        QP(robot, tasks=[FrameTask(HANDS[0], target=robot.fk(q0, HANDS[0]))], limits=limits)
