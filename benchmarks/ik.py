"""Position IK benchmark: diffik against its peers under TRAC-IK's protocol, in one process.

Run:  python benchmarks/ik.py [--n 10000] [--quick] [--robots panda,ur5,...] [--held-out] [--json out.json]

Per robot (Panda and UR5 of example-robot-data, the KUKA iiwa of pybullet_data, and diffik's built-ins):
N targets from FK of configurations drawn uniformly within the limits; initial guesses from a separate
uniform draw, and a second run from the mid-limit configuration. Success = position error < 1e-5 m and
rotation angle < 1e-4 rad and every joint within the limits, re-checked with an independent FK
(Pinocchio on the URDF robots, and on the same URDFs for the built-in Panda, UR5 and iiwa14; diffik's
own FK on the other built-ins, which have no URDF). ``--held-out`` adds robots the solver was not tuned
on (xArm7, Unitree Z1, UR10 of example-robot-data), checked the same way. Times are per single
Python call, failures included; the batch is one ``dk.ik(robot, targets, q0s)`` call (the median of
three such calls).

diffik runs three times: ``dk.ik`` per call and a ``dk.IkSolver`` built once (``solver.solve(T, q0)``),
and the same solver without a start (``solver.solve(T)``: the first attempt from the pose library's entry
nearest the target), all with a 5 ms budget. Peers on the URDF robots: TRAC-IK itself (pytracik) in its Speed and Distance modes
at its defaults (5 ms, eps 1e-5; benchmarks/_tracik.py), the Robotics Toolbox's ``ik_LM`` (C++,
prebuilt ETS, tol 1e-12), KDL's NR_JL and LMA with random restarts (python3-pykdl), the Pinocchio
tutorial loop (its CLIK example, not a solver) and ikpy (each on a subset, ``--pin-n`` and ``--ikpy-n``:
they are Python loops). ``row/diffik`` is the row's time / ``dk.ik``'s on the same targets (> 1: diffik
is faster); ``solves/s`` is 1 / mean time of single calls. A summary of the median ratios ends the run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import numpy as np

import diffik as dk

sys.path.insert(0, os.path.dirname(__file__))
import _peers  # noqa: E402
import _tracik  # noqa: E402
from _timing import cpu_name  # noqa: E402

try:
    from tqdm import tqdm
except ImportError:  # progress bars are optional

    def tqdm(it, **_kw):
        return it


# Batch calls per robot and start; the median time is reported.
BATCH_REPEATS = 3


def time_calls(solve, targets, starts, label, quiet):
    """Each call timed alone (perf_counter_ns); returns (answers (N, n) with NaN rows for None, seconds (N,))."""
    n = len(targets)
    nq = starts.shape[1]
    Q = np.full((n, nq), np.nan)
    times = np.empty(n)
    clock = time.perf_counter_ns
    for i in tqdm(range(n), desc=label, leave=False, disable=quiet, mininterval=0.5):
        t, q0 = targets[i], starts[i]
        t0 = clock()
        q = solve(t, q0)
        t1 = clock()
        times[i] = (t1 - t0) * 1e-9
        if q is not None:
            Q[i] = q
    return Q, times


def stats(ok, times, reached=None) -> dict:
    return {
        "solved": float(np.mean(ok)) if len(ok) else float("nan"),
        "reached": float(np.mean(reached if reached is not None else ok)) if len(ok) else float("nan"),
        "n": int(len(ok)),
        "median_us": float(np.median(times) * 1e6),
        "mean_us": float(np.mean(times) * 1e6),
        "p95_us": float(np.percentile(times, 95) * 1e6),
        "max_us": float(np.max(times) * 1e6),
    }


# diffik's rows besides dk.ik's, by their key in a run.
OWN_ROWS = {"diffik_solver": "diffik IkSolver", "diffik_solver_no_q0": "diffik IkSolver, no q0"}


def row(name, s, ref=None) -> str:
    ratio = ""
    if ref is not None:
        ratio = f"{s['median_us'] / ref['median_us']:9.1f}x {s['mean_us'] / ref['mean_us']:8.1f}x"
    own = f"  (own verdict {100 * s['reported_success']:.2f}%)" if "reported_success" in s else ""
    return (
        f"  {name:<34} {100 * s['solved']:8.2f}% {100 * s['reached']:8.2f}% {s['n']:>6} {s['median_us']:9.1f} {s['mean_us']:9.1f} "
        f"{s['p95_us']:9.1f} {s['max_us']:9.0f} {1e6 / s['mean_us']:9,.0f} {ratio}{own}"
    )


HEADER = (
    f"  {'solver':<34} {'solved':>9} {'pose ok':>9} {'N':>6} {'median':>9} {'mean':>9} {'p95':>9} {'max':>9} "
    f"{'solves/s':>9} {'row/diffik':>10} {'(mean)':>9}\n  {'':<34} {'':>9} {'':>9} {'':>6} {'us':>9} {'us':>9} "
    f"{'us':>9} {'us':>9} {'(1/mean)':>9} {'median':>10}"
)


def bench_robot(name, robot, fk_many, lower, upper, args, peers, rng) -> dict:
    """One robot: targets, two start sets, diffik single and batch, then each peer."""
    n = args.n
    Qt = _peers.uniform(lower, upper, n, rng)
    targets = fk_many(Qt)
    starts = {
        "random": _peers.uniform(lower, upper, n, rng),
        "mid-limit": np.tile(_peers.mid_limits(lower, upper), (n, 1)),
    }
    out = {"robot": name, "nq": robot.nq, "runs": {}}
    quiet = args.no_progress
    print(f"\n{name} (nq={robot.nq}), {n} targets; check: {args.check_label[name]}")
    for start_name, Q0 in starts.items():
        print(f" start {start_name}")
        print(HEADER)
        run = {}

        # The same 5 ms budget per call as TRAC-IK and the KDL loop get (diffik's default is no time
        # limit; iterations and restarts bound the work).
        budget = dk.IkOptions(max_time=0.005)

        def ours(t, q0, budget=budget):
            return dk.ik(robot, t, q0, budget).q

        # Warm up (page in, caches), then the timed loop.
        for i in range(min(50, n)):
            dk.ik(robot, targets[i], Q0[i], budget)
        Q, times = time_calls(ours, targets, Q0, f"{name} diffik", quiet)
        ok = _peers.check(fk_many, lower, upper, Q, targets)
        ref = stats(ok, times)
        run["diffik"] = ref
        print(row("diffik ik (single calls)", ref))
        # The same solves through a solver built once (options checked once, workspace kept).
        solver = dk.IkSolver(robot, budget)
        for i in range(min(50, n)):
            solver.solve(targets[i], Q0[i])

        def ours_solver(t, q0, solve=solver.solve):
            return solve(t, q0).q

        Qs, ts = time_calls(ours_solver, targets, Q0, f"{name} IkSolver", quiet)
        run["diffik_solver"] = stats(_peers.check(fk_many, lower, upper, Qs, targets), ts)
        print(row("diffik IkSolver.solve (single)", run["diffik_solver"], ref))
        # Without q0, the call of a user with no start to give (the first attempt then starts from the
        # pose library's entry nearest the target): the same solves in both start sets.

        def ours_unseeded(t, q0, solve=solver.solve):
            return solve(t).q

        Qn, tn = time_calls(ours_unseeded, targets, Q0, f"{name} IkSolver, no q0", quiet)
        run["diffik_solver_no_q0"] = stats(_peers.check(fk_many, lower, upper, Qn, targets), tn)
        print(row(OWN_ROWS["diffik_solver_no_q0"], run["diffik_solver_no_q0"], ref))
        # The median of a few calls: the first also starts the worker threads.
        batch_times = []
        for _ in range(BATCH_REPEATS):
            t0 = time.perf_counter()
            res = dk.ik(robot, targets, Q0, budget)
            batch_times.append(time.perf_counter() - t0)
        t_batch = float(np.median(batch_times))
        ok_b = _peers.check(fk_many, lower, upper, res.q, targets)
        run["diffik_batch"] = {"solved": float(np.mean(ok_b)), "n": n, "seconds": t_batch, "per_s": n / t_batch}
        run["diffik_batch_reported_success"] = float(np.mean(res.success))
        print(
            f"  {'diffik ik (one batch call)':<34} {100 * np.mean(ok_b):8.2f}% {'':>9} {n:>6}   "
            f"{t_batch * 1e3:.1f} ms = {n / t_batch:,.0f} solves/s"
        )
        for label, solve, peer_n, reported in peers:
            m = min(n, peer_n)
            del reported[:]
            Qp, tp = time_calls(solve, targets[:m], Q0[:m], f"{name} {label[:20]}", quiet)
            okp = _peers.check(fk_many, lower, upper, Qp, targets[:m])
            # The pose reached whatever the limits: shows solvers that leave them.
            reached = _peers.check(fk_many, np.full_like(lower, -np.inf), np.full_like(upper, np.inf), Qp, targets[:m])
            s = stats(okp, tp, reached)
            # Speed-up against diffik on the same targets.
            sub = stats(ok[:m], times[:m])
            s["diffik_median_us_same_targets"] = sub["median_us"]
            if reported:  # the peer's own verdict (TRAC-IK's eps bounds each twist component)
                s["reported_success"] = float(np.mean(reported))
            run[label] = s
            print(row(label.split(" (")[0] + ("" if m == n else f" [first {m}]"), s, sub))
        out["runs"][start_name] = run
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=10_000, help="targets per robot (default 10000)")
    ap.add_argument("--quick", action="store_true", help="200 targets, 50 for the Pinocchio loop")
    ap.add_argument("--robots", default=None, help="comma-separated subset: panda,ur5,iiwa and built-in names")
    ap.add_argument("--pin-n", type=int, default=500, help="targets for the Pinocchio Python loop (default 500)")
    ap.add_argument("--ikpy-n", type=int, default=300, help="targets for ikpy, a Python solver (default 300)")
    ap.add_argument("--kdl-budget", type=float, default=0.005, help="KDL restart budget per call, s (default 5 ms)")
    ap.add_argument("--no-peers", action="store_true", help="diffik only")
    ap.add_argument("--no-tracik", action="store_true", help="skip TRAC-IK (pytracik)")
    ap.add_argument("--no-builtins", action="store_true", help="only the URDF robots")
    ap.add_argument("--held-out", action="store_true", help="also the held-out URDF robots (xarm7, z1, ur10)")
    ap.add_argument("--no-reference", action="store_true", help="skip the reference URDF robots (panda, ur5, iiwa)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bars")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="also write the results to this JSON file")
    ap.add_argument("--markdown", help="also write the results as a markdown table to this file")
    args = ap.parse_args()
    if args.quick:
        args.n = min(args.n, 200)
        args.pin_n = min(args.pin_n, 50)
        args.ikpy_n = min(args.ikpy_n, 50)
    wanted = set(args.robots.split(",")) if args.robots else None
    args.check_label = {}

    print(f"machine: {cpu_name()}, {os.cpu_count()} cores; python {platform.python_version()}; diffik {dk.__version__}")
    print(f"date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; command: python {' '.join(sys.argv)}")
    print("success: position error < 1e-5 m, rotation angle < 1e-4 rad, every joint within limits")
    results = []
    rng = np.random.default_rng(args.seed)

    urdf_robots = [] if args.no_reference else _peers.reference_robots()
    if args.held_out:
        urdf_robots += _peers.held_out_robots()
    for ref in urdf_robots:
        if wanted and ref.name not in wanted:
            continue
        robot = dk.Model.from_urdf(ref.path, base=ref.base, tip=ref.tip)
        try:
            pfk = _peers.PinocchioFK(ref, robot.joint_names)
        except ImportError:
            print(f"# {ref.name}: pinocchio is not installed (pip install pin); skipped")
            continue
        lower, upper = pfk.lower, pfk.upper
        if not (np.allclose(lower, robot.lower) and np.allclose(upper, robot.upper)):
            print(f"# {ref.name}: limits differ between diffik and Pinocchio")
        name = f"{ref.name} (URDF{', held out' if ref.builtin is None else ''})"
        args.check_label[name] = f"Pinocchio {pfk.pin.__version__} FK of {os.path.basename(ref.path)}"
        peers = []  # (label, solve, targets, list the peer's own verdicts go to)
        if not args.no_peers:
            if not args.no_tracik:
                for solve, label, reported in _tracik.tracik_solvers(ref, robot.joint_names, pfk.fk, lower, upper):
                    peers.append((label, solve, args.n, reported))
            r = _peers.rtb_solver(ref, robot.joint_names, pfk.fk)
            if r:
                peers.append((r[1], r[0], args.n, []))
            for solve, label in _peers.kdl_solvers(ref, robot.joint_names, pfk.fk, args.kdl_budget):
                peers.append((label, solve, args.n, []))
            solve, label = _peers.pinocchio_dls(pfk)
            peers.append((label, solve, args.pin_n, []))
            r = _peers.ikpy_solver(ref, robot.joint_names, pfk.fk)
            if r:
                peers.append((r[1], r[0], args.ikpy_n, []))
            for label, *_ in peers:
                print(f"# peer: {label}")
        results.append(bench_robot(name, robot, pfk.fk_many, lower, upper, args, peers, rng))

    if not args.no_builtins:
        # Built-ins written from the same robots' parameters are checked with Pinocchio on that URDF.
        urdf_of = {ref.builtin: ref for ref in _peers.reference_robots(quiet=True) if ref.builtin}
        for bname in dk.robots.names():
            if wanted and bname not in wanted:
                continue
            robot = dk.robots.load(bname)
            fk_many, label = robot.fk, "diffik FK (built-in, no URDF)"
            ref = urdf_of.get(bname)
            if ref is not None:
                try:
                    pfk = _peers.PinocchioFK(ref, robot.joint_names)
                    fk_many = pfk.fk_many
                    label = f"Pinocchio {pfk.pin.__version__} FK of {os.path.basename(ref.path)} (same robot)"
                except (ImportError, ValueError) as e:
                    print(f"# {bname}: checked with diffik's FK ({e})")
            args.check_label[bname] = label
            results.append(bench_robot(bname, robot, fk_many, robot.lower, robot.upper, args, [], rng))

    print(summary(results))
    if args.json:
        with open(args.json, "w") as f:
            meta = {"machine": cpu_name(), "cores": os.cpu_count(), "python": platform.python_version()}
            meta |= {"diffik": dk.__version__, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}
            json.dump(meta | {"argv": sys.argv, "results": results}, f, indent=1)
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(markdown(results))


def summary(results) -> str:
    """Median time per call of each solver over ``dk.ik``'s (same targets), per robot and start, and the
    protocol's success rates."""
    lines = ["\nsummary: median per call / dk.ik's median on the same targets (> 1: diffik faster); success"]
    for r in results:
        for start, run in r["runs"].items():
            ref = run["diffik"]
            parts = [f"dk.ik {ref['median_us']:.0f} us {100 * ref['solved']:.1f}%"]
            for label, s in run.items():
                if label in ("diffik", "diffik_batch", "diffik_batch_reported_success"):
                    continue
                name = OWN_ROWS[label].removeprefix("diffik ") if label in OWN_ROWS else label.split(" (")[0]
                base = s.get("diffik_median_us_same_targets", ref["median_us"])
                parts.append(f"{name} {s['median_us'] / base:.2f}x {100 * s['solved']:.1f}%")
            b = run["diffik_batch"]
            parts.append(f"batch {b['per_s']:,.0f}/s")
            lines.append(f"  {r['robot']} / {start}: " + "; ".join(parts))
    return "\n".join(lines)


def markdown(results) -> str:
    """The results as markdown tables: one row per robot, start and solver."""
    lines = [
        "| robot | start | solver | solved | median us | mean us | p95 us | max us | peer / diffik (median) |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in results:
        for start, run in r["runs"].items():
            ref = run["diffik"]
            for label, s in run.items():
                if label in ("diffik_batch", "diffik_batch_reported_success"):
                    continue
                name = {"diffik": "diffik", **OWN_ROWS}.get(label, label.split(" (")[0])
                if s["n"] != ref["n"]:
                    name += f" (first {s['n']})"
                base = s.get("diffik_median_us_same_targets", ref["median_us"])
                ratio = "" if label == "diffik" else f"{s['median_us'] / base:.1f}x"
                lines.append(
                    f"| {r['robot']} | {start} | {name} | {100 * s['solved']:.2f} % | {s['median_us']:.1f} | "
                    f"{s['mean_us']:.1f} | {s['p95_us']:.1f} | {s['max_us']:.0f} | {ratio} |"
                )
            b = run["diffik_batch"]
            lines.append(
                f"| {r['robot']} | {start} | diffik batch | {100 * b['solved']:.2f} % | "
                f"{b['per_s']:,.0f} solves/s | | | | |"
            )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
