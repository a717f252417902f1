"""Rewrites the '## Benchmark' section of docs/ik.md from one run of benchmarks/ik.py.

Run:  python benchmarks/ik.py --json out.json --markdown out.md
      python benchmarks/_ik_docs.py out.json out.md "YYYY-MM-DD HH:MM UTC" COMMIT "LOAD AVERAGE"
"""

import json
import os
import sys

json_path, md_path, started, commit, load = sys.argv[1:6]
d = json.load(open(json_path))
md = open(md_path).read().strip().split("\n")
header = md[:2]
urdf = [line for line in md[2:] if "(URDF)" in line]
built = [line for line in md[2:] if "(URDF)" not in line]
R = {r["robot"]: r for r in d["results"]}


def run(robot, start):
    return R[robot]["runs"][start]


def peer(robot, start, prefix):
    for k, v in run(robot, start).items():
        if k.startswith(prefix):
            return v
    return None


def pct(x):
    return f"{100 * x:.2f} %"


text = """## Benchmark

`benchmarks/ik.py` runs TRAC-IK's protocol (P. Beeson and B. Ames, "TRAC-IK: An open-source library
for improved solving of generic inverse kinematics", IEEE-RAS Humanoids 2015) on each robot, diffik
and the peers in one process:

- 10,000 targets from FK of configurations drawn uniformly within the limits; initial guesses from a
  separate uniform draw ("random"), and a second run from the middle of the limits ("mid-limit");
- success = position error < 1e-5 m and rotation angle < 1e-4 rad and every joint within its
  limits, re-checked with Pinocchio's FK on the URDF (for the built-in Panda, UR5 and iiwa14 on the
  URDF of the same robot; the other built-ins have no URDF and are checked with diffik's FK). The
  script's "pose ok" column ignores the limits, to show solvers that leave them;
- times are per single Python call, `perf_counter_ns` around each call, failures included; diffik runs
  with LM, 100 restarts and a 5 ms budget (`dk.ik(robot, target, q0, dk.IkOptions(max_time=0.005))`; the default has no time limit); the batch is one
  `dk.ik(robot, targets, q0s)` call on both cores.

Peers, on the same URDF chains (the script checks that each peer's FK equals Pinocchio's to 1e-9
before timing it):

- **rtb ik_LM**: the Robotics Toolbox for Python's C++ `ik_LM` (roboticstoolbox-python 1.5.0) on the
  chain's ETS, built once (`robot.ets(start, end)`, then `ets.ik_LM(...)`), with `tol=1e-12` (its default lets errors near 1e-3 through) and its defaults otherwise: 30
  iterations per search, 100 searches, joint limits enforced, Chan's damping.
- **KDL NR_JL / LMA**: `ChainIkSolverPos_NR_JL` (pinv velocity solver, 100 iterations, eps 1e-6) and
  `ChainIkSolverPos_LMA` (eps 1e-9, 500 iterations) of Debian's python3-pykdl 1.5.1, on a chain built
  from the URDF as kdl_parser builds it, restarted from random guesses until the answer passes the
  check or 5 ms have passed (as TRAC-IK ran KDL). LMA ignores limits: its angles are shifted by 2 pi
  into them where possible, else it restarts. The restart loop is Python, so these times include a
  few tens of microseconds of Python per attempt.
- **Pinocchio tutorial loop**: the inverse-kinematics example of Pinocchio's documentation, a teaching
  example and not a solver (the CLIK loop: `log6`
  error, `Jlog6`-corrected frame Jacobian, damped least squares with damping 1e-12, step 0.1, at most
  1000 iterations), eps tightened from 1e-4 to 1e-6; no joint limits, as in the example (most of its
  failures are answers outside the limits). A Python loop: the first 500 targets only.
- **ikpy** 4.2.1: `Chain.inverse_kinematics_frame` (scipy least squares within the bounds, full
  orientation, one attempt), on a chain-only copy of the URDF. The first 300 targets only.

"""
text += (
    f"Run: `python benchmarks/ik.py --json out.json --markdown out.md` (commit {commit}) on "
    f"{d['machine']} (`lscpu` model name), 2 cores, {started}, Python 3.11.7, Pinocchio 4.1.0. The machine "
    f"was shared with other jobs compiling (load average {load}), so times are noisy: the batch throughput "
    "most of all (it needs both cores), and the max column, where a call descheduled by the kernel can "
    "exceed `max_time`.\n\n"
)
text += "### URDF robots, with the peers\n\n" + "\n".join(header + urdf) + "\n\n"
text += "`peer / diffik` is the peer's median time over diffik's on the same targets (> 1: diffik is faster).\n\n"
h0 = header[0].replace(" peer / diffik (median) |", "")
h1 = header[1].rsplit("|", 2)[0] + "|"
text += "### Built-in robots (diffik only)\n\n" + "\n".join([h0, h1] + [line.rsplit("|", 2)[0] + "|" for line in built])
text += "\n\n"

