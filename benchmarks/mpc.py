"""One MPC step on the Panda from Python against the horizon N, and the same QP solved by OSQP.

    python benchmarks/mpc.py [--quick]

Each controller follows a target 5 cm and 0.1 rad away from q0 with the model's position and speed
limits and an acceleration limit of 20 rad/s^2, stepped 50 times from rest (then reset), as in a control
loop; the time is the median per `mpc.step(q, target, dt=DT)` call, building the returned rates included (the
mean and the 95th percentile beside it for the band rows: the first steps, while the tool moves and
the active set changes, cost the most). Rows:

- diffik, band: `MPC(solver="banded")` (the default), the horizon's QP over the predicted configurations
  on the band interior-point solver;
- diffik, dense: `MPC(solver="dense")`, the condensed QP on the dense active-set solver;
- diffik, band + 3 obstacles: the built-in capsules, self-collision pairs and three balls near the path;
- OSQP: the band step's own QP (`mpc.last_qp()`, as scipy sparse matrices), solved by OSQP at
  eps 1e-8 with polishing: `update` of the values and `solve` per step on a problem set up once (as an
  OSQP user would run an MPC), and set-up plus solve. Only the QP: the linearisation is not counted, so
  the ratio flatters OSQP. Its answer is compared with the band solver's.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _timing import cpu_name  # noqa: E402

import diffik as dk  # noqa: E402

Q0 = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.78])
DT = 0.01
LOOP = 50
# OSQP's iteration cap: at eps 1e-8 its ADMM may need thousands of iterations on long horizons
MAX_OSQP_ITERATIONS = 4000


def make(robot: dk.Model, horizon: int, solver: str, obstacles: bool) -> dk.control.MPC:
    limits = [dk.control.PositionLimit(), dk.control.VelocityLimit(), dk.control.AccelerationLimit([20.0] * 7)]
    if obstacles:
        scene = dk.collision.CollisionModel.builtin(robot)
        tip = robot.fk(Q0)[:3, 3]
        # three balls 3 to 5 cm from the hand, within the influence distance
        for k, offset in enumerate([(0.0, 0.17, -0.05), (0.1, -0.12, 0.0), (-0.1, 0.08, -0.06)]):
            pose = np.eye(4)
            pose[:3, 3] = tip + offset
            scene.add_obstacle(f"ball{k}", dk.collision.Sphere(0.04), pose)
        limits.append(dk.control.CollisionLimit(scene, influence=0.10, safety=0.02, gain=0.5))
    return dk.control.MPC(robot, limits=limits, horizon=horizon, solver=solver)


def target_pose(robot: dk.Model) -> np.ndarray:
    t = robot.fk(Q0)
    t[:3, 3] += [0.05, -0.02, 0.01]
    w = np.array([0.1, 0.0, -0.05])
    t[:3, :3] = t[:3, :3] @ dk.spatial.exp_so3(w)
    return t


def time_steps(robot: dk.Model, factory, loops: int, keep_qps: bool = False):
    """Seconds of every step over `loops` loops of LOOP steps, each from a fresh controller (made by
    `factory()`, not timed) at rest; optionally the QPs of the first timed loop."""
    target = target_pose(robot)
    times, qps = [], []
    for loop in range(loops + 1):
        fresh = factory()
        q = Q0.copy()
        for _ in range(LOOP):
            t0 = time.perf_counter()
            v = fresh.step(q, target, dt=DT)
            elapsed = time.perf_counter() - t0
            if loop > 0:
                times.append(elapsed)
            if keep_qps and loop == 1:
                qps.append(fresh.last_qp())
            q = q + DT * v
    return np.array(times), qps


class Quiet:
    """Silences the C library's stdout (OSQP prints a line when polishing finds no active set)."""

    def __enter__(self) -> None:
        sys.stdout.flush()
        self.saved = os.dup(1)
        self.null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(self.null, 1)

    def __exit__(self, *exc: object) -> None:
        os.dup2(self.saved, 1)
        os.close(self.saved)
        os.close(self.null)


