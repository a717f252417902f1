"""Two builds of diffik timed on the same Python calls, in one run: before and after a change.

Run:  python benchmarks/compare.py --before /tmp/baseline/python [--after PATH] [--rounds 5] [--json out.json]

``--before`` and ``--after`` are directories holding a ``diffik`` package with its built extension (put
first on PYTHONPATH); ``--after`` defaults to the ``diffik`` this interpreter imports (an editable
install, say). Each round runs one child process per build, in alternating order, so both see the same
machine load; every child times the same fixed calls on the built-in Panda (median of repeated timed
loops) and the parent prints, per call, the median over rounds of each build and the ratio after /
before (< 1: the after build is faster). IK calls pass ``max_time=0.005`` explicitly, so builds whose
defaults differ do the same work; calls that only one build has are timed in that build alone.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def child(repeat: int) -> dict:
    """Times the fixed set of calls in this process; returns {name: seconds per call} and the build."""
    import numpy as np

    import diffik as dk

    sys.path.insert(0, HERE)
    from _timing import once, per_call

    la = dk.linalg
    robot = dk.robots.load("panda")
    rng = np.random.default_rng(0)
    Q = robot.random_configurations(2000, seed=0)
    qs = list(Q)
    Js = [robot.jacobian(q) for q in qs]
    JB = np.array([robot.jacobian(q) for q in robot.random_configurations(10_000, seed=1)])
    QB = robot.random_configurations(10_000, seed=2)

    n_ik = 500
    Qt = robot.random_configurations(n_ik, seed=3)
    targets = list(robot.fk(Qt))
    starts = list(robot.random_configurations(n_ik, seed=4))
    warm = [np.clip(q + rng.normal(0.0, 0.05, q.shape), robot.lower, robot.upper) for q in Qt]
    TB = robot.fk(robot.random_configurations(1000, seed=5))
    Q0B = robot.random_configurations(1000, seed=6)
    budget = 0.005

    out: dict[str, float] = {}
    out["fk (single)"] = per_call(robot.fk, qs, repeat)
    out["jacobian (single)"] = per_call(robot.jacobian, qs, repeat)
    out["fk_jacobian (single)"] = per_call(robot.fk_jacobian, qs, repeat)
    out["fk_jacobian (batch 10k)"] = once(lambda: robot.fk_jacobian(QB), repeat)
    out["linalg.pinv (single)"] = per_call(la.pinv, Js, repeat)
    out["linalg.dls (single)"] = per_call(lambda J: la.dls(J, 0.05), Js, repeat)
    out["linalg.pinv (batch 10k)"] = once(lambda: la.pinv(JB), repeat)
    out["linalg.dls (batch 10k)"] = once(lambda: la.dls(JB, 0.05), repeat)
    out["analyze (single)"] = per_call(lambda q: dk.analyze(robot, q), qs, repeat)

    pairs = list(zip(targets, starts, strict=True))
    out["ik (single, random start)"] = per_call(lambda a: dk.ik(robot, a[0], a[1], max_time=budget), pairs, repeat)
    pairs_w = list(zip(targets, warm, strict=True))
    out["ik (single, warm start)"] = per_call(lambda a: dk.ik(robot, a[0], a[1], max_time=budget), pairs_w, repeat)
    out["ik (batch 1000)"] = once(lambda: dk.ik(robot, TB, Q0B, max_time=budget), repeat)
    # The same work: success rates of both builds on the same targets.
    solved = np.mean([dk.ik(robot, t, q0, max_time=budget).success for t, q0 in pairs])
    solved_b = float(np.mean(dk.ik(robot, TB, Q0B, max_time=budget).success))
    if hasattr(dk, "IkSolver"):
        solver = dk.IkSolver(robot, dk.IkOptions(max_time=budget))
        out["IkSolver.solve (single, random start)"] = per_call(lambda a: solver.solve(a[0], a[1]), pairs, repeat)
        out["IkSolver.solve (single, warm start)"] = per_call(lambda a: solver.solve(a[0], a[1]), pairs_w, repeat)
    return {
        "file": dk.__file__,
        "times": out,
        "ik_solved_single": float(solved),
        "ik_solved_batch": solved_b,
    }


def run_child(path: str | None, repeat: int) -> dict:
    env = dict(os.environ)
    if path:
        env["PYTHONPATH"] = path + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    cmd = [sys.executable, os.path.abspath(__file__), "--child", "--repeat", str(repeat)]
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return json.loads(r.stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--before", required="--child" not in sys.argv, help="directory of the 'before' diffik")
    ap.add_argument("--after", default=None, help="directory of the 'after' diffik (default: the installed one)")
    ap.add_argument("--rounds", type=int, default=5, help="child processes per build, alternating (default 5)")
    ap.add_argument("--repeat", type=int, default=7, help="timed passes per call in each child (default 7)")
    ap.add_argument("--json", help="also write the results to this JSON file")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.repeat)))
        return

    sys.path.insert(0, HERE)
    from _timing import cpu_name

    builds = {"before": args.before, "after": args.after}
    runs: dict[str, list[dict]] = {"before": [], "after": []}
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    load0 = os.getloadavg()
    for i in range(args.rounds):
        order = ["before", "after"] if i % 2 == 0 else ["after", "before"]
        for b in order:
            runs[b].append(run_child(builds[b], args.repeat))
        print(f"# round {i + 1}/{args.rounds} done", file=sys.stderr)
    load1 = os.getloadavg()
    files = {b: runs[b][0]["file"] for b in runs}
    if files["before"] == files["after"]:
        sys.exit(f"both builds import the same diffik ({files['before']})")

    names = list(dict.fromkeys(list(runs["before"][0]["times"]) + list(runs["after"][0]["times"])))
    med = {
        b: {n: statistics.median(r["times"][n] for r in runs[b]) for n in names if n in runs[b][0]["times"]}
        for b in runs
    }
    spread = {
        b: {n: (min(r["times"][n] for r in runs[b]), max(r["times"][n] for r in runs[b])) for n in med[b]} for b in runs
    }

    print(f"machine: {cpu_name()}, {os.cpu_count()} cores; python {platform.python_version()}")
    print(f"date: {started}; load average {load0[0]:.2f} -> {load1[0]:.2f}; command: python {' '.join(sys.argv)}")
    for b in runs:
        print(f"{b}: {files[b]}")
    print(f"{args.rounds} alternating rounds, {args.repeat} timed passes per call and round; medians over rounds")
    print(f"{'call':<40} {'before':>10} {'after':>10} {'after/before':>12}")

    def fmt(t):
        return f"{t * 1e6:8.2f}us" if t < 1e-3 else f"{t * 1e3:8.2f}ms"

    for n in names:
        b, a = med["before"].get(n), med["after"].get(n)
        ratio = f"{a / b:11.2f}x" if a and b else f"{'-':>12}"
        print(f"{n:<40} {fmt(b) if b else '-':>10} {fmt(a) if a else '-':>10} {ratio}")
    for b in runs:
        s1 = statistics.median(r["ik_solved_single"] for r in runs[b])
        s2 = statistics.median(r["ik_solved_batch"] for r in runs[b])
        print(f"ik success ({b}): single {100 * s1:.2f} %, batch {100 * s2:.2f} %")
    if args.json:
        out = {
            "machine": cpu_name(),
            "cores": os.cpu_count(),
            "python": platform.python_version(),
            "date": started,
            "load_average": [load0[0], load1[0]],
            "argv": sys.argv,
            "rounds": args.rounds,
            "repeat": args.repeat,
            "files": files,
            "median_s": med,
            "min_max_s": spread,
            "ratio_after_before": {
                n: med["after"][n] / med["before"][n] for n in names if n in med["before"] and n in med["after"]
            },
            "ik_solved": {b: [r["ik_solved_single"] for r in runs[b]] for b in runs},
            "ik_solved_batch": {b: [r["ik_solved_batch"] for r in runs[b]] for b in runs},
        }
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
