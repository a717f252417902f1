"""One chunk of a reachability map: IK and analysis of every (voxel, orientation) of a run of lines.

This is the only place where a map is computed; both executors call :func:`solve_lines` on the same
chunks, so a chunk's result does not depend on where it runs. Per line, the voxels are solved in order
of x; a voxel's IK for orientation k starts from the solution of the previous voxel for the same
orientation when that one converged, else from the neutral configuration (then ``max_restarts`` random
restarts follow, seeded per query). Queries that :mod:`~diffik.reach.prefilter` proves out of reach
are not sent to the solver.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .grid import Grid
from .prefilter import WristBound


@dataclass(frozen=True)
class MapSpec:
    """What every chunk of one map needs (picklable: it travels to Ray workers with the model)."""

    grid: Grid
    rotations: np.ndarray  # (K, 3, 3)
    kind: str  # "full" or "approach"
    frame: str | None
    ik_options: dict = field(default_factory=dict)
    seed: int = 0
    solutions: bool = False

    def solve(self, robot, first: int, stop: int) -> dict:
        return solve_lines(robot, self, first, stop)


def ik_task(kind: str) -> dict:
    """The IK task of an orientation set: the whole pose, or the pose less the roll about the tool z axis."""
    return {} if kind == "full" else {"task": [1, 1, 1, 1, 1, 0], "axes": "target"}


def solve_lines(robot, spec: MapSpec, first: int, stop: int) -> dict:
    """Lines ``first`` to ``stop`` of ``spec.grid``: per voxel (V = lines x nx, flat order) the arrays
    ``reachable`` (V, K) bool, ``manipulability`` (V,) and ``min_sigma`` (V,) (the largest over the voxel's
    solved orientations, 0 where none), ``best_q`` (V, n) (the solution of largest manipulability, the
    neutral configuration where none), ``q`` (V, K, n) with ``solutions`` (NaN where unsolved), and the
    counts ``queries``, ``filtered`` (proved out of reach) and ``solved``."""
    from .. import IkOptions, analyze, ik

    grid = spec.grid
    nx = grid.shape[0]
    rotations = np.asarray(spec.rotations, dtype=float)
    k = len(rotations)
    lines = stop - first
    n = robot.nq
    options = IkOptions(**{**ik_task(spec.kind), **spec.ik_options, "frame": spec.frame})
    bound = WristBound(robot, spec.frame, options)
    centres = grid.centres(first, stop).reshape(lines, nx, 3)
    items = lines * k
    targets = np.zeros((items, 4, 4))
    targets[:, 3, 3] = 1.0
    targets[:, :3, :3] = np.tile(rotations, (lines, 1, 1))
    neutral = robot.neutral()
    reachable = np.zeros((lines, nx, k), dtype=bool)
    q_all = np.full((lines, nx, k, n), np.nan)
    prev_q = np.tile(neutral, (items, 1))
    prev_ok = np.zeros(items, dtype=bool)
    filtered = 0
    base_seed = spec.seed + first * nx * k
    for ix in range(nx):
        targets[:, :3, 3] = np.repeat(centres[:, ix], k, axis=0)
        keep = bound.may_reach(targets)
        filtered += int(items - keep.sum())
        ok = np.zeros(items, dtype=bool)
        if keep.any():
            q0 = np.where(prev_ok[:, None], prev_q, neutral)[keep]
            res = ik(robot, targets[keep], q0, options, seed=base_seed + ix * items)
            success = np.asarray(res.success, dtype=bool)
            ok[keep] = success
            solved_q = np.asarray(res.q)
            q_wave = np.full((items, n), np.nan)
            q_wave[np.flatnonzero(keep)[success]] = solved_q[success]
            q_all[:, ix] = q_wave.reshape(lines, k, n)
            prev_q[keep] = np.where(success[:, None], solved_q, prev_q[keep])
        reachable[:, ix] = ok.reshape(lines, k)
        prev_ok = ok
    v = lines * nx
    solved = reachable.reshape(v, k)
    q_flat = q_all.reshape(v, k, n)
    manip = np.zeros((v, k))
    sigma = np.zeros((v, k))
    if solved.any():
        rep = analyze(robot, q_flat[solved], task="full")
        manip[solved] = rep.manipulability
        sigma[solved] = rep.singular_values[:, -1]
    best = np.argmax(manip, axis=1)
    best_q = q_flat[np.arange(v), best]
    any_solved = np.asarray(solved.any(axis=1), dtype=bool)
    best_q = np.where(any_solved[:, None], best_q, neutral)
    out = {
        "reachable": solved,
        "manipulability": manip.max(axis=1),
        "min_sigma": sigma.max(axis=1),
        "best_q": best_q,
        "queries": np.int64(v * k),
        "filtered": np.int64(filtered),
        "solved": np.int64(solved.sum()),
    }
    if spec.solutions:
        out["q"] = q_flat
    return out


__all__ = ["MapSpec", "ik_task", "solve_lines"]
