"""01 — Forward kinematics and Jacobians of the Panda (Rust twin: crates/diffik/examples/01_fk_jacobian.rs).

Computes the flange pose at a configuration, the Jacobian in the three references, and checks
that J q_dot predicts how the flange moves.
"""

import numpy as np

import diffik as dk

robot = dk.robots.panda()
q = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])

T = robot.fk(q)  # (4, 4): flange (panda_link8) in the base frame panda_link0
print("flange position (m):", np.round(T[:3, 3], 4) + 0.0)  # + 0.0: -0.0 prints as 0.

J = robot.jacobian(q)  # (6, 7): rows [v; w] in base axes, velocity of the flange origin
Jb = robot.jacobian(q, reference="body")  # the same twist in flange axes
print("J (world), rows vx vy vz wx wy wz:")
print(np.round(J, 3) + 0.0)

# J q_dot predicts the flange motion over a small step dt.
q_dot = np.array([0.1, -0.2, 0.05, 0.3, 0.0, -0.1, 0.2])  # rad/s
dt = 1e-6
moved = robot.fk(q + q_dot * dt)[:3, 3] - T[:3, 3]
print("predicted v (m/s):", np.round(J[:3] @ q_dot, 6) + 0.0)
print("measured  v (m/s):", np.round(moved / dt, 6) + 0.0)
assert np.allclose(J[:3] @ q_dot, moved / dt, atol=1e-5)

# Body and world references are the same twist in other axes.
R = T[:3, :3]
assert np.allclose(Jb[:3], R.T @ J[:3]) and np.allclose(Jb[3:], R.T @ J[3:])

# Batches: (N, 7) configurations -> (N, 4, 4) poses and (N, 6, 7) Jacobians, on all cores.
Q = robot.random_configurations(10_000, seed=0)
poses, jacobians = robot.fk_jacobian(Q)
print("batch:", poses.shape, jacobians.shape)
