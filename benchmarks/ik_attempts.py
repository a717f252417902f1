"""Why random-start IK attempts fail, and which restart strategy fails less: a diagnostic on the public API.

Run:  python benchmarks/ik_attempts.py [--robot panda] [--n 2000] [--sections attempts,variants,strategies]

Targets are FK of configurations drawn uniformly within the limits (the benchmark's protocol); starts are a
separate uniform draw. Success is diffik's own (position error <= 1e-6 m, rotation <= 1e-6 rad, within limits).

attempts    One attempt per target (``max_restarts=0``), classified by status and by what holds at its end:
            joints at a limit (within 1e-4 rad), the final error, whether the end is stationary (the
            descent direction J^T e, with the components that a limit blocks removed, is small against
            |J| |e|), the start's distance from the target's configuration, and per joint whether the start
            lies in the same half of the range as the target's configuration. Then two "what if"s: the failed
            attempt continued without stall detection (was it stopped early?), and the next attempt from
            each candidate restart (uniform, middle half, mirror of the joints at a limit, perturbed end).
variants    The built-in restart loop with IkOptions fields varied (max_iterations, stall window and
            ratio, damping, limit avoidance, max_step): success, median / mean / p95 core time per solve (the
            result's ``elapsed``, so no Python overhead), attempts and iterations per solve.
strategies  Restart loops driven from Python, one attempt per call, each rule choosing the next start
            (uniform, the middle of the ranges, the mid-range configuration first, expanding, mirrored,
            perturbed): the same cost model for every rule, uniform included.

Iterations per solve do not depend on the machine's load, and an iteration costs about the same in
every attempt: they are the cost to compare ("iters vs first"); the times are shown beside them.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

import diffik as dk

sys.path.insert(0, os.path.dirname(__file__))
from _robots import held_out_robots, reference_robots  # noqa: E402

AT_LIMIT = 1e-4  # rad: a joint this close to a limit counts as at it
STATIONARY = 1e-2  # |projected J^T e| / (|J| |e|) below this: a stationary end (local minimum)


def load(name: str):
    """The URDF robot of the benchmark (example-robot-data, pybullet_data) if installed, else the built-in."""
    for ref in reference_robots(quiet=True) + held_out_robots(quiet=True):
        if ref.name == name:
            return dk.Model.from_urdf(ref.path, base=ref.base, tip=ref.tip), f"{name} ({os.path.basename(ref.path)})"
    return dk.robots.load(name), f"{name} (built-in)"


def uniform(lo, hi, n, rng):
    return lo + (hi - lo) * rng.random((n, len(lo)))


def rotvec(R: np.ndarray) -> np.ndarray:
    """The rotation vector of R (angle below pi)."""
    c = np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)
    v = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = np.linalg.norm(v)
    angle = np.arctan2(s, c)
    return v * (angle / s) if s > 1e-12 else v


def stationarity(robot, q, target, lo, hi) -> float:
    """|J^T e| over the directions the limits leave free, relative to sigma_max(J) |e|: near 0 at a
    (limit-bound) local minimum of the error, near 1 where the error still falls steeply."""
    T, J = robot.fk_jacobian(q)
    e = np.concatenate([target[:3, 3] - T[:3, 3], rotvec(target[:3, :3] @ T[:3, :3].T)])
    g = J.T @ e
    g[(q - lo < AT_LIMIT) & (g < 0)] = 0.0
    g[(hi - q < AT_LIMIT) & (g > 0)] = 0.0
    return float(np.linalg.norm(g) / (np.linalg.norm(J, 2) * np.linalg.norm(e) + 1e-300))


def pct(x) -> str:
    return f"{100 * np.mean(x):5.1f}%" if len(x) else "   - "


# --- attempts ------------------------------------------------------------------------------------


def section_attempts(robot, T, Qt, Q0, lo, hi, rng) -> None:
    n, nq = Q0.shape
    one = dk.IkSolver(robot, max_restarts=0)
    res = [one.solve(T[i], Q0[i]) for i in range(n)]
    ok = np.array([r.success for r in res])
    status = np.array([r.status for r in res])
    its = np.array([r.iterations for r in res])
    Qe = np.array([r.q for r in res])
    pos = np.array([r.position_error for r in res])
    rot = np.array([r.rotation_error for r in res])
    elapsed = np.array([r.elapsed for r in res])
    at = (Qe - lo < AT_LIMIT) | (hi - Qe < AT_LIMIT)
    nat = at.sum(axis=1)
    print(f"\n== attempts: one attempt from each of {n} uniform starts (max_restarts=0, defaults otherwise)")
    print(
        f"  converged {pct(ok)}; core time: all {elapsed.sum() * 1e3:.1f} ms, failed {elapsed[~ok].sum() * 1e3:.1f} ms"
    )
    print(f"  {'status':<15} {'share':>6} {'iters med':>9} {'us med':>7} {'pos err med':>11} {'rot err med':>11}")
    for s in ("converged", "stalled", "max_iterations"):
        m = status == s
        if m.any():
            print(
                f"  {s:<15} {pct(m)} {np.median(its[m]):9.0f} {np.median(elapsed[m]) * 1e6:7.1f} "
                f"{np.median(pos[m]):11.2e} {np.median(rot[m]):11.2e}"
            )
    fail = ~ok
    stat = np.array([stationarity(robot, Qe[i], T[i], lo, hi) if fail[i] else np.nan for i in range(n)])
    print("\n  failed attempts, by what holds at their end:")
    print(
        "    joints at a limit: "
        + ", ".join(f"{k}: {pct(nat[fail] == k)}" for k in range(4))
        + f", 4+: {pct(nat[fail] >= 4)}"
    )
    print(f"    converged attempts with a joint at a limit: {pct(nat[ok] > 0)}")
    print(
        "    share of failed attempts with joint j at a limit: "
        + " ".join(f"j{j + 1} {pct(at[fail, j])}" for j in range(nq))
    )
    lim_lo = (Qe - lo < AT_LIMIT)[fail]
    print(
        "      of which at the lower limit:                  "
        + " ".join(f"j{j + 1} {pct(lim_lo[at[fail, j], j]) if at[fail, j].any() else '   - '}" for j in range(nq))
    )
    st = stat[fail]
    print(
        f"    stationary end (|P J^T e| < {STATIONARY:g} |J||e|): {pct(st < STATIONARY)}"
        f" (with a joint at a limit: {pct((st < STATIONARY) & (nat[fail] > 0))}, interior: "
        f"{pct((st < STATIONARY) & (nat[fail] == 0))}); median stationarity {np.median(st):.2e}"
    )
    print(
        f"    final error: position median {np.median(pos[fail]):.3f} m (p10 {np.percentile(pos[fail], 10):.3f}), "
        f"rotation median {np.median(rot[fail]):.2f} rad; near misses (pos < 1 mm and rot < 1e-2): "
        f"{pct((pos[fail] < 1e-3) & (rot[fail] < 1e-2))}"
    )

    # Start against the target's configuration (one solution of many on a redundant arm).
    mid = 0.5 * (lo + hi)
    rng_q = hi - lo
    dist = np.linalg.norm((Q0 - Qt) / rng_q, axis=1)
    print("\n  success against the start's distance from the target's configuration (|dq / range|, quartiles):")
    edges = np.quantile(dist, [0, 0.25, 0.5, 0.75, 1])
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        m = (dist >= a) & (dist <= b)
        print(f"    {a:.2f} .. {b:.2f}: {pct(ok[m])}")
    same = (Q0 - mid) * (Qt - mid) > 0
    print("  success when the start lies in the same / the other half of joint j's range as the target's q:")
    print("    " + "  ".join(f"j{j + 1} {pct(ok[same[:, j]])}/{pct(ok[~same[:, j]])}" for j in range(nq)))
    near_lim = np.minimum(Q0 - lo, hi - Q0) / rng_q < 0.1
    print("  success when the start has joint j within 10 % of the range of a limit / not:")
    print("    " + "  ".join(f"j{j + 1} {pct(ok[near_lim[:, j]])}/{pct(ok[~near_lim[:, j]])}" for j in range(nq)))

    # What if: the failed attempts continued without stall detection, and from their start.
    patient = dk.IkSolver(robot, max_restarts=0, stall_window=0, max_iterations=1000)
    idx = np.flatnonzero(fail)
    cont = [patient.solve(T[i], Qe[i]) for i in idx]
    again = [patient.solve(T[i], Q0[i]) for i in idx]
    print("\n  what if the failed attempts had gone on (no stall detection, 1000 iterations):")
    print(
        f"    continued from their end: converged {pct([r.success for r in cont])}, median iterations "
        f"{np.median([r.iterations for r in cont]):.0f}"
    )
    succ = [r for r in again if r.success]
    print(
        f"    rerun from their start:   converged {pct([r.success for r in again])}, median iterations of those "
        f"{np.median([r.iterations for r in succ]) if succ else float('nan'):.0f} (those that converge within 60 "
        f"iterations: {pct([r.success and r.iterations <= 60 for r in again])})"
    )
    by_status = {
        s: np.mean([again[k].success for k in range(len(idx)) if status[idx[k]] == s] or [np.nan])
        for s in ("stalled", "max_iterations")
    }
    print(
        "    of the stalled: "
        + f"{100 * by_status['stalled']:.1f}% converge with patience; of max_iterations: {100 * by_status['max_iterations']:.1f}%"
    )

    # The next attempt from candidate restarts (one each per failed attempt).
    print("\n  next attempt after a failed one, by how its start is drawn (success of that one attempt):")
    cands = {
        "uniform": lambda q, a: uniform(lo, hi, 1, rng)[0],
        "middle 75 % (mid +- 3/8 range)": lambda q, a: mid + 0.75 * (uniform(lo, hi, 1, rng)[0] - mid),
        "middle half (mid +- range/4)": lambda q, a: mid + 0.5 * (uniform(lo, hi, 1, rng)[0] - mid),
        "middle third": lambda q, a: mid + (uniform(lo, hi, 1, rng)[0] - mid) / 3,
        "the mid-range configuration": lambda q, a: mid.copy(),
        "mirror the joints at a limit": lambda q, a: np.where(a, lo + hi - q, q),
        "mirror at-limit, rest uniform": lambda q, a: np.where(a, lo + hi - q, uniform(lo, hi, 1, rng)[0]),
        "end + N(0, 0.1 range)": lambda q, a: np.clip(q + 0.1 * rng_q * rng.standard_normal(nq), lo, hi),
        "end + N(0, 0.3 range)": lambda q, a: np.clip(q + 0.3 * rng_q * rng.standard_normal(nq), lo, hi),
    }
    for label, draw in cands.items():
        rs = [one.solve(T[i], draw(Qe[i], at[i])) for i in idx]
        print(f"    {label:<32} {pct([r.success for r in rs])}")


# --- variants ------------------------------------------------------------------------------------


def solve_all(solver, T, Q0):
    res = [solver.solve(T[i], Q0[i]) for i in range(len(T))]
    ok = np.array([r.success for r in res])
    el = np.array([r.elapsed for r in res]) * 1e6
    att = np.array([r.restarts + 1 for r in res])
    its = np.array([r.iterations for r in res])
    return ok, el, att, its


def line(label, ok, el, att, its, ref=None) -> str:
    ratio = "" if ref is None else f"{np.mean(its) / ref:6.2f}x"
    failed = 1.0 - len(att) / att.sum()
    return (
        f"  {label:<40} {pct(ok)} {np.median(el):8.1f} {np.mean(el):8.1f} {np.percentile(el, 95):8.1f} "
        f"{np.mean(att):6.2f} {100 * failed:6.1f}% {np.mean(its):6.1f} {ratio}"
    )


HEAD = f"  {'':<40} {'solved':>6} {'med us':>8} {'mean us':>8} {'p95 us':>8} {'att.':>6} {'failed':>7} {'iters':>6} iters vs first"


def section_variants(robot, T, Q0, repeats: int) -> None:
    print(f"\n== variants: the built-in restart loop, {len(T)} targets, uniform starts; core time per solve")
    print("   (att. = attempts per solve; failed = share of attempts that end unconverged; iters = per solve)")
    print(HEAD)
    grid = [("default", {})]
    grid += [(f"max_iterations={v}", {"max_iterations": v}) for v in (15, 20, 30, 40, 100)]
    grid += [(f"stall_window={v}", {"stall_window": v}) for v in (0, 1, 3, 4, 8)]
    grid += [(f"stall_ratio={v}", {"stall_ratio": v}) for v in (0.3, 0.5, 0.9, 1.0)]
    grid += [(f"stall_window=1, stall_ratio={v}", {"stall_window": 1, "stall_ratio": v}) for v in (0.5, 0.9)]
    grid += [(f"damping={v}", {"damping": v}) for v in (0.01, 0.1, 10.0)]
    grid += [(f"limit_avoidance={v}", {"limit_avoidance": v}) for v in (0.0, 0.1, 0.45, 0.6, 0.8, 1.0, 1.5, 3.0)]
    grid += [(f"max_step={v}", {"max_step": v}) for v in (0.1, 0.2, 0.3, 0.5, 1.0)]
    grid += [("max_iterations=30, stall_window=1", {"max_iterations": 30, "stall_window": 1})]
    for i in range(min(len(T), 1000)):  # warm-up
        dk.ik(robot, T[i], Q0[i])
    ref = None
    for label, kw in grid:
        solver = dk.IkSolver(robot, **kw)
        best = None
        for _ in range(repeats):  # the least-loaded of the repeats (same results, times differ)
            out = solve_all(solver, T, Q0)
            if best is None or np.median(out[1]) < np.median(best[1]):
                best = out
        if ref is None:
            ref = float(np.mean(best[3]))
        print(line(label, *best, ref))


# --- strategies ----------------------------------------------------------------------------------


def strategies(lo, hi):
    """Restart rules: ``rule(k, q_end, best_q, u, rng)`` gives the start of attempt k + 2 from the end of
    attempt k + 1 (``q_end``), the best configuration so far and a fresh uniform draw ``u``."""
    mid, span = 0.5 * (lo + hi), hi - lo
    at = lambda q: (q - lo < AT_LIMIT) | (hi - q < AT_LIMIT)  # noqa: E731
    middle = lambda u, f: mid + f * (u - mid)  # noqa: E731  (u in the middle fraction f of each range)
    near_mid = lambda rng, sigma: np.clip(mid + sigma * span * rng.standard_normal(len(lo)), lo, hi)  # noqa: E731
    return {
        "uniform": lambda k, q, b, u, rng: u,
        "middle 75 %": lambda k, q, b, u, rng: middle(u, 0.75),
        "middle half": lambda k, q, b, u, rng: middle(u, 0.5),
        "middle third": lambda k, q, b, u, rng: middle(u, 1 / 3),
        "middle half, every 3rd uniform": lambda k, q, b, u, rng: u if k % 3 == 2 else middle(u, 0.5),
        "middle half, every 2nd uniform": lambda k, q, b, u, rng: u if k % 2 else middle(u, 0.5),
        "mid-range first, then uniform": lambda k, q, b, u, rng: mid.copy() if k == 0 else u,
        "mid-range first, then middle half / 3rd uniform": lambda k, q, b, u, rng: (
            mid.copy() if k == 0 else u if k % 3 == 2 else middle(u, 0.5)
        ),
        "mid + N(0, 0.05 range) first, then uniform": lambda k, q, b, u, rng: near_mid(rng, 0.05) if k == 0 else u,
        "mid + N(0, 0.1 range) first, then uniform": lambda k, q, b, u, rng: near_mid(rng, 0.1) if k == 0 else u,
        "mid + N(0, 0.2 range) first, then uniform": lambda k, q, b, u, rng: near_mid(rng, 0.2) if k == 0 else u,
        "mid + N(0, 0.1 range) twice, then uniform": lambda k, q, b, u, rng: near_mid(rng, 0.1) if k < 2 else u,
        "expanding: mid, 1/4, 2/4, 3/4, then uniform": lambda k, q, b, u, rng: middle(u, min(1.0, k / 4)),
        "expanding: 1/4, 2/4, 3/4, then uniform": lambda k, q, b, u, rng: middle(u, min(1.0, (k + 1) / 4)),
        "expanding: mid, 1/8 .. 7/8, then uniform": lambda k, q, b, u, rng: middle(u, min(1.0, k / 8)),
        "mirror at-limit, rest uniform": lambda k, q, b, u, rng: np.where(at(q), lo + hi - q, u),
        "best + N(0, 0.1 range), every 2nd uniform": lambda k, q, b, u, rng: (
            u if k % 2 else np.clip(b + 0.1 * span * rng.standard_normal(len(lo)), lo, hi)
        ),
    }


def section_strategies(robot, T, Q0, lo, hi, seed: int, attempts: int, kw: dict) -> None:
    print(f"\n== strategies: restart loops driven from Python ({attempts} attempts at most), {len(T)} targets")
    print(f"   one attempt per call with {kw or 'the defaults'}; time = the sum of the attempts' core times")
    print(HEAD)
    one = dk.IkSolver(robot, max_restarts=0, **kw)
    for i in range(min(len(T), 1000)):  # warm-up
        one.solve(T[i], Q0[i])
    ref = None
    for name, rule in strategies(lo, hi).items():
        rng = np.random.default_rng(seed)
        oks, els, atts, itss = [], [], [], []
        for i in range(len(T)):
            q, total, best, best_q, its = Q0[i], 0.0, np.inf, Q0[i], 0
            for k in range(attempts):
                r = one.solve(T[i], q)
                total += r.elapsed
                its += r.iterations
                err = r.position_error + r.rotation_error
                if err < best:
                    best, best_q = err, r.q
                if r.success:
                    break
                q = rule(k, r.q, best_q, lo + (hi - lo) * rng.random(len(lo)), rng)
            oks.append(r.success)
            els.append(total * 1e6)
            atts.append(k + 1)
            itss.append(its)
        if ref is None:
            ref = float(np.mean(itss))
        print(line(name, np.array(oks), np.array(els), np.array(atts), np.array(itss), ref))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robot", default="panda", help="panda, ur5, iiwa, xarm7, ... or a built-in name")
    ap.add_argument("--n", type=int, default=2000, help="targets (default 2000)")
    ap.add_argument("--sections", default="attempts,variants,strategies")
    ap.add_argument("--repeats", type=int, default=3, help="timing repeats per variant (the fastest is kept)")
    ap.add_argument("--attempts", type=int, default=21, help="attempts per solve in the strategies section")
    ap.add_argument("--options", default="", help="IkOptions fields for the strategies, e.g. limit_avoidance=0.6")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    robot, label = load(args.robot)
    lo, hi = robot.lower.copy(), robot.upper.copy()
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        lo, hi = np.where(np.isfinite(lo), lo, -np.pi), np.where(np.isfinite(hi), hi, np.pi)
    rng = np.random.default_rng(args.seed)
    Qt = uniform(lo, hi, args.n, rng)
    T = robot.fk(Qt)
    Q0 = uniform(lo, hi, args.n, rng)
    print(f"{label}, nq={robot.nq}; diffik {dk.__version__}; {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print(f"command: python {' '.join(sys.argv)}; load {os.getloadavg()[0]:.2f}")
    print("limits: " + " ".join(f"j{j + 1} [{a:.2f}, {b:.2f}]" for j, (a, b) in enumerate(zip(lo, hi, strict=True))))
    sections = args.sections.split(",")
    if "attempts" in sections:
        section_attempts(robot, T, Qt, Q0, lo, hi, rng)
    if "variants" in sections:
        section_variants(robot, T, Q0, args.repeats)
    if "strategies" in sections:
        kw = {k: float(v) for k, v in (item.split("=") for item in args.options.split(",") if item)}
        kw = {k: int(v) if k in ("max_iterations", "stall_window") else v for k, v in kw.items()}
        section_strategies(robot, T, Q0, lo, hi, args.seed + 1, args.attempts, kw)
    print(f"\nload at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
