"""05 — Position IK on the Panda, UR5 and iiwa14 (Rust twin: crates/diffik/examples/05_ik.rs).

One solve with its result, a position-only task, the two solutions of a planar arm, and then TRAC-IK's
protocol in small: targets from FK of configurations drawn uniformly within the limits, initial guesses
from a separate uniform draw (and a second run from the neutral configuration). A solve counts when FK
puts the tip within 1e-5 m and 1e-4 rad of the target with every joint within its limits. Prints the
solve rate, the time per single Python call of an IkSolver (median, mean, p95, max; failures included) and the batch
throughput on all cores. `python examples/05_ik.py [N]` (default 1000; benchmarks/ik.py has the full run
with the peers).
"""

import sys
import time

import numpy as np

import diffik as dk
from diffik.ik import solved, target_pose

# One solve: the flange 0.5 m in front of the Panda's base, pointing down (rpy in rad).
robot = dk.robots.panda()
target = target_pose([0.5, 0.0, 0.4], rpy=[np.pi, 0.0, 0.0])  # (4, 4) in panda_link0, m
res = dk.ik(robot, target)
print(res)
assert res.success and robot.within_limits(res.q)
assert np.allclose(robot.fk(res.q), target, atol=1e-6)

# Position only: the orientation of the target is ignored.
res = dk.ik(robot, target_pose([0.3, 0.3, 0.6]), task="position")
print("position only:", res.status, "rotation left free; position error", f"{res.position_error:.1e} m")

# Options in one object, checked once, reused; keywords override fields for one call.
options = dk.IkOptions(task="position", max_restarts=20)
res = dk.ik(robot, target_pose([0.3, 0.3, 0.6]), options=options, seed=1)

# A control loop: an IkSolver keeps the robot, the options and its workspace between calls, and each
# solve starts from the last answer.
solver = dk.IkSolver(robot)
q = robot.neutral()
for k in range(5):
    res = solver.solve(target_pose([0.5, 0.02 * k, 0.4], rpy=[np.pi, 0.0, 0.0]), q)
    q = res.q
print("tracking 5 targets:", res.status, f"after {res.iterations} iterations at the last")

# Every distinct solution: elbow up and elbow down of the planar 2-link arm.
arm = dk.robots.planar2(1.0, 0.7)
for s in dk.ik_all(arm, target_pose([1.2, 0.6, 0.0]), task="position"):
    print("planar2 solution q =", np.round(s.q, 6))

# The protocol, in small.
n = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
for name in ("panda", "ur5", "iiwa14"):
    robot = dk.robots.load(name)
    targets = robot.fk(robot.random_configurations(n, seed=1))  # (n, 4, 4)
    solver = dk.IkSolver(robot)  # the defaults of dk.ik, without the per-call setup
    for start, Q0 in (("random q0", robot.random_configurations(n, seed=2)), ("neutral q0", None)):
        times = np.empty(n)
        Q = np.empty((n, robot.nq))
        for i in range(n):
            q0 = None if Q0 is None else Q0[i]
            t0 = time.perf_counter()
            Q[i] = solver.solve(targets[i], q0).q
            times[i] = time.perf_counter() - t0
        ok = solved(robot, Q, targets)
        us = times * 1e6
        print(
            f"{name:7} {start:10}: solved {ok.sum()}/{n} ({100 * ok.mean():.2f} %), us per call: median "
            f"{np.median(us):.1f}, mean {us.mean():.1f}, p95 {np.percentile(us, 95):.1f}, max {us.max():.0f}"
        )
    Q0 = robot.random_configurations(n, seed=2)
    t0 = time.perf_counter()
    batch = dk.ik(robot, targets, Q0)  # one call, all cores, GIL released
    dt = time.perf_counter() - t0
    print(f"{name:7} batch     : {n / dt:,.0f} solves/s ({solved(robot, batch.q, targets).sum()}/{n} solved)")