def osqp_times(qps: list[dict], repeat: int) -> tuple[float, float, float, float]:
    """Median seconds of update+solve and of setup+solve over the QPs, the largest |z - z_band|, and the
    fraction of update+solve calls OSQP did not report solved (to eps 1e-8 within its iteration cap)."""
    import osqp
    from scipy import sparse

    # one sparsity pattern for every step (the union of the steps' non-zeros, explicit zeros kept), so
    # that OSQP's update of the values applies
    p_mask = np.triu(np.any([qp["P"] != 0 for qp in qps], axis=0))
    a_mask = np.any([qp["A"] != 0 for qp in qps], axis=0)

    def pattern(m: np.ndarray, mask: np.ndarray):
        rows, cols = np.nonzero(mask)
        return sparse.csc_matrix((m[rows, cols], (rows, cols)), shape=m.shape)

    def csc(qp):
        return pattern(qp["P"], p_mask), pattern(qp["A"], a_mask)

    settings = dict(eps_abs=1e-8, eps_rel=1e-8, polishing=True, verbose=False, max_iter=MAX_OSQP_ITERATIONS)
    # the sparsity pattern of the first QP holds for all (the same rows each step, no collision rows)
    P0, A0 = csc(qps[0])
    solver = osqp.OSQP()
    solver.setup(P0, qps[0]["q"], A0, np.clip(qps[0]["l"], -1e20, 1e20), np.clip(qps[0]["u"], -1e20, 1e20), **settings)
    update, setup, worst, unsolved = [], [], 0.0, 0
    for _ in range(repeat):
        for qp in qps:
            P, A = csc(qp)
            lo, up = np.clip(qp["l"], -1e20, 1e20), np.clip(qp["u"], -1e20, 1e20)
            t0 = time.perf_counter()
            solver.update(q=qp["q"], l=lo, u=up, Px=P.data, Ax=A.data)
            result = solver.solve()
            update.append(time.perf_counter() - t0)
            if result.info.status != "solved":
                unsolved += 1
            worst = max(worst, float(np.abs(result.x - qp["z"]).max()))
            t0 = time.perf_counter()
            fresh = osqp.OSQP()
            fresh.setup(P, qp["q"], A, lo, up, **settings)
            fresh.solve()
            setup.append(time.perf_counter() - t0)
    return float(np.median(update)), float(np.median(setup)), worst, unsolved / len(update)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer loops (a smoke run)")
    parser.add_argument("--horizons", type=int, nargs="+", default=[5, 10, 20, 40], help="the N to run")
    args = parser.parse_args()
    loops = 2 if args.quick else 10
    robot = dk.robots.panda()
    print(f"# MPC step on the Panda from Python, {cpu_name()}; median per call over {loops} x {LOOP} steps")
    try:
        import osqp  # noqa: F401

        have_osqp = True
    except ImportError:
        have_osqp = False
        print("# osqp is not installed (pip install osqp): its rows are left out")
    header = f"{'N':>3} {'band us':>9} {'mean':>6} {'p95':>6} {'dense us':>9} {'dense/band':>10}"
    header += f" {'band+3 obst us':>15} {'mean':>6} {'p95':>6}"
    if have_osqp:
        header += f" {'OSQP upd+solve us':>18} {'OSQP/band':>10} {'OSQP setup+solve us':>20} {'|z-z_band|':>11}"
        header += f" {'unsolved':>9}"
    print(header)
    for horizon in args.horizons:
        row, spread = {}, {}
        for name, solver, obstacles in [("band", "banded", False), ("dense", "dense", False), ("obst", "banded", True)]:
            if name == "dense" and horizon == 40 and args.quick:
                row[name], spread[name] = float("nan"), ""
                continue

            def factory(h=horizon, s=solver, o=obstacles):
                return make(robot, h, s, o)

            times, qps = time_steps(robot, factory, loops, keep_qps=(name == "band"))
            row[name] = float(np.median(times))
            spread[name] = f" {times.mean() * 1e6:>6.0f} {np.percentile(times, 95) * 1e6:>6.0f}"
            if name == "band":
                band_qps = [qp for qp in qps if qp is not None]
        line = (
            f"{horizon:>3} {row['band'] * 1e6:>9.0f}{spread['band']} {row['dense'] * 1e6:>9.0f}"
            f" {row['dense'] / row['band']:>10.2f} {row['obst'] * 1e6:>15.0f}{spread['obst']}"
        )
        if have_osqp:
            with Quiet():  # once around the whole run: the timed calls are not slowed
                upd, setup, worst, unsolved = osqp_times(band_qps, 1 if args.quick else 3)
            line += f" {upd * 1e6:>18.0f} {upd / row['band']:>10.2f} {setup * 1e6:>20.0f} {worst:>11.1e}"
            line += f" {unsolved:>9.0%}"
        print(line)


if __name__ == "__main__":
    main()
