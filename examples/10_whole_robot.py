"""10 — Whole robots: a humanoid on a free-flyer and a hand (Rust twin: crates/diffik/examples/10_whole_robot.rs).

Talos (example-robot-data's talos_reduced.urdf) is loaded whole with a free-flyer base: q is the base
position (m) and unit quaternion (x, y, z, w), then the 32 joint angles, in Pinocchio's order; v is the
base twist in its own frame, then the joint rates. The example reads both feet and both hands, the
left foot's Jacobian (6, nv), cuts the left leg out of the tree as a chain of its own, moves the base
with integrate, takes one hand's pose and Jacobian in the other hand's frame, and the centre of mass
with its Jacobian (3, nv). Then the Allegro hand: the poses
of its four fingertips and one fingertip's Jacobian. Without example-robot-data (pip install
example-robot-data) the example says so and stops.
"""

import pathlib
import site
import sys

import numpy as np

import diffik as dk

ERD = pathlib.Path("cmeel.prefix", "share", "example-robot-data", "robots")


def mm(x: np.ndarray) -> np.ndarray:
    """`x` rounded to 0.1 mm for printing (+ 0.0 turns -0.0 into 0.0)."""
    return np.round(x, 4) + 0.0


def robot_file(relative: str) -> pathlib.Path | None:
    """`relative` under example-robot-data in one of this interpreter's site-packages, or None."""
    for base in [*site.getsitepackages(), site.getusersitepackages()]:
        path = pathlib.Path(base) / ERD / relative
        if path.is_file():
            return path
    return None


talos_urdf = robot_file("talos_data/robots/talos_reduced.urdf")
hand_urdf = robot_file("allegro_hand_description/urdf/allegro_right_hand.urdf")
if talos_urdf is None or hand_urdf is None:
    print("example-robot-data is not installed (pip install example-robot-data): nothing to load; skipped")
    sys.exit(0)

# --- Talos on a free-flyer -------------------------------------------------------------------------
talos = dk.Model.from_urdf(str(talos_urdf), floating_base="free")
print(f"Talos: {len(talos.joint_names)} joints ({talos.joint_kinds[0]} first), nq = {talos.nq}, nv = {talos.nv}")
print(f"  the left knee's value is q[{talos.idx_q('leg_left_4_joint')}], its rate v[{talos.idx_v('leg_left_4_joint')}]")

q = talos.neutral()
q[:3] = [0.1, -0.2, 1.02]  # base position in the world, m
q[3:7] = [0.0, 0.0, np.sin(0.25), np.cos(0.25)]  # base turned 0.5 rad about z
q[talos.idx_q("leg_left_4_joint")] = 0.6  # the left knee bent, rad
ends = ["left_sole_link", "right_sole_link", "gripper_left_base_link", "gripper_right_base_link"]
poses = dict(zip(talos.frame_names, talos.fk_all(q), strict=True))  # fk_all: (n_frames, 4, 4) at once
for name in ends:
    T = talos.fk(q, frame=name)  # one frame: only the joints that move it
    assert np.allclose(T, poses[name], atol=1e-12)
    print(f"  {name:<24} at {mm(T[:3, 3])} m")

# The left foot's Jacobian: (6, nv), [v; w] of the foot in world axes; columns 0..5 are the base twist's
# (linear then angular, in the base frame), the joints that do not move the foot have zero columns.
J = talos.jacobian(q, frame="left_sole_link")
support = talos.support("left_sole_link")
moving = [talos.joint_names[j] for j in support]
print(f"  left foot Jacobian {J.shape}; moved by {moving[0]} and {len(moving) - 1} leg joints")
right_arm = talos.idx_v("arm_right_1_joint")
assert np.all(J[:, right_arm : right_arm + 7] == 0.0)

