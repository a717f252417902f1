"""14 — A mobile manipulator reaching beyond its arm: base and arm moved together (multi-target IK, QP).

Tiago (example-robot-data's tiago.urdf) loaded with ``floating_base="planar"``: the base is a planar
joint, q = (x, y, theta) (m, m, rad) then the torso, the arm, the hand and the head; its velocity
(vx, vy, w) is in the base's own axes (nq = nv = 51; the wheels and fingers do not move the hand's
grasping frame, so their columns of its Jacobian are zero). The arm starts tucked; the target is the
hand 1.5 m ahead of the robot at 0.8 m height, about 1.4 m from the shoulder: out of the arm's reach.

1. Multi-target IK with the base held (``fixed=["base_link"]``): the arm alone falls short.
2. Multi-target IK with the base free: one solve moves both.
3. The QP controller stepping there for 5 s: a ``FrameTask`` on the hand, a ``PostureTask`` on the
   torso and arm only (``joints=[...]``, so the base is free of it: the base travels, the arm stays
   near its tucked pose), the base's speed limited to 0.5 m/s and 1 rad/s.
4. The same with the base's sideways speed limited to 1e-6 m/s: a differential drive, which has to
   turn to move sideways.

Each prints the hand's error (mm, deg) and how far the base moved. Without example-robot-data
(pip install example-robot-data) it says so and stops. See docs/wholebody.md.
"""

import pathlib
import site
import sys

import numpy as np

import diffik as dk
from diffik.control import QP, FrameTask, PositionLimit, PostureTask, VelocityLimit

ERD = pathlib.Path("cmeel.prefix", "share", "example-robot-data", "robots")


def robot_file(relative: str) -> pathlib.Path | None:
    """`relative` under example-robot-data in one of this interpreter's site-packages, or None."""
    for base in [*site.getsitepackages(), site.getusersitepackages()]:
        path = pathlib.Path(base) / ERD / relative
        if path.is_file():
            return path
    return None


path = robot_file("tiago_description/robots/tiago.urdf")
if path is None:
    print("example-robot-data is not installed (pip install example-robot-data): nothing to load; skipped")
    sys.exit(0)

robot = dk.Model.from_urdf(str(path), floating_base="planar")
hand = "hand_grasping_frame"
arm = [n for n in robot.joint_names if n.startswith(("torso_", "arm_"))]
q0 = robot.neutral()  # the base at the origin, facing x
for k, angle in enumerate([0.2, -1.34, -0.2, 1.94, -1.57, 1.37, 0.0]):  # the arm tucked, rad
    q0[robot.idx_q(f"arm_{k + 1}_joint")] = angle
target = robot.fk(q0, hand)
target[:3, 3] = [1.5, 0.0, 0.8]  # the hand's orientation kept, its position 1.5 m ahead, m
shoulder = robot.fk(q0, "arm_1_link")[:3, 3]
print(
    f"Tiago on a planar base, nq = {robot.nq}: the target {np.linalg.norm(target[:3, 3] - shoulder):.2f} m from the shoulder"
)


def report(label: str, q: np.ndarray) -> None:
    """The hand's error and the base's displacement (the planar joint's q[0:3])."""
    T = robot.fk(q, hand)
    dp = 1000 * np.linalg.norm(T[:3, 3] - target[:3, 3])
    da = np.degrees(np.arccos(np.clip((np.trace(T[:3, :3].T @ target[:3, :3]) - 1) / 2, -1, 1)))
    x, y, theta = q[:3] - q0[:3]
    print(
        f"  {label:<34} hand error {dp:8.3f} mm, {da:6.3f} deg; base moved ({x:+.3f}, {y:+.3f}) m, {np.degrees(theta):+5.1f} deg"
    )


# --- 1 and 2: multi-target IK, the base held, then free ----------------------------------------------
held = dk.ik(robot, targets={hand: target}, fixed=["base_link"], q0=q0)
report(f"IK, base held: {held.status}", held.q)
free = dk.ik(robot, targets={hand: target}, q0=q0)
report(f"IK, base free: {free.status}", free.q)


# --- 3 and 4: the QP, 5 s of 10 ms steps ---------------------------------------------------------------
def drive(sideways: float) -> np.ndarray:
    """The QP's configuration after 5 s, the base's sideways speed limited to `sideways` (m/s)."""
    speed = robot.velocity_limit.copy()  # (nv,): the base's three entries are inf
    speed[:3] = [0.5, sideways, 1.0]  # vx, vy (m/s) and w (rad/s), in the base's axes
    tasks = [FrameTask(hand, gain=2.0, target=target), PostureTask(q0, cost=1e-3, joints=arm)]
    qp = QP(robot, tasks=tasks, limits=[PositionLimit(), VelocityLimit(speed)])
    q, dt = q0.copy(), 0.01
    for _ in range(500):
        r = qp.solve(q, dt=dt)
        assert r.status == "ok", r.status
        q = robot.integrate(q, r.q_dot * dt)
    return q


report("QP, holonomic base", drive(0.5))
report("QP, differential drive (|vy| 1e-6)", drive(1e-6))
