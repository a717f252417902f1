"""11 — A humanoid reaching with both hands, its feet fixed and its centre of mass kept (QP controller).

Talos (example-robot-data's talos_reduced.urdf) on a free-flyer: two ``FrameTask`` pull the hands to
targets 10-15 cm away, ``FixedFrame`` holds both soles (six equality rows each, kept in every status),
``ComTask`` keeps the centre of mass where it starts, a light ``PostureTask`` keeps the rest near the
stance, within the joints' position and velocity limits. The rates ``v`` (nv,) move ``q`` (nq,) through
``robot.integrate(q, v * dt)``, which keeps the base quaternion unit. The feet's twist is zero at every
step (``J v = 0``); ``FixedFrame(gain=0.5)`` also feeds back the integration's second-order drift. The
example prints each foot's drift, the hands' errors and the centre of mass. Without example-robot-data
(pip install example-robot-data) it says so and stops. See docs/wholebody.md.
"""

import pathlib
import site
import sys

import numpy as np

import diffik as dk
from diffik.control import QP, ComTask, FixedFrame, FrameTask, PositionLimit, PostureTask, VelocityLimit

ERD = pathlib.Path("cmeel.prefix", "share", "example-robot-data", "robots")


def robot_file(relative: str) -> pathlib.Path | None:
    """`relative` under example-robot-data in one of this interpreter's site-packages, or None."""
    for base in [*site.getsitepackages(), site.getusersitepackages()]:
        path = pathlib.Path(base) / ERD / relative
        if path.is_file():
            return path
    return None


path = robot_file("talos_data/robots/talos_reduced.urdf")
if path is None:
    print("example-robot-data is not installed (pip install example-robot-data): nothing to load; skipped")
    sys.exit(0)

robot = dk.Model.from_urdf(str(path), floating_base="free")
q = robot.neutral()
q[2] = 1.02  # the pelvis above the ground, m
for side in ("left", "right"):  # knees bent
    for k, angle in (("3", -0.41), ("4", 0.86), ("5", -0.45)):
        q[robot.idx_q(f"leg_{side}_{k}_joint")] = angle
feet = ("left_sole_link", "right_sole_link")
hands = ("gripper_left_base_link", "gripper_right_base_link")

# targets: each hand 10 cm forward, the left one 5 cm up too, orientations kept
targets = []
for hand, shift in zip(hands, ([0.10, 0.0, 0.05], [0.10, 0.0, 0.0]), strict=True):
    T = robot.fk(q, hand)
    T[:3, 3] += shift
    targets.append(T)

tasks = [
    FrameTask(hands[0], gain=2.0, target=targets[0]),
    FrameTask(hands[1], gain=2.0, target=targets[1]),
    ComTask(cost=10.0, gain=2.0),  # held where the first step finds it
    PostureTask(q, cost=1e-3),
]
limits = [PositionLimit(0.5), VelocityLimit(), FixedFrame(feet[0], gain=0.5), FixedFrame(feet[1], gain=0.5)]
qp = QP(robot, tasks=tasks, limits=limits)

dt, steps = 0.01, 300
feet0 = [robot.fk(q, f) for f in feet]
com0 = robot.com(q)
worst_twist = 0.0
for _ in range(steps):
    r = qp.solve(q, dt=dt)  # the tasks carry their targets: no target argument
    assert r.status == "ok", r.status
    worst_twist = max(worst_twist, *(np.abs(robot.jacobian(q, f) @ r.q_dot)[:3].max() for f in feet))
    q = robot.integrate(q, r.q_dot * dt)

print(f"Talos QP: {steps} steps of {dt} s, nq = {robot.nq}, nv = {robot.nv}")
for f, T0 in zip(feet, feet0, strict=True):
    drift = np.linalg.norm(robot.fk(q, f)[:3, 3] - T0[:3, 3])
    print(f"  {f:<16} drift {drift:.1e} m")
print(f"  largest foot speed along the way {worst_twist:.1e} m/s (the drift feedback)")
for h, T in zip(hands, targets, strict=True):
    print(f"  {h:<24} {1000 * np.linalg.norm(robot.fk(q, h)[:3, 3] - T[:3, 3]):.1f} mm from its target")
com = robot.com(q)
print(f"  centre of mass {np.round(com, 4) + 0.0} m (moved {1000 * np.linalg.norm(com - com0):.2f} mm)")
print(f"  base quaternion norm - 1 = {np.linalg.norm(q[3:7]) - 1.0:.1e}")