# A chain cut from the tree: the left leg from the pelvis to the sole, its own 6-joint model. Its
# tip pose is the sole in the pelvis frame, which the whole tree gives as inv(T_pelvis) T_sole.
leg = talos.chain("base_link", "left_sole_link")
q_leg = np.array([q[talos.idx_q(n)] for n in leg.joint_names])
T_rel = np.linalg.inv(poses["base_link"]) @ poses["left_sole_link"]
assert np.allclose(leg.fk(q_leg), T_rel, atol=1e-12)
print(
    f"  the left leg as a chain: {leg.nq} joints, {leg.base} -> {leg.tip}, sole at {mm(T_rel[:3, 3])} m in the pelvis frame"
)

# Moving the base: v (nv,) is a body twist for the base (m/s, rad/s in the base frame) and joint rates;
# integrate(q, v * dt) keeps the quaternion unit, difference gives the v * dt back.
v = np.zeros(talos.nv)
v[0] = 0.5  # forward along the base's own x, m/s
v[5] = 0.2  # yaw rate, rad/s
dt = 0.1
q1 = talos.integrate(q, v * dt)
assert np.isclose(np.linalg.norm(q1[3:7]), 1.0) and np.allclose(talos.difference(q, q1), v * dt)
moved = talos.fk(q1, frame="base_link")[:3, 3] - poses["base_link"][:3, 3]
print(f"  after 0.1 s of 0.5 m/s forward and 0.2 rad/s yaw the base moved {mm(moved)} m")
assert np.isclose(np.linalg.norm(moved), 0.05, atol=1e-4)

# One hand in the other: the left gripper's pose in the right gripper's frame (4, 4) and its Jacobian
# (6, nv), rows [p_dot; w] in the right gripper's axes. The base's columns are zero: moving the whole
# robot does not move one hand relative to the other, nor do the legs and the torso. Checked against a small step of every joint.
T_lr, J_lr = talos.relative_jacobian(q, "gripper_left_base_link", relative_to="gripper_right_base_link")
assert np.allclose(T_lr, np.linalg.inv(poses["gripper_right_base_link"]) @ poses["gripper_left_base_link"])
dv = np.random.default_rng(0).normal(size=talos.nv) * 1e-7
T_step, _ = talos.relative_jacobian(talos.integrate(q, dv), "gripper_left_base_link", "gripper_right_base_link")
assert np.allclose(T_step[:3, 3] - T_lr[:3, 3], J_lr[:3] @ dv, atol=1e-12)
assert np.allclose(J_lr[:, :6], 0.0, atol=1e-12)
print(
    f"  left gripper in the right one: {mm(T_lr[:3, 3])} m; relative Jacobian {J_lr.shape}, "
    f"non-zero columns {np.flatnonzero(np.abs(J_lr).sum(axis=0) > 1e-12).size} (the two arms' 7 + 7 joints)"
)

# The centre of mass (3,), m in the world, and its Jacobian (3, nv): c_dot = J_c v, m/s per unit of v.
# Its first three columns are the base's linear velocity turned into the world: R_base.
c = talos.com(q)
J_c = talos.com_jacobian(q)
assert np.allclose(J_c[:, :3], poses["base_link"][:3, :3], atol=1e-12)
assert np.allclose(talos.com(talos.integrate(q, dv)) - c, J_c @ dv, atol=1e-12)
print(f"  centre of mass {mm(c)} m of {talos.mass:.2f} kg; its Jacobian {J_c.shape}")

# --- The Allegro hand -----------------------------------------------------------------------------
hand = dk.Model.from_urdf(str(hand_urdf))
tips = ["link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip"]
qh = hand.random_configurations(1, seed=3)[0]
print(f"Allegro hand: {hand.nq} joints, four fingers from {hand.base}")
for name in tips:
    print(f"  {name:<14} at {mm(hand.fk(qh, frame=name)[:3, 3])} m")
Jt = hand.jacobian(qh, frame="link_3.0_tip")  # (6, 16): only the first finger's 4 columns are non-zero
print(
    f"  the first fingertip's Jacobian {Jt.shape}, non-zero columns {np.flatnonzero(np.abs(Jt).sum(axis=0)).tolist()}"
)
assert np.flatnonzero(np.abs(Jt).sum(axis=0)).tolist() == hand.support("link_3.0_tip")
