"""07 — QP control: joint limits, speed limits and an obstacle, against DLS (Rust twin:
crates/diffik/examples/07_qp_control.rs).

The Panda's tool moves 0.5 m sideways in 2 s (quintic timing, 100 Hz), then holds for 2 s, while a ball
of radius 5 cm sits halfway along the way, 10 cm below the tool's path, where the hand and wrist pass.
Three controllers follow the same line:

- CLIK with DLS (lambda = 0.05): tracks the line and drives the hand through the ball;
- the default QP (tip task, light posture task, position and speed limits): the same, within limits;
- the QP with a collision limit (velocity dampers, influence 0.10 m, safety 0.02 m, gain 0.5 m/s): the
  arm gives way, the tool leaves the line where it must (by up to 13 cm), no capsule comes within 2 cm of
  the ball, and the tool reaches the end of the line.

Prints per controller the largest and final tracking error (mm), the closest approach to the ball (mm; negative
is penetration), the largest joint speed as a fraction of its limit, and the time per step.
"""

import numpy as np

import diffik as dk

robot = dk.robots.panda()
q0 = np.array([0.0, -0.2, 0.0, -2.0, 0.0, 1.9, 0.8])
start = robot.fk(q0)
end = start.copy()
end[:3, 3] += [0.0, 0.5, 0.0]
line = dk.Trajectory.waypoints(np.stack([start, end, end]), duration=2.0)  # then 2 s at rest at the end
ball = np.eye(4)
ball[:3, 3] = start[:3, 3] + [0.0, 0.25, -0.10]
scene = dk.collision.CollisionModel.builtin(robot)  # the Panda's capsules
scene.add_obstacle("ball", dk.collision.Sphere(0.05), ball)

limits = [dk.control.PositionLimit(), dk.control.VelocityLimit()]
avoid = dk.control.CollisionLimit(scene, influence=0.10, safety=0.02, gain=0.5)
controllers = {
    "CLIK, DLS": dk.control.CLIK(robot, inverse="dls", damping=0.05),
    "QP": dk.control.QP(robot, limits=limits),
    "QP + collision": dk.control.QP(robot, limits=[*limits, avoid]),
}


def clearance(q: np.ndarray) -> float:
    """Closest distance of any robot capsule to the ball (m)."""
    d = scene.distances(q)
    return min(dist for (_, other), dist in zip(d.names, d.distance, strict=True) if other == "ball")


print(
    f"{'controller':<16} {'max err mm':>10} {'final err mm':>12} {'closest mm':>10} {'max |q_dot|/limit':>18} "
    f"{'us/step':>8}"
)
closest = {}
for name, ctrl in controllers.items():
    log = dk.control.track(robot, line, ctrl, 0.01, q0)
    s = log.summary()
    closest[name] = min(clearance(q) for q in log.q)
    speed = (np.abs(log.q_dot) / robot.velocity_limit).max()
    print(
        f"{name:<16} {1e3 * s['max_position_error']:>10.2f} {1e3 * log.position_error[-1]:>12.2f} "
        f"{1e3 * closest[name]:>10.1f} {speed:>18.3f} "
        f"{1e6 * s['seconds_per_step']:>8.2f}"
    )
assert closest["QP + collision"] >= 0.02 and closest["CLIK, DLS"] < 0.0