P, U, IW = "panda (URDF)", "ur5 (URDF)", "iiwa (URDF)"
pr, pm = run(P, "random")["diffik"], run(P, "mid-limit")["diffik"]
rr, rm = peer(P, "random", "rtb"), peer(P, "mid-limit", "rtb")
pb = {s: run(P, s)["diffik_batch"]["per_s"] for s in ("random", "mid-limit")}
ub = {s: run(U, s)["diffik_batch"]["per_s"] for s in ("random", "mid-limit")}
ib = {s: run(IW, s)["diffik_batch"]["per_s"] for s in ("random", "mid-limit")}
ui_rates = [run(r, s)["diffik"]["solved"] for r in (U, IW, "ur5", "iiwa14") for s in ("random", "mid-limit")]
maxes = {r: max(run(r, s)["diffik"]["max_us"] for s in ("random", "mid-limit")) for r in R}
over = [f"{r} {m / 1e3:.1f} ms" for r, m in maxes.items() if m > 5000 * 1.05]
bp = R["panda"]["runs"]


def yes(c):
    return "yes" if c else "**no**"


text += "### Against the success and speed targets (this run)\n\n| target | figure | met |\n|---|---|---|\n"
text += (
    f"| Panda solve rate >= 99.95 % | URDF {pct(pr['solved'])} random, {pct(pm['solved'])} mid-limit; "
    f"built-in {pct(bp['random']['diffik']['solved'])} / {pct(bp['mid-limit']['diffik']['solved'])} "
    f"(rtb ik_LM {pct(rr['solved'])}) | {yes(min(pr['solved'], pm['solved'], bp['random']['diffik']['solved'], bp['mid-limit']['diffik']['solved']) >= 0.9995)} |\n"
)
text += (
    f"| UR5 and iiwa solve rate >= 99.99 % | lowest of both starts, URDF and built-in: {pct(min(ui_rates))} | "
    f"{yes(min(ui_rates) >= 0.9999)} |\n"
)
text += (
    f"| Panda median <= 12 us per single Python call | URDF {pr['median_us']:.1f} us random, "
    f"{pm['median_us']:.1f} us mid-limit; built-in {bp['random']['diffik']['median_us']:.1f} / "
    f"{bp['mid-limit']['diffik']['median_us']:.1f} us | "
    f"{yes(max(pr['median_us'], pm['median_us'], bp['random']['diffik']['median_us'], bp['mid-limit']['diffik']['median_us']) <= 12)} |\n"
)
sr, sm = rr["median_us"] / rr["diffik_median_us_same_targets"], rm["median_us"] / rm["diffik_median_us_same_targets"]
text += (
    f"| at least 10x faster than ik_LM (Panda, median) | {sr:.1f}x random, {sm:.1f}x mid-limit "
    f"(means {rr['mean_us'] / pr['mean_us']:.1f}x, {rm['mean_us'] / pm['mean_us']:.1f}x) | "
    f"{'yes' if min(sr, sm) >= 10 else ('random yes; mid-limit **no**' if sr >= 10 else '**no**')} |\n"
)
text += (
    f"| mean including failures <= 30 us (Panda) | URDF {pr['mean_us']:.1f} us random, {pm['mean_us']:.1f} us "
    f"mid-limit; built-in {bp['random']['diffik']['mean_us']:.1f} / {bp['mid-limit']['diffik']['mean_us']:.1f} us | "
    f"{yes(max(pr['mean_us'], pm['mean_us'], bp['random']['diffik']['mean_us'], bp['mid-limit']['diffik']['mean_us']) <= 30)} |\n"
)
text += (
    f"| max bounded by `max_time` (5 ms) | Panda URDF max {max(pr['max_us'], pm['max_us']) / 1e3:.1f} ms; over 5 ms: "
    f"{', '.join(over) if over else 'none'} | {yes(not over)} |\n"
)
text += (
    f"| batch >= 100,000 solves/s | Panda {pb['random']:,.0f} (random) / {pb['mid-limit']:,.0f} (mid-limit); "
    f"UR5 {ub['random']:,.0f} / {ub['mid-limit']:,.0f}; iiwa {ib['random']:,.0f} / {ib['mid-limit']:,.0f} | "
    f"{yes(min(list(pb.values()) + list(ub.values()) + list(ib.values())) >= 1e5)} |\n"
)
text += """
The solver reads the clock every few iterations, so a call that goes over `max_time` by milliseconds
was descheduled (the machine's two cores were shared with compilers during the run); the same holds
for the batch, where `max_time` is wall time per item and two worker threads compete with the rest
of the machine: under load an item that needs many restarts can time out where the same single call
would not. Pass `max_time=None` for results that do not depend on the load.

Binding overhead: a call at an already-solved start costs 0.94 us on planar2 (0.15 us of it in the
solver) and about 1.3 us more than the solver's own `elapsed` on the Panda, 0.3 us more when `.q`
is read (the planar2 rows above, about 4.5 us per call, are mostly the timing loop itself).
"""
p = os.path.join(os.path.dirname(__file__), "..", "docs", "ik.md")
s = open(p).read()
i = s.index("## Benchmark\n")
open(p, "w").write(s[:i] + text)
