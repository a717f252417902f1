"""Collision-free IK and solve objectives, diffik against the ways a user gets them today, in one process.

Run:  python benchmarks/ik_collision.py [--n 1000] [--quick] [--json out.json]

Collision-free IK (the Panda, its built-in capsules and three balls of 4-8 cm 12-25 cm from each target's
flange, targets from FK of random configurations that keep 1 cm between every pair, ``min_distance``
1 cm, starts at the neutral configuration):

- **diffik**: ``IkSolver(robot, collision=cm, min_distance=0.01).solve(T)``, one solver per scene made
  before timing (a scene is fixed while its targets are solved), per Python call including the result;
- **rejection**: what a fast solver without collision constraints offers: diffik's own plain
  ``IkSolver``, from the neutral start and then from random ones, until an answer is clear by
  ``cm.min_distance(q)``, at most 100 tries (TRAC-IK, KDL and the Robotics Toolbox have no collision constraints either; with them the loop
  is the same and each try slower);
- **plain**: the plain solve alone, and how often its answer collides.

Every answer is re-checked here with ``cm.min_distance`` (the tests re-check with parry). Solve
objectives (Panda and UR5, random targets and starts, ``max_restarts=30``): time per call and how much
each objective improves its criterion over the first solution (median of the ratio).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import sys
import time

import numpy as np

import diffik as dk

sys.path.insert(0, os.path.dirname(__file__))
from _timing import cpu_name  # noqa: E402

MIN_DISTANCE = 0.01


def _example_scene():
    """The scenes of examples/09_collision_free_ik.py (one definition for the example, the benchmark and its docs)."""
    path = os.path.join(os.path.dirname(__file__), "..", "examples", "09_collision_free_ik.py")
    spec = importlib.util.spec_from_file_location("example_09", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.scene


scene = _example_scene()


def timed(f):
    t0 = time.perf_counter_ns()
    out = f()
    return out, (time.perf_counter_ns() - t0) * 1e-3


def collision_free(n, seed):
    robot = dk.robots.panda()
    rng = np.random.default_rng(seed)
    scenes = [scene(robot, rng) for _ in range(n)]
    plain = dk.IkSolver(robot)
    starts = robot.random_configurations(99, seed=seed + 1)
    rows = {"diffik": [], "rejection": [], "plain": []}
    ok = {"diffik": 0, "rejection": 0, "plain": 0}
    for target, cm in scenes:
        solver = dk.IkSolver(robot, collision=cm, min_distance=MIN_DISTANCE)
        solver.solve(target)  # the first solve makes the collision workspace
        res, t = timed(lambda s=solver, t=target: s.solve(t))
        rows["diffik"].append(t)
        ok["diffik"] += bool(res.success and cm.min_distance(res.q) >= MIN_DISTANCE - 1e-9)

        def reject(t=target, cm=cm, starts=starts):
            for q0 in [None, *starts]:
                r = plain.solve(t, q0)
                if r.success and cm.min_distance(r.q) >= MIN_DISTANCE:
                    return True
            return False

        found, t = timed(reject)
        rows["rejection"].append(t)
        ok["rejection"] += found
        res, t = timed(lambda t=target: plain.solve(t))
        rows["plain"].append(t)
        ok["plain"] += bool(res.success and cm.min_distance(res.q) >= MIN_DISTANCE)
    return {
        k: {"clear": ok[k] / n, "median_us": float(np.median(v)), "mean_us": float(np.mean(v))} for k, v in rows.items()
    }


def criteria(robot):
    """The objectives' criteria, computed here on their own (higher is better)."""
    lo, hi = robot.lower, robot.upper
    return {
        "nearest": lambda q, q0: -np.linalg.norm(q - q0),
        "manipulability": lambda q, q0: float(np.prod(np.linalg.svd(robot.jacobian(q), compute_uv=False))),
        "limit_margin": lambda q, q0: float(np.min(np.minimum(q - lo, hi - q) / (hi - lo))),
    }


def objectives_of(name, n, seed):
    robot = dk.robots.load(name)
    rng = np.random.default_rng(seed)
    crit = criteria(robot)
    solvers = {o: dk.IkSolver(robot, objective=o, max_restarts=30) for o in ("first", *crit)}
    times = {o: [] for o in solvers}
    gains = {o: [] for o in crit}
    for _ in range(n):
        target = robot.fk(rng.uniform(robot.lower, robot.upper))
        q0 = rng.uniform(robot.lower, robot.upper)
        results = {}
        for o, solver in solvers.items():
            t0 = time.perf_counter_ns()
            results[o] = solver.solve(target, q0)
            times[o].append((time.perf_counter_ns() - t0) * 1e-3)
        for o, f in crit.items():
            if results["first"].success and results[o].success:
                gains[o].append(f(results[o].q, q0) - f(results["first"].q, q0))
    return {
        o: {"median_us": float(np.median(times[o])), "median_gain": float(np.median(gains[o])) if o in gains else None}
        for o in solvers
    }


def objectives(n, seed):
    return {name: objectives_of(name, n, seed) for name in ("panda", "ur5")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=1000, help="scenes (collision-free IK; default 1000)")
    ap.add_argument("--objective-n", type=int, default=200, help="targets per robot for the objectives (default 200)")
    ap.add_argument("--quick", action="store_true", help="100 scenes, 30 objective targets")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="also write the results to this JSON file")
    args = ap.parse_args()
    n, n_obj = (100, 30) if args.quick else (args.n, args.objective_n)
    print(f"{cpu_name()}, {os.cpu_count()} cores, Python {platform.python_version()}, load {os.getloadavg()[0]:.1f}")
    cf = collision_free(n, args.seed)
    print(f"\nPanda, built-in capsules + 3 balls near the target, min_distance {MIN_DISTANCE} m, {n} scenes:")
    print(f"{'method':<12} {'clear success':>14} {'median us':>10} {'mean us':>9} {'median vs diffik':>17}")
    for k, v in cf.items():
        ratio = v["median_us"] / cf["diffik"]["median_us"]
        print(f"{k:<12} {100 * v['clear']:>13.1f}% {v['median_us']:>10.1f} {v['mean_us']:>9.1f} {ratio:>16.2f}x")
    ob = objectives(n_obj, args.seed)
    print(
        f"\nObjectives, {n_obj} random targets and starts per robot, max_restarts 30 (gain: objective - first, median):"
    )
    for robot, rows in ob.items():
        for o, v in rows.items():
            gain = "" if v["median_gain"] is None else f"  gain {v['median_gain']:+.4f}"
            print(f"  {robot:<6} {o:<15} median {v['median_us']:8.1f} us{gain}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"collision_free": cf, "objectives": ob, "n": n, "objective_n": n_obj}, f, indent=2)


if __name__ == "__main__":
    main()
