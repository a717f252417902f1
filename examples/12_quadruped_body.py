"""12 — A quadruped moving its body over four planted feet (multi-target IK, then the QP controller).

Solo12 (example-robot-data's solo12.urdf) on a free-flyer, standing with bent knees: q (19,) is the
base position (m) and unit quaternion (x, y, z, w), then 12 joint angles; v (18,) is the base twist
in its own axes, then the joint rates. The body (``base_link``) is asked to move 3 cm forward, 2 cm
to the right, 3 cm down and to turn 5 degrees in yaw and 4 in pitch; the four feet are point contacts
(position only: a foot may roll on the ground).

1. Multi-target IK: ``dk.ik(robot, targets={"base_link": T}, fixed=feet, masks={foot: "position"})``
   solves the whole pose at once, the feet held as equality constraints of every step.
2. The QP controller steps there: a ``FrameTask`` on the body, ``FixedFrame(foot, mask="position")``
   on each foot (its linear velocity is zero, with drift feedback), a very light posture.

Each prints the body's error and each foot's drift. Without example-robot-data (pip install
example-robot-data) it says so and stops. See docs/wholebody.md.
"""

import pathlib
import site
import sys

import numpy as np

import diffik as dk
from diffik.control import QP, FixedFrame, FrameTask, PositionLimit, PostureTask, VelocityLimit

ERD = pathlib.Path("cmeel.prefix", "share", "example-robot-data", "robots")


def robot_file(relative: str) -> pathlib.Path | None:
    """`relative` under example-robot-data in one of this interpreter's site-packages, or None."""
    for base in [*site.getsitepackages(), site.getusersitepackages()]:
        path = pathlib.Path(base) / ERD / relative
        if path.is_file():
            return path
    return None


def rot(axis: int, angle: float) -> np.ndarray:
    """Rotation (3, 3) of `angle` rad about the x (0), y (1) or z (2) axis."""
    c, s = np.cos(angle), np.sin(angle)
    i, j = [k for k in range(3) if k != axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def angle_between(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """The angle (rad) of the rotation Ra^T Rb."""
    return float(np.arccos(np.clip((np.trace(Ra.T @ Rb) - 1.0) / 2.0, -1.0, 1.0)))


path = robot_file("solo_description/robots/solo12.urdf")
if path is None:
    print("example-robot-data is not installed (pip install example-robot-data): nothing to load; skipped")
    sys.exit(0)

robot = dk.Model.from_urdf(str(path), floating_base="free")
q0 = robot.neutral()
q0[2] = 0.24  # the body 24 cm above the ground, m
for leg, s in (("FL", 1), ("FR", 1), ("HL", -1), ("HR", -1)):  # knees bent, front and hind legs mirrored
    q0[robot.idx_q(f"{leg}_HFE")], q0[robot.idx_q(f"{leg}_KFE")] = 0.8 * s, -1.6 * s
feet = ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"]
feet0 = {f: robot.fk(q0, f)[:3, 3] for f in feet}

# The body's target: shifted by (3, -2, -3) cm, turned 5 deg in yaw then 4 deg in pitch (world axes).
body0 = robot.fk(q0, "base_link")
target = body0.copy()
target[:3, 3] += [0.03, -0.02, -0.03]
target[:3, :3] = rot(2, np.radians(5.0)) @ rot(1, np.radians(4.0)) @ body0[:3, :3]


def report(q: np.ndarray) -> None:
    """The body's position (mm) and orientation (deg) errors and each foot's drift from where it started."""
    T = robot.fk(q, "base_link")
    dp = 1000 * np.linalg.norm(T[:3, 3] - target[:3, 3])
    print(f"  body error {dp:.1e} mm, {np.degrees(angle_between(T[:3, :3], target[:3, :3])):.1e} deg")
    print("  feet drift " + ", ".join(f"{f} {np.linalg.norm(robot.fk(q, f)[:3, 3] - feet0[f]):.1e} m" for f in feet))


away = 1000 * np.linalg.norm(target[:3, 3] - body0[:3, 3]), np.degrees(angle_between(body0[:3, :3], target[:3, :3]))
print(
    f"Solo12 on a free-flyer: nq = {robot.nq}, nv = {robot.nv}; the body's target {away[0]:.0f} mm and {away[1]:.1f} deg away"
)

# --- 1. Multi-target IK: the body as the target, the four feet fixed as point contacts ---------------
res = dk.ik(
    robot,
    targets={"base_link": target},
    fixed=feet,
    masks={f: "position" for f in feet},  # the masks of fixed frames select their held rows
    q0=q0,
)
print(f"multi-target IK: {res.status} in {res.iterations} iterations, {1e3 * res.elapsed:.2f} ms")
report(res.q)

# --- 2. The QP controller stepping there, 10 ms per step --------------------------------------------
# 18 rates, 12 contact rows, 6 body rows: the body's motion fixes the joints' and the posture only
# regularises. Its pull toward q0 leaves a steady offset of the body (cost 1e-4: 0.5 mm), hence 1e-6.
tasks = [FrameTask("base_link", gain=2.0, target=target), PostureTask(q0, cost=1e-6)]
limits = [PositionLimit(), VelocityLimit()] + [FixedFrame(f, mask="position", gain=0.5) for f in feet]
qp = QP(robot, tasks=tasks, limits=limits)
q, dt, steps = q0.copy(), 0.01, 400
for _ in range(steps):
    r = qp.solve(q, dt=dt)
    assert r.status == "ok", r.status
    q = robot.integrate(q, r.q_dot * dt)  # integrate keeps the base quaternion unit
decay = np.exp(-2.0 * steps * dt)  # the task's law e_dot = -gain e, integrated
print(
    f"QP: {steps} steps of {dt} s (gain 2/s: e^-8 of the start is {away[0] * decay:.1e} mm, {away[1] * decay:.1e} deg)"
)
report(q)
# The two answers are different joint configurations reaching the same body pose.
print(f"  joints differ from the IK's by at most {np.degrees(np.abs(robot.difference(res.q, q)[6:]).max()):.2f} deg")
