"""Multi-target IK on whole robots: success, iterations and time per solve from Python, and pink run to
convergence on the same humanoid problems in the same process.

Run:  python benchmarks/multi_ik.py [--cases 200] [--pink-cases 20] [--json out.json]

Problems (example-robot-data, targets from forward kinematics, so every one is reachable):

- ``talos``: Talos on a free-flyer, both hands (``gripper_{left,right}_base_link``) to the poses they have
  with the arm and torso joints drawn uniformly within their limits, both soles fixed where they stand
  (12 equality rows), from the standing configuration.
- ``solo12``: Solo12 on a free-flyer, the base link to a pose 2 cm and 3 degrees away (random direction),
  the four feet fixed as points (position masks).
- ``baxter``: both grippers to the poses of a uniform configuration, fixed base, from the neutral pose.
- ``allegro``: the four fingertips to the positions of a uniform configuration (position masks).

A diffik solve is one ``IkSolver(robot, frames=..., fixed=...).solve({frame: pose}, q0)`` call, the result
built, timed with ``perf_counter`` (wall) and ``process_time`` (CPU time of the process, the solver's thread
included, which other jobs on a busy machine do not inflate; numpy's BLAS is kept to one thread). pink (with daqp) is run as its users run IK: ``solve_ik`` then
``integrate_inplace`` (dt = 0.1 s, each a full Gauss-Newton step with its default gain 1) until every target is within the same tolerances (1e-6 m and rad)
or until it settles (an error above 0.99 of the step before's: its soft feet leave about 1e-5 m and
rad on the hands); hands as FrameTasks of cost 1, feet of cost 1e4 (pink has no equality rows), its damping
1e-6 for regularisation (a posture task would hold the hands off their targets): its time includes the
steps to convergence.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # numpy's idle BLAS threads would spin on the CPU clock
import numpy as np  # noqa: E402

import diffik as dk

sys.path.insert(0, os.path.dirname(__file__))
from _robots import WHOLE, find_data_file  # noqa: E402
from _timing import cpu_name  # noqa: E402

TOL = 1e-6
# pink's step: its tasks ask J v = -e / dt, so any dt is a full Gauss-Newton step; its limit rows scale with
# dt, and at dt >= 0.5 s they made the QP infeasible from the standing pose.
PINK_DT = 0.1


def _path(name):
    p = find_data_file(*WHOLE[name])
    if p is None:
        raise SystemExit(f"{name}: example-robot-data is not installed (pip install example-robot-data)")
    return str(p)


def talos(rng, cases):
    robot = dk.Model.from_urdf(_path("talos"), floating_base="free")
    q0 = robot.neutral()
    q0[2] = 1.02
    for side in ("left", "right"):
        for k, v in (("3", -0.411354), ("4", 0.859395), ("5", -0.448041)):
            q0[robot.idx_q(f"leg_{side}_{k}_joint")] = v
    hands = ["gripper_left_base_link", "gripper_right_base_link"]
    moving = [n for n in robot.joint_names if n.startswith(("arm_", "torso_"))]
    sets = []
    for _ in range(cases):
        q = q0.copy()
        for n in moving:
            i = robot.idx_q(n)
            q[i] = rng.uniform(robot.lower[i], robot.upper[i])
        sets.append({h: robot.fk(q, h) for h in hands})
    return robot, q0, hands, ["left_sole_link", "right_sole_link"], {}, sets


def solo12(rng, cases):
    robot = dk.Model.from_urdf(_path("solo12"), floating_base="free")
    q0 = robot.neutral()
    q0[2] = 0.24
    for leg in ("FL", "FR", "HL", "HR"):
        q0[robot.idx_q(f"{leg}_HFE")] = 0.8 if leg[0] == "F" else -0.8
        q0[robot.idx_q(f"{leg}_KFE")] = -1.6 if leg[0] == "F" else 1.6
    feet = [f"{leg}_FOOT" for leg in ("FL", "FR", "HL", "HR")]
    sets = []
    for _ in range(cases):
        v = np.zeros(robot.nv)
        d = rng.normal(size=3)
        w = rng.normal(size=3)
        v[:3] = 0.02 * d / np.linalg.norm(d)
        v[3:6] = np.radians(3) * w / np.linalg.norm(w)
        sets.append({"base_link": robot.fk(robot.integrate(q0, v), "base_link")})
    return robot, q0, ["base_link"], feet, {f: "position" for f in feet}, sets


def baxter(rng, cases):
    robot = dk.Model.from_urdf(_path("baxter"))
    hands = ["left_gripper", "right_gripper"]
    qs = robot.random_configurations(cases, int(rng.integers(1 << 30)))
    return robot, robot.neutral(), hands, [], {}, [{h: robot.fk(q, h) for h in hands} for q in qs]


def allegro(rng, cases):
    robot = dk.Model.from_urdf(_path("allegro"))
    tips = [f for f in robot.frame_names if f in {"link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip"}]
    qs = robot.random_configurations(cases, int(rng.integers(1 << 30)))
    masks = {t: "position" for t in tips}
    return robot, robot.neutral(), tips, [], masks, [{t: robot.fk(q, t) for t in tips} for q in qs]


PROBLEMS = {"talos": talos, "solo12": solo12, "baxter": baxter, "allegro": allegro}


def run_diffik(robot, q0, frames, fixed, masks, sets):
    solver = dk.IkSolver(robot, frames=frames, fixed=fixed, masks=masks)
    solver.solve(sets[0], q0)  # warm-up
    times, cpu, its, ok = [], [], [], []
    for t in sets:
        start, start_cpu = time.perf_counter(), time.process_time()
        r = solver.solve(t, q0)
        times.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
        its.append(r.iterations)
        ok.append(r.success)
    return np.array(times), np.array(cpu), np.array(its), np.array(ok)


def run_pink(path, free, q0, frames, fixed, masks, sets):
    import pink
    import pinocchio as pin
    from pink.tasks import FrameTask

    model = pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer()) if free else pin.buildModelFromUrdf(path)
    if free:  # the free-flyer's +-1.8e308 bounds make pink's limit rows infeasible: finite and wide instead
        model.lowerPositionLimit[:7] = -100.0
        model.upperPositionLimit[:7] = 100.0
        model.velocityLimit[:6] = 100.0
    data = model.createData()
    pin.framesForwardKinematics(model, data, q0)
    hold = {f: data.oMf[model.getFrameId(f)].copy() for f in fixed}
    tasks, by_frame = [], {}
    for f in frames:
        orient = 0.0 if masks.get(f) == "position" else 1.0
        task = FrameTask(f, position_cost=1.0, orientation_cost=orient)
        tasks.append(task)
        by_frame[f] = task
    for f in fixed:
        orient = 0.0 if masks.get(f) == "position" else 1e4
        task = FrameTask(f, position_cost=1e4, orientation_cost=orient)
        task.set_target(hold[f])
        tasks.append(task)
    times, steps, ok, errors = [], [], [], []
    for t in sets:
        goals = {f: pin.SE3(t[f][:3, :3].copy(), t[f][:3, 3].copy()) for f in frames}
        start = time.perf_counter()
        configuration = pink.Configuration(model, data, q0.copy())
        for f in frames:
            by_frame[f].set_target(goals[f])
        done, previous, err = False, np.inf, np.inf
        for k in range(1000):  # noqa: B007 (k is the step count after the loop)
            err = max(
                np.abs(
                    pin.log6(configuration.get_transform_frame_to_world(f).actInv(goals[f])).vector[
                        : 3 if masks.get(f) == "position" else 6
                    ]
                ).max()
                for f in frames
            )
            if err <= TOL:
                done = True
                break
            if err > 0.99 * previous:  # settled: the soft feet's trade-off leaves this much
                break
            previous = err
            try:
                v = pink.solve_ik(configuration, tasks, PINK_DT, solver="daqp", damping=1e-6)
            except pink.exceptions.NoSolutionFound:
                break  # counted as not converged
            configuration.integrate_inplace(v, PINK_DT)
        errors.append(err)
        times.append(time.perf_counter() - start)
        steps.append(k)
        ok.append(done)
    return np.array(times), np.array(steps), np.array(ok), np.array(errors)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=200)
    ap.add_argument("--pink-cases", type=int, default=20, help="pink solves per robot (0: skip pink)")
    ap.add_argument("--robots", nargs="*", default=list(PROBLEMS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    print(f"{cpu_name()}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}")
    rows = {}
    print(
        f"{'robot':8} {'nv':>3} {'success':>8} {'median us':>10} {'p90 us':>9} {'cpu us':>7} {'iters med/p90':>14}   pink"
    )
    for name in a.robots:
        rng = np.random.default_rng(a.seed)
        robot, q0, frames, fixed, masks, sets = PROBLEMS[name](rng, a.cases)
        t, cpu, its, ok = run_diffik(robot, q0, frames, fixed, masks, sets)
        row = {
            "nv": robot.nv,
            "cases": len(sets),
            "success": float(ok.mean()),
            "median_us": float(np.median(t) * 1e6),
            "p90_us": float(np.percentile(t, 90) * 1e6),
            "cpu_median_us": float(np.median(cpu) * 1e6),
            "iterations_median": float(np.median(its)),
            "iterations_p90": float(np.percentile(its, 90)),
        }
        pink_txt = ""
        if a.pink_cases and name == "talos":  # same q layout as Pinocchio (no continuous joints)
            try:
                pt, psteps, pok, perr = run_pink(
                    _path(name), name == "talos", q0, frames, fixed, masks, sets[: a.pink_cases]
                )
            except ImportError as e:
                pink_txt = f"(pink not installed: {e.name})"
            else:
                sub = np.median(t[: a.pink_cases])
                row["pink"] = {
                    "cases": len(pt),
                    "converged": float(pok.mean()),
                    "median_us": float(np.median(pt) * 1e6),
                    "steps_median": float(np.median(psteps)),
                    "ratio_median": float(np.median(pt) / sub),
                    "final_error_median": float(np.median(perr)),
                }
                pink_txt = (
                    f"{np.median(pt) * 1e6:9.0f} us median, {np.median(psteps):.0f} steps, to 1e-6: "
                    f"{pok.mean():.2f}, settled at {np.median(perr):.1e}; pink / diffik {np.median(pt) / sub:.1f}x "
                    f"(same {len(pt)} cases)"
                )
        rows[name] = row
        print(
            f"{name:8} {robot.nv:3d} {row['success']:8.3f} {row['median_us']:10.0f} {row['p90_us']:9.0f} "
            f"{row['cpu_median_us']:7.0f} "
            f"{row['iterations_median']:6.0f} / {row['iterations_p90']:<6.0f}  {pink_txt}"
        )
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"cpu": cpu_name(), "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
