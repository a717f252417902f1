"""The MPC's step time per scenario, as a 1 kHz loop needs it: median, 99th percentile and maximum.

    python benchmarks/mpc_timing.py [--steps 300] [--horizon 20] [--max-iterations K] [--json FILE]

The Panda with its position and speed limits and an acceleration limit of 10 rad/s^2, horizon 20 at
dt = 10 ms, the default (band) solver, stepped from Python as a control loop does (`mpc.solve(q, ...)`
including building the result; q integrated by Euler). Scenarios: a line in reach, a line out of reach,
a fast corner, a start 0.05 rad outside a joint limit, a start in collision (the elbow inside a ball),
a target behind the joint limits (an infeasible corner) and a line among three obstacles (the built-in
capsules, their self-collision pairs and three balls near the path). Each scenario gets a warm-up of
its own first steps on a separate controller, so one-time allocations are not timed; the maximum is of
single calls, so a loaded machine shows in it first; the thread's CPU time per call (median, p99,
printed last) shows the work apart from the waits of a loaded machine. Beside the times: the band solver's iterations a
step (median and maximum), the steps stopped at the iteration cap (``max_iterations``, the MPC's
default unless given) and the mean tip position error (m), what the capped steps cost in tracking.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import diffik as dk

C = dk.control
DT = 0.01
Q0 = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])


def limits(robot, collision=None):
    out = [C.PositionLimit(), C.VelocityLimit(), C.AccelerationLimit(np.full(robot.nq, 10.0))]
    if collision is not None:
        out.append(C.CollisionLimit(collision, 0.1, 0.02, 0.5))
    return out


def line(robot, q, shift, duration=2.0):
    start = robot.fk(q)
    end = start.copy()
    end[:3, 3] += shift
    return dk.Trajectory.line(start, end, duration=duration)


def scenarios(robot):
    """name -> (start q, trajectory, collision model or None)."""
    out = {}
    out["line in reach"] = (Q0, line(robot, Q0, [0.1, 0.1, 0.0]), None)
    out["line out of reach"] = (Q0, line(robot, Q0, [0.8, 0.0, 0.3]), None)
    start = robot.fk(Q0)
    a, b = start.copy(), start.copy()
    a[:3, 3] += [0.15, 0.0, 0.0]
    b[:3, 3] += [0.15, 0.15, 0.0]
    out["fast corner"] = (Q0, dk.Trajectory.waypoints(np.stack([start, a, b]), duration=0.8), None)
    outside = Q0.copy()
    outside[5] = robot.upper[5] + 0.05
    out["start outside a limit"] = (outside, line(robot, Q0, [0.0, 0.0, 0.0]), None)
    cm = dk.collision.CollisionModel.builtin(robot)
    ball = np.eye(4)
    ball[:3, 3] = robot.fk(Q0, "panda_link4")[:3, 3]
    cm.add_obstacle("ball", dk.collision.Sphere(0.06), ball)
    out["start in collision"] = (Q0, line(robot, Q0, [0.0, 0.0, 0.0]), cm)
    far = robot.neutral().copy()
    far[3] = robot.upper[3] + 0.5  # beyond the elbow's limit
    behind = dk.Trajectory.line(robot.fk(Q0), robot.fk(np.clip(far, -10, 10)), duration=0.5)
    out["target behind the limits"] = (Q0, behind, None)
    cm3 = dk.collision.CollisionModel.builtin(robot)
    path = line(robot, Q0, [0.0, 0.3, 0.0])
    for i, s in enumerate((0.3, 0.5, 0.7)):
        p = np.eye(4)
        p[:3, 3] = path.sample(2.0 * s)[0][:3, 3] + [0.0, 0.0, -0.12 + 0.03 * i]
        cm3.add_obstacle(f"ball{i}", dk.collision.Sphere(0.04), p)
    out["line, 3 obstacles"] = (Q0, path, cm3)
    return out


def run(robot, q0, trajectory, collision, horizon, steps, cap=None):
    def make():
        mpc = C.MPC(robot, horizon=horizon, dt=DT, limits=limits(robot, collision), max_iterations=cap)
        mpc.set_reference(trajectory)
        return mpc

    warm = make()
    q = np.array(q0, dtype=float)
    for k in range(5):
        pose, twist, _ = trajectory.sample(k * DT)
        q = q + DT * np.asarray(warm.solve(q, pose, twist, dt=DT).q_dot)
    mpc, q, times, statuses = make(), np.array(q0, dtype=float), [], {}
    iterations, capped, errors, cpu = [], 0, [], []
    for k in range(steps):
        pose, twist, _ = trajectory.sample(k * DT)
        t0, c0 = time.perf_counter(), time.thread_time()
        r = mpc.solve(q, pose, twist, dt=DT)
        times.append(time.perf_counter() - t0)
        cpu.append(time.thread_time() - c0)
        statuses[r.status] = statuses.get(r.status, 0) + 1
        _, its, cut = mpc.solver_iterations
        iterations.append(its)
        capped += int(cut)
        errors.append(r.position_error)
        q = q + DT * np.asarray(r.q_dot)
    t, c = 1e6 * np.asarray(times), 1e6 * np.asarray(cpu)
    return {
        "cpu_median_us": float(np.median(c)),
        "cpu_p99_us": float(np.percentile(c, 99)),
        "cpu_max_us": float(c.max()),
        "median_us": float(np.median(t)),
        "p99_us": float(np.percentile(t, 99)),
        "max_us": float(t.max()),
        "iterations_median": float(np.median(iterations)),
        "iterations_max": int(max(iterations)),
        "capped": capped,
        "mean_error_m": float(np.mean(errors)),
        "statuses": statuses,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--horizon", type=int, default=20)
    parser.add_argument(
        "--max-iterations", type=int, help="the MPC's iteration cap (default: none; C.REAL_TIME_MAX_ITERATIONS is 8)"
    )
    parser.add_argument("--json", help="write the figures here")
    args = parser.parse_args()
    robot = dk.robots.panda()
    rows = {}
    cap = args.max_iterations
    print(
        f"MPC step time, Panda, horizon {args.horizon}, dt {DT} s, {args.steps} steps per scenario, max_iterations {cap}"
    )
    head = f"{'scenario':28s} {'median':>9s} {'p99':>9s} {'max':>9s} {'its':>7s} {'capped':>6s} {'error':>8s}"
    print(f"{head}  {'cpu med/p99':>13s}  statuses")
    try:
        for name, (q0, trajectory, collision) in scenarios(robot).items():
            row = run(robot, q0, trajectory, collision, args.horizon, args.steps, cap)
            rows[name] = row
            st = ", ".join(f"{k} {v}" for k, v in sorted(row["statuses"].items()))
            its = f"{row['iterations_median']:.0f}/{row['iterations_max']}"
            print(
                f"{name:28s} {row['median_us']:7.0f}us {row['p99_us']:7.0f}us {row['max_us']:7.0f}us {its:>7s} "
                f"{row['capped']:6d} {1e3 * row['mean_error_m']:6.1f}mm  "
                f"{row['cpu_median_us']:5.0f}/{row['cpu_p99_us']:5.0f}us  {st}",
                flush=True,
            )
    except KeyboardInterrupt:
        print("interrupted: the scenarios above are complete")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {"horizon": args.horizon, "steps": args.steps, "max_iterations": cap, "scenarios": rows}, f, indent=1
            )


if __name__ == "__main__":
    main()
