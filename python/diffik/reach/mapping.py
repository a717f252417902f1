"""``dk.reach.map``: voxelise a box, solve IK for every (voxel, orientation), analyze each solution.

The default IK options of a map (:data:`MAP_IK_OPTIONS`) are leaner than ``dk.ik``'s: one random
restart after the warm start (each voxel starts from its x-neighbour's solution), so the index is a
lower bound of the reachable fraction (docs/reach.md measures how close it is to 30 restarts). Any
``dk.ik`` option can be given as a keyword.
"""

from __future__ import annotations

import time

import numpy as np

from .. import __version__
from .._errors import InvalidParameterError
from . import executors
from .grid import make_grid
from .orientation_set import orientations as make_orientations
from .progress import Progress
from .reachmap import ReachMap, model_hash
from .solve import MapSpec, ik_task
from .store import Checkpoint

#: The IK options a map uses unless told otherwise (see the module text).
MAP_IK_OPTIONS = {"max_restarts": 2, "max_iterations": 20}
#: The most (voxel, orientation) pairs one map may have (its bits alone take that many bytes).
MAX_QUERIES = 1_000_000_000
#: Queries per chunk by default (rounded to whole lines of voxels).
DEFAULT_CHUNK_SIZE = 20_000


def _lines_per_chunk(chunk_size, queries_per_line: int) -> int:
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int | np.integer) or chunk_size < 1:
        raise InvalidParameterError(f"invalid chunk_size: got {chunk_size!r}; give a positive number of queries")
    return max(1, int(round(int(chunk_size) / queries_per_line)))


_CHUNK_KEYS = ("reachable", "manipulability", "min_sigma", "best_q", "queries", "filtered", "solved")


def _checked_chunk(store: Checkpoint, i: int, lines: tuple[int, int], nx: int, k: int, n: int, solutions: bool):
    """Chunk ``i`` read back from ``store``, its arrays of the shapes this run gives a chunk of ``lines``."""
    keys = _CHUNK_KEYS + (("q",) if solutions else ())
    arrays = store.read(i, keys)
    v = (lines[1] - lines[0]) * nx
    want = {
        "reachable": (v, k),
        "manipulability": (v,),
        "min_sigma": (v,),
        "best_q": (v, n),
        "queries": (),
        "filtered": (),
        "solved": (),
    }
    if solutions:
        want["q"] = (v, k, n)
    for key, shape in want.items():
        a = arrays[key]
        if a.shape != shape or a.dtype.kind not in "biuf":
            raise InvalidParameterError(
                f"invalid checkpoint: {store.path / f'chunk-{i:06d}.npz'} holds '{key}' of shape {a.shape} "
                f"({a.dtype}), expected {shape}; remove it and rerun to compute that chunk again"
            )
    return arrays


