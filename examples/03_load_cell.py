"""03 — A 6-axis load cell halfway along link 2 (Rust twin: crates/diffik/examples/03_load_cell.rs).

The notes' worked example: a planar 3-link arm carries a load cell halfway along its second link. Its
reading (force and moment in the cell's own frame, x along link 2) is turned into the wrench at the end
effector (the tip of link 3, in its frame) with the dual adjoint, checked against the notes' 6x6 matrix,
and then into the joint torques that hold it, tau = J^T w, checked by virtual work.
"""

import numpy as np

import diffik as dk
from diffik import statics

l1, l2, l3 = 1.0, 0.8, 0.5  # m
arm = dk.robots.planar3(l1, l2, l3)
cell = np.eye(4)
cell[0, 3] = -l2 / 2  # link2's frame sits at the end of link 2; the cell is halfway back along it
model = arm.with_tip("link2").with_tool(cell, "load_cell").with_tip("link3")

q = np.array([0.3, 0.6, -0.4])  # rad
reading = np.array([2.0, -1.0, 0.0, 0.0, 0.0, 0.5])  # [f; m] in the cell frame: N, N m

w_eff = statics.wrench_to_frame(reading, robot=model, q=q, source="load_cell", target="link3")
print("load-cell reading [f; m] (cell frame):      ", np.round(reading, 4))
print("wrench at the end effector (effector frame):", np.round(w_eff, 4))

# The notes' matrix: [[R, 0], [S(r) R, R]], R = eff_R_sensor, r = eff_r_sensor.
s3, c3 = np.sin(q[2]), np.cos(q[2])
R = np.array([[c3, s3, 0], [-s3, c3, 0], [0, 0, 1]])
lower = np.array([[0, 0, l2 / 2 * s3], [0, 0, l3 + l2 / 2 * c3], [l3 * s3, -l3 * c3 - l2 / 2, 0]])
notes = np.block([[R, np.zeros((3, 3))], [lower, R]])
print("notes' 6x6 matrix times the reading:        ", np.round(notes @ reading, 4))
assert np.allclose(w_eff, notes @ reading, atol=1e-12)

# The same wrench at the tip origin in base axes (the reference of robot.jacobian), then tau = J^T w.
T = model.fk(q)
w_world = np.concatenate([T[:3, :3] @ w_eff[:3], T[:3, :3] @ w_eff[3:]])
J = model.jacobian(q)  # (6, 3), tip origin, base axes
tau = statics.joint_torques(J, w_world)
print("wrench at the tip in base axes:             ", np.round(w_world, 4))
print("joint torques tau = J^T w (N m):            ", np.round(tau, 4))
q_dot = np.array([0.2, -0.1, 0.3])
print(f"virtual work: tau . q_dot = {tau @ q_dot:.6f}, w . (J q_dot) = {w_world @ (J @ q_dot):.6f}")
assert np.isclose(tau @ q_dot, w_world @ (J @ q_dot))

# And back: the planar wrench [fx, fy, mz] that those torques balance, through the pseudo-inverse.
rows = [0, 1, 5]
back = statics.tip_wrench(J[rows], tau)
print("tip wrench [fx, fy, mz] from tau:           ", np.round(back.wrench, 4), "near singular:", back.near_singular)
assert np.allclose(back.wrench, w_world[rows])
