"""06 — Resolved-rate control and its drift, against closed-loop IK (Rust twin:
crates/diffik/examples/06_resolved_rate.rs).

The Panda's tool goes once round a circle of radius 0.1 m in its y-z plane in 2 s (quintic timing),
controlled at 100 Hz. Each controller integrates its own joint angles with Euler steps, as the lecture
notes' loop does: desired pose -> error -> J# -> joint rates -> q += dt q_dot -> FK.

- resolved rate: q_dot = J^+ x_dot_d. Open loop: every Euler step cuts the curve's chord, so the tool
  drifts off the circle, and the drift stays once the circle ends;
- CLIK: q_dot = J^+ (x_dot_d + K e), K = 10/s: the error is fed back and stays below |a| dt / K.
- Jacobian transpose: q_dot = alpha J^T (x_dot_d + K e): no inverse; it lags more.

Prints a table (errors in mm); ``--out DIR`` also writes the error over time as a PNG.
"""

import argparse
import pathlib

import numpy as np

import diffik as dk

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out", type=pathlib.Path, help="write 06_resolved_rate.png here")
args = parser.parse_args()

robot = dk.robots.panda()
q0 = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
start = robot.fk(q0)
circle = dk.Trajectory.circle(start, start[:3, 3] + [0.0, 0.1, 0.0], [1.0, 0.0, 0.0], duration=2.0)
no_limits = dict(velocity_limits=np.full(7, np.inf))
controllers = {
    "resolved rate": dk.control.ResolvedRate(robot, inverse="pinv", **no_limits),
    "CLIK": dk.control.CLIK(robot, inverse="pinv", gain=10.0, **no_limits),
    "transpose": dk.control.JacobianTranspose(robot, gain=10.0, **no_limits),
}
runs = {name: dk.control.track(robot, circle, c, 0.01, q0) for name, c in controllers.items()}

print(f"{'controller':<14} {'max err mm':>10} {'final err mm':>12} {'max rate rad/s':>15} {'us/step':>8}")
for name, log in runs.items():
    s = log.summary()
    print(
        f"{name:<14} {1e3 * s['max_position_error']:>10.3f} {1e3 * log.position_error[-1]:>12.3f} "
        f"{s['max_joint_rate']:>15.3f} {1e6 * s['seconds_per_step']:>8.2f}"
    )
assert runs["resolved rate"].position_error[-1] > 10 * runs["CLIK"].position_error[-1]

if args.out:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for name, log in runs.items():
        ax.semilogy(log.t, 1e3 * np.maximum(log.position_error, 1e-9), label=name)
    ax.set(xlabel="time (s)", ylabel="position error (mm)", title="Panda on a 0.1 m circle, 100 Hz")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    args.out.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out / "06_resolved_rate.png", dpi=120, bbox_inches="tight")
    print(f"figure: {args.out / '06_resolved_rate.png'}")
