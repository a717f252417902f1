"""09 — Collision-free IK and solve objectives (Rust twin: crates/diffik/examples/09_collision_free_ik.rs).

Scenes on the Panda: a configuration drawn uniformly within the limits whose built-in capsules keep 1 cm
apart, its flange pose as the target, and three balls of 4-8 cm placed 12-25 cm from the flange (none
within 3 cm of the arm there). Each target is solved from the neutral configuration with and without the
collision model (``min_distance`` 1 cm); prints how often the plain solution collides, the collision-free
success rate and the time per Python call of an IkSolver. Then one UR5 target with each solve objective.
``python examples/09_collision_free_ik.py [N]`` (default 200).
"""

import sys
import time

import numpy as np

import diffik as dk

MIN_DISTANCE = 0.01


def scene(robot, rng):
    """A target and a collision model with three balls near it (see the top)."""
    while True:
        q = rng.uniform(robot.lower, robot.upper)
        if dk.collision.CollisionModel.builtin(robot).min_distance(q) < MIN_DISTANCE + 1e-3:
            continue
        target = robot.fk(q)
        balls = []
        for _ in range(200):
            d = rng.normal(size=3)
            ball = (target[:3, 3] + d / np.linalg.norm(d) * rng.uniform(0.12, 0.25), rng.uniform(0.04, 0.08))
            cm = dk.collision.CollisionModel.builtin(robot)
            for k, (centre, radius) in enumerate([*balls, ball]):
                pose = np.eye(4)
                pose[:3, 3] = centre
                cm.add_obstacle(f"ball{k}", dk.collision.Sphere(radius), pose)
            if cm.min_distance(q) >= MIN_DISTANCE + 0.02:
                balls.append(ball)
                if len(balls) == 3:
                    return target, cm


def main():
    robot = dk.robots.panda()
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 200
    rng = np.random.default_rng(9)
    scenes = [scene(robot, rng) for _ in range(n)]
    plain = dk.IkSolver(robot)
    solved = plain_collides = 0
    t_free, t_plain = [], []
    for target, cm in scenes:
        solver = dk.IkSolver(robot, collision=cm, min_distance=MIN_DISTANCE)
        solver.solve(target)  # the first solve allocates the collision workspace; a loop reuses it
        t0 = time.perf_counter_ns()
        res = solver.solve(target)
        t_free.append((time.perf_counter_ns() - t0) * 1e-3)
        if res.success:
            assert cm.min_distance(res.q) >= MIN_DISTANCE - 1e-9
            solved += 1
        t0 = time.perf_counter_ns()
        p = plain.solve(target)
        t_plain.append((time.perf_counter_ns() - t0) * 1e-3)
        plain_collides += bool(p.success and cm.min_distance(p.q) < MIN_DISTANCE)
    print(f"Panda, built-in capsules and 3 balls near each of {n} targets, min_distance {MIN_DISTANCE} m:")
    print(f"  plain IK: solutions in collision {plain_collides}/{n}, median {np.median(t_plain):.1f} us per call")
    print(f"  collision-free IK: {solved}/{n} solved, median {np.median(t_free):.1f} us per call")
    assert solved >= 0.99 * n

    # Objectives on one UR5 target: the first solution, and the best of 30 restarts by each criterion.
    ur5 = dk.robots.ur5()
    target = ur5.fk(np.array([0.4, -1.1, 1.3, -0.6, 1.2, 0.3]))
    q0 = np.zeros(6)
    print("UR5, one target from q0 = 0, 30 restarts:")
    for objective in ("first", "nearest", "manipulability", "limit_margin"):
        res = dk.ik(ur5, target, q0, objective=objective, max_restarts=30)
        assert res.success
        print(
            f"  {objective:>14}: |q - q0| = {np.linalg.norm(res.q - q0):.3f} rad, "
            f"{len(res.alternatives)} other solutions, {res.elapsed * 1e6:.0f} us"
        )


if __name__ == "__main__":
    main()
