"""Speed of dk.linalg on Panda Jacobians (6 x 7): diffik against numpy, in one process.

Run:  python benchmarks/linalg.py [--repeat 15] [--calls 5000] [--batch 100000]

For each operation it prints the median time of a single Python call, the core's cost per matrix
(a batch run on one thread, in a child process with RAYON_NUM_THREADS=1, so Python's overhead is spread
over the whole batch), the difference (the binding's overhead per call), the numpy equivalent and the
ratio numpy / diffik (> 1 means diffik is faster), then batched throughput on every core.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys

import numpy as np

import diffik as dk
from diffik import linalg as la

sys.path.insert(0, os.path.dirname(__file__))
from _timing import cpu_name, once, per_call  # noqa: E402

LAMBDA = 0.05


def numpy_dls(J):
    m = J.shape[0]
    return J.T @ np.linalg.inv(J @ J.T + LAMBDA**2 * np.eye(m))


def numpy_dls_solve(J, x):
    return J.T @ np.linalg.solve(J @ J.T + LAMBDA**2 * np.eye(J.shape[0]), x)


def operations():
    """name -> (diffik function of J, numpy function of J or None)."""
    return {
        "pinv": (la.pinv, np.linalg.pinv),
        "dls": (lambda J: la.dls(J, LAMBDA), numpy_dls),
        "dls_adaptive": (lambda J: la.dls_adaptive(J, 0.1, 0.1), None),
        "singular_values": (la.singular_values, lambda J: np.linalg.svd(J, compute_uv=False)),
        "right_inverse": (la.right_inverse, lambda J: J.T @ np.linalg.inv(J @ J.T)),
        "nullspace_projector": (la.nullspace_projector, lambda J: np.eye(J.shape[1]) - np.linalg.pinv(J) @ J),
    }


def jacobians(count: int, seed: int) -> np.ndarray:
    robot = dk.robots.panda()
    return robot.jacobian(robot.random_configurations(count, seed=seed))


def solves():
    """name -> (diffik function of (J, x), numpy function of (J, x))."""
    return {
        "solve_pinv": (la.solve_pinv, lambda J, x: np.linalg.pinv(J) @ x),
        "solve_dls": (lambda J, x: la.solve_dls(J, x, LAMBDA), numpy_dls_solve),
        "dls(J) @ x": (lambda J, x: la.dls(J, LAMBDA) @ x, numpy_dls_solve),
    }


def core_costs(batch: int, repeat: int) -> dict[str, float]:
    """Seconds per matrix of each operation in one batch call on one thread (run in this process)."""
    Js = jacobians(batch, 1)
    xs = np.random.default_rng(3).normal(size=(batch, 6))
    costs = {name: once(lambda f=f: f(Js), repeat) / batch for name, (f, _) in operations().items()}
    for name in ("solve_pinv", "solve_dls"):
        f = solves()[name][0]
        costs[name] = once(lambda f=f: f(Js, xs), repeat) / batch
    return costs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--calls", type=int, default=5000)
    ap.add_argument("--batch", type=int, default=100_000)
    ap.add_argument("--core-only", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()

    if args.core_only:
        print(json.dumps(core_costs(args.batch, max(3, args.repeat // 3))))
        return

    env = dict(os.environ, RAYON_NUM_THREADS="1")
    child = subprocess.run(
        [sys.executable, __file__, "--core-only", "--batch", str(args.batch), "--repeat", str(args.repeat)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    core = json.loads(child.stdout)

    Js = list(jacobians(args.calls, 0))
    xs = np.random.default_rng(2).normal(size=(args.calls, 6))
    print(f"machine: {cpu_name()}, {os.cpu_count()} cores; python {platform.python_version()}; numpy {np.__version__}")
    print(f"diffik {dk.__version__}; Panda Jacobians (6 x 7) at random configurations; damping {LAMBDA}")
    print(f"{'single call':<22} {'diffik':>9} {'core':>9} {'overhead':>9} {'numpy':>9} {'ratio':>7}")
    for name, (f, ref) in operations().items():
        t = per_call(f, Js, args.repeat)
        c = core[name]
        tn = per_call(ref, Js, args.repeat) if ref else None
        ntxt = f"{tn * 1e6:7.2f}us" if tn else "       -"
        rtxt = f"{tn / t:6.1f}x" if tn else "     -"
        print(f"{name:<22} {t * 1e6:7.2f}us {c * 1e6:7.2f}us {(t - c) * 1e6:7.2f}us {ntxt} {rtxt}")
    pairs = list(zip(Js, xs, strict=True))
    for name, (f, ref) in solves().items():
        t = per_call(lambda a, f=f: f(a[0], a[1]), pairs, args.repeat)
        tn = per_call(lambda a, ref=ref: ref(a[0], a[1]), pairs, args.repeat)
        c = core.get(name)
        ctxt = f"{c * 1e6:7.2f}us {(t - c) * 1e6:7.2f}us" if c else f"{'':>9} {'':>9}"
        print(f"{name:<22} {t * 1e6:7.2f}us {ctxt} {tn * 1e6:7.2f}us {tn / t:6.1f}x")

    JB = jacobians(args.batch, 1)
    print(f"batched, {args.batch} matrices, every core:")
    for name in ("pinv", "dls"):
        f, ref = operations()[name]
        t = once(lambda f=f: f(JB), max(3, args.repeat // 3))
        line = f"  {name:<8} {t * 1e3:8.1f} ms = {args.batch / t / 1e6:5.2f} M/s"
        if name == "pinv":
            tn = once(lambda ref=ref: ref(JB), max(3, args.repeat // 3))
            line += f"; numpy.linalg.pinv on the stack {tn * 1e3:8.1f} ms, ratio {tn / t:5.1f}x"
        print(line)


if __name__ == "__main__":
    main()
