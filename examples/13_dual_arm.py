"""13 — Two arms carrying one box: the hands' relative pose kept while the box moves (QP controller).

Baxter (example-robot-data's baxter.urdf) on its fixed base: 17 joint values (the head, two 7-joint
arms, two grippers whose second fingers mimic the first). A box 30 cm wide in front of the robot is
held by both grippers, one on each side, facing each other; the grasp is found by multi-target IK
(``dk.ik(robot, targets={left: T_l, right: T_r})``). Then the box moves and the QP follows it:

- a ``FrameTask`` per hand follows its side of the box (the box's motion as the feed-forward twist);
- a ``RelativeFrameTask(left, root=right)`` keeps the left gripper's pose in the right gripper's frame
  at the grasp's: that is what holds the box. It is the first priority level, the hands' tasks the
  second, so where the arms cannot follow the box the hands fall short together instead of apart.

1. The box is lifted 10 cm and turned 20 degrees about the vertical in 2 s (the arms can follow).
2. The box is pulled 10 cm further forward too, which takes the right wrist (``right_w1``) to its
   limit: with the relative task the grip holds; without it (hands' tasks only) the left hand reaches
   its side, the right one falls short, and the box would be dropped.

Each run prints the grip error, the left gripper's position error in the right gripper's frame
(largest along the way and at the end), each hand's error from its side of the box and the arm joints
held at a limit at the end (``ControlResult.active``). Without example-robot-data (pip install
example-robot-data) it says so and stops. See docs/wholebody.md.
"""

import pathlib
import site
import sys

import numpy as np

import diffik as dk
from diffik.control import QP, FrameTask, PositionLimit, PostureTask, RelativeFrameTask, VelocityLimit

ERD = pathlib.Path("cmeel.prefix", "share", "example-robot-data", "robots")


def robot_file(relative: str) -> pathlib.Path | None:
    """`relative` under example-robot-data in one of this interpreter's site-packages, or None."""
    for base in [*site.getsitepackages(), site.getusersitepackages()]:
        path = pathlib.Path(base) / ERD / relative
        if path.is_file():
            return path
    return None


def pose(R: np.ndarray, p: list | np.ndarray) -> np.ndarray:
    """The (4, 4) pose of rotation `R` (3, 3) and origin `p` (m)."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


path = robot_file("baxter_description/urdf/baxter.urdf")
if path is None:
    print("example-robot-data is not installed (pip install example-robot-data): nothing to load; skipped")
    sys.exit(0)

robot = dk.Model.from_urdf(str(path))
hands = ("left_gripper", "right_gripper")

# The grasp in the box's frame: each gripper's approach axis z points at the box's centre, 15 cm away.
# Rotations by their columns, the gripper's x, y, z in the box's axes; x points back at the robot.
grasp = {
    "left_gripper": pose(np.column_stack([[-1, 0, 0], [0, 0, -1], [0, -1, 0]]), [0.0, 0.15, 0.0]),
    "right_gripper": pose(np.column_stack([[-1, 0, 0], [0, 0, 1], [0, 1, 0]]), [0.0, -0.15, 0.0]),
}
relative = np.linalg.inv(grasp["right_gripper"]) @ grasp["left_gripper"]  # the left hand in the right one
box0 = pose(np.eye(3), [0.6, 0.0, 0.15])  # 60 cm ahead of the base, 15 cm up, m

res = dk.ik(robot, targets={h: box0 @ grasp[h] for h in hands}, q0=robot.neutral())
assert res.success, res.status
q_grasp = res.q
arm_joint = {robot.idx_v(n): n for n in robot.joint_names if n.startswith(("left_", "right_"))}  # v index -> name
print(f"Baxter, nq = {robot.nq}: the grasp by multi-target IK, {res.status} in {res.iterations} iterations")


def box_at(t: float, shift: np.ndarray, turn: float, duration: float = 2.0):
    """The box's pose (4, 4), linear and angular velocity (3,) at time t: a smooth move by `shift` (m)
    and `turn` (rad) about the vertical, s(t) = (1 - cos(pi t / duration)) / 2, then at rest."""
    u = min(t / duration, 1.0)
    s, s_dot = 0.5 - 0.5 * np.cos(np.pi * u), (0.5 * np.pi / duration * np.sin(np.pi * u) if u < 1.0 else 0.0)
    B = pose(rot_z(turn * s), box0[:3, 3] + shift * s)
    return B, shift * s_dot, np.array([0.0, 0.0, turn * s_dot])


def carry(shift: list, turn_deg: float, keep_grip: bool) -> None:
    """Follows the box for 3 s (2 s of motion, 1 s at rest); prints the grip's and the hands' errors."""
    shift, turn = np.array(shift), np.radians(turn_deg)
    hand_tasks = [FrameTask(h, gain=5.0, target=box0 @ grasp[h]) for h in hands]
    level2 = [*hand_tasks, PostureTask(q_grasp, cost=1e-4)]
    grip = RelativeFrameTask("left_gripper", root="right_gripper", gain=10.0, target=relative)
    qp = QP(robot, tasks=[[grip], level2] if keep_grip else level2, limits=[PositionLimit(), VelocityLimit()])

    q, dt, worst = q_grasp.copy(), 0.01, 0.0
    for k in range(300):
        B, v, w = box_at(k * dt, shift, turn)
        for task, h in zip(hand_tasks, hands, strict=True):
            T = B @ grasp[h]  # the hand's side of the box; its origin moves at v + w x (p - p_box)
            task.set_target(T, np.r_[v + np.cross(w, T[:3, 3] - B[:3, 3]), w])
        r = qp.solve(q, dt=dt)
        assert r.status == "ok", r.status
        q = robot.integrate(q, r.q_dot * dt)
        T_rel = np.linalg.inv(robot.fk(q, hands[1])) @ robot.fk(q, hands[0])
        worst = max(worst, np.linalg.norm(T_rel[:3, 3] - relative[:3, 3]))

    at_limit = [arm_joint[i] for kind, i in r.active if kind.startswith("position") and i in arm_joint]
    label = "relative task first" if keep_grip else "hands' tasks only   "
    hand_err = [1000 * np.linalg.norm(robot.fk(q, h)[:3, 3] - (B @ grasp[h])[:3, 3]) for h in hands]
    print(
        f"  {label}: grip error {1000 * worst:6.3f} mm at worst, {1000 * np.linalg.norm(T_rel[:3, 3] - relative[:3, 3]):6.3f} mm"
        f" at the end\n    hands {hand_err[0]:.1f} and {hand_err[1]:.1f} mm from the box's sides; joints at a limit: {at_limit}"
    )


print("1. the box lifted 10 cm and turned 20 deg in 2 s:")
carry([0.0, 0.0, 0.10], 20.0, keep_grip=True)
print("2. and 10 cm further forward, beyond the arms' reach:")
carry([0.10, 0.0, 0.10], 20.0, keep_grip=True)
carry([0.10, 0.0, 0.10], 20.0, keep_grip=False)
