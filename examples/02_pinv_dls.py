"""02 — Pseudo-inverse against damped least squares near a singularity (Rust twin:
crates/diffik/examples/02_pinv_dls.rs).

The planar 2-link arm (l1 = l2 = 1 m) is asked for a constant tip velocity of 0.1 m/s straight out along
the arm, from a reach of 1.6 m towards the workspace boundary at 2 m, where the arm is stretched
(theta2 = 0, a boundary singularity: the tip cannot move along the arm). Each method integrates its own
joint angles (resolved rates, Euler steps of 10 ms):

- pinv: q_dot = J^+ x_dot. Exact tracking while it can, then the joint rates blow up as theta2 -> 0;
- dls: q_dot = J^T (J J^T + lambda^2 I)^-1 x_dot with lambda = 0.05: ||q_dot|| <= ||x_dot|| / (2 lambda) = 1
  rad/s always, at the price of a tracking error near the singularity;
- dls_adaptive: lambda grows from 0 only once sigma_min < 0.1 (up to lambda_max = 0.05): exact tracking
  far from the singularity, bounded rates near it. Its gain sigma / (sigma^2 + lambda(sigma)^2) peaks at
  1 / (2 lambda_max sqrt(1 - (lambda_max / threshold)^2)), about 11.5 here, so ||q_dot|| <= 1.15 rad/s.

Past t = 4 s the target is out of reach: the damped methods stop at the boundary with the tracking error
equal to the commanded speed, while the pseudo-inverse, asking for 65 rad/s at theta2 = 0.003, has jumped
the elbow through theta2 = 0 in one Euler step (the integration drift of resolved-rate control).
"""

import numpy as np

import diffik as dk
from diffik import linalg as la

robot = dk.robots.planar2(1.0, 1.0)
dt, steps = 0.01, 500  # 5 s: the boundary is reached at t = 4 s
theta1 = 0.3
q0 = np.array([theta1, 2 * np.arccos(0.8)])  # reach 1.6 m
q0[0] -= q0[1] / 2  # tip on the line at angle theta1
direction = np.array([np.cos(theta1), np.sin(theta1)])
x_dot = 0.1 * direction  # m/s, constant

methods = {
    "pinv": lambda J: la.pinv(J),
    "dls": lambda J: la.dls(J, 0.05),
    "dls_adaptive": lambda J: la.dls_adaptive(J, threshold=0.1, lambda_max=0.05),
}

rows = {name: [] for name in methods}
for name, inverse in methods.items():
    q = q0.copy()
    for k in range(steps + 1):
        J = robot.jacobian(q)[:2]  # (2, 2): rows x, y of the tip velocity
        q_dot = inverse(J) @ x_dot
        rows[name].append((k * dt, q[1], np.linalg.norm(q_dot), np.linalg.norm(J @ q_dot - x_dot)))
        q = q + dt * q_dot

print("planar 2-link, tip velocity 0.1 m/s along the arm towards the stretched pose (theta2 = 0)")
print("columns per method: theta2 (rad), ||q_dot|| (rad/s), tracking error ||J q_dot - x_dot|| (m/s)")
header = f"{'t (s)':>6}" + "".join(f" | {name:^29}" for name in methods)
print(header)
print("-" * len(header))
for k in [0, 200, 300, 380, 395, 400, 401, 402, 403, 410, 450, 500]:
    line = f"{k * dt:6.2f}"
    for name in methods:
        _, t2, rate, err = rows[name][k]
        line += f" | {t2:8.4f} {rate:9.3f} {err:10.2e}"
    print(line)
peak = {name: max(r[2] for r in rows[name]) for name in methods}
print("peak ||q_dot|| (rad/s): " + ", ".join(f"{name} {p:.3g}" for name, p in peak.items()))

assert peak["pinv"] > 10 * peak["dls"]  # the pseudo-inverse blows up near theta2 = 0
assert peak["dls"] <= 0.1 / (2 * 0.05) + 1e-12  # ||q_dot|| <= ||x_dot|| / (2 lambda)
assert peak["dls_adaptive"] <= 0.1 / (2 * 0.05 * np.sqrt(1 - (0.05 / 0.1) ** 2)) + 1e-12
assert rows["dls_adaptive"][100][3] < 1e-12  # no damping, exact tracking, far from the singularity