def map(  # the public name is dk.reach.map (shadows the builtin here only)
    robot,
    region=None,
    resolution: float = 0.05,
    orientations: int = 32,
    frame: str | None = None,
    executor: str = "local",
    address: str | None = None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    checkpoint=None,
    progress: bool = True,
    seed: int = 0,
    approach: bool = False,
    solutions: bool = False,
    max_retries: int = 3,
    **ik_options,
) -> ReachMap:
    """A :class:`~diffik.reach.ReachMap` of ``robot``'s ``frame`` (default: the tip) over ``region``.

    ``region``: ``((xmin, ymin, zmin), (xmax, ymax, zmax))``, m, base frame; None: the cube around the
    reach sphere (``robot.reach(frame)``). ``resolution``: voxel side, m. ``orientations``: K, the size of
    the fixed orientation set (:func:`~diffik.reach.orientations`; ``approach=True``: K approach
    directions, roll free). ``executor``: ``"local"`` or ``"ray"`` (``address`` joins a running cluster,
    e.g. ``"ray://head:10001"`` or ``"auto"``; None starts a local one unless Ray is initialised).
    ``chunk_size``: queries per chunk, rounded to whole lines of voxels along x. ``checkpoint``: a
    directory; finished chunks are written there and a rerun with the same arguments resumes. ``seed``:
    of the IK restarts. ``solutions``: keep every solution (V, K, n). Other keywords are ``dk.ik`` options.
    The same arguments give the same map bit for bit, whatever the executor or the number of workers.
    """
    executors.check_executor(executor)
    grid = make_grid(robot, region, resolution, frame)
    kind = "approach" if approach else "full"
    rotations = make_orientations(orientations, kind)
    options = {**MAP_IK_OPTIONS, **ik_options}
    from .. import IkOptions

    IkOptions(**{**ik_task(kind), **options, "frame": frame})  # checks every option here, once
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InvalidParameterError(f"invalid seed: got {seed!r}; must be >= 0")
    k = len(rotations)
    if grid.size * k > MAX_QUERIES:
        raise InvalidParameterError(
            f"invalid resolution: {grid.size} voxels x {k} orientations = {grid.size * k} queries, more than "
            f"{MAX_QUERIES}; give a coarser resolution, a smaller region or fewer orientations"
        )
    nx = grid.shape[0]
    lines = _lines_per_chunk(chunk_size, nx * k)
    chunks = grid.chunks(lines)
    spec = MapSpec(grid, rotations, kind, frame, options, int(seed), bool(solutions))
    meta = {
        "robot": robot.name,
        "model_hash": model_hash(robot),
        "frame": frame or robot.tip,
        "resolution": grid.resolution,
        "grid_lower": list(grid.lower),
        "grid_shape": list(grid.shape),
        "orientation_set": kind,
        "orientations": k,
        "ik_options": {key: options[key] for key in sorted(options)},
        "seed": int(seed),
        "lines_per_chunk": lines,
        "solutions": bool(solutions),
        "diffik_version": __version__,
    }
    v, n = grid.size, robot.nq
    reachable = np.zeros((v, k), dtype=bool)
    manip = np.zeros(v)
    sigma = np.zeros(v)
    best_q = np.tile(robot.neutral(), (v, 1))
    q_all = np.full((v, k, n), np.nan) if solutions else None
    counts = {"queries": 0, "filtered": 0, "solved": 0}
    store = Checkpoint(checkpoint, meta) if checkpoint is not None else None

    def take(i: int, arrays: dict) -> None:
        first, stop = chunks[i]
        sl = slice(first * nx, stop * nx)
        reachable[sl] = arrays["reachable"]
        manip[sl] = arrays["manipulability"]
        sigma[sl] = arrays["min_sigma"]
        best_q[sl] = arrays["best_q"]
        if q_all is not None:
            q_all[sl] = arrays["q"]
        for key in counts:
            counts[key] += int(arrays[key])

    done = sorted(store.done(len(chunks))) if store is not None else []
    for i in done:
        take(i, _checked_chunk(store, i, chunks[i], nx, k, n, solutions))  # type: ignore[arg-type]
    finished_before = set(done)
    todo = [i for i in range(len(chunks)) if i not in finished_before]
    resumed = sum((chunks[i][1] - chunks[i][0]) * nx * k for i in done)
    bar = Progress(v * k, progress, "reach map", "queries", initial=resumed)
    start = time.perf_counter()

    def finished(i: int, arrays: dict) -> None:
        if store is not None:
            store.write(i, arrays)
        take(i, arrays)
        bar.update((chunks[i][1] - chunks[i][0]) * nx * k)

    try:
        executors.run(robot, spec, chunks, todo, finished, executor, address, max_retries)
    finally:
        bar.close()
    meta.update(counts)
    meta["executor"] = executor
    meta["elapsed"] = time.perf_counter() - start
    meta["chunks_resumed"] = len(done)
    return ReachMap(grid, rotations, reachable, manip, sigma, best_q, meta, q_all)


__all__ = ["DEFAULT_CHUNK_SIZE", "MAP_IK_OPTIONS", "map"]
