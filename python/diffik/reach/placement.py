"""``dk.reach.base_placement``: where to put a robot's base so that it reaches a set of task poses.

Candidate bases lie on a floor grid: positions ``(x, y)`` at ``resolution`` over ``region`` (m, world
frame), at height ``z``, each turned by ``yaws`` headings about the world z axis (``2 pi j / yaws``). For
each candidate base ``B`` every task pose ``T`` becomes ``B^-1 T`` in the robot's base frame and is
solved by batched IK (cold start from the neutral configuration, seeded restarts; poses proved out of
reach by :mod:`~diffik.reach.prefilter` are skipped) and analyzed. Candidates are ranked by the number
of task poses reached, then by the mean manipulability of the reached ones, then by the smallest.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .._errors import InvalidParameterError, ShapeError
from . import executors
from .prefilter import WristBound
from .progress import Progress
from .reachmap import model_hash
from .store import Checkpoint

#: The IK options of base placement unless told otherwise.
PLACEMENT_IK_OPTIONS = {"max_restarts": 20, "max_iterations": 30}


def base_pose(x: float, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
    """The (4, 4) world pose of a base at ``(x, y, z)`` (m) turned by ``yaw`` (rad) about world z."""
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = [x, y, z]
    return T


@dataclass(frozen=True)
class PlacementSpec:
    """What every chunk of one placement needs (picklable)."""

    candidates: np.ndarray  # (C, 3): x, y, yaw
    z: float
    task_poses: np.ndarray  # (M, 4, 4), world
    frame: str | None
    ik_options: dict = field(default_factory=dict)
    seed: int = 0

    def solve(self, robot, first: int, stop: int) -> dict:
        from .. import IkOptions, analyze, ik

        options = IkOptions(**{**self.ik_options, "frame": self.frame})
        bound = WristBound(robot, self.frame, options)
        m = len(self.task_poses)
        c = stop - first
        bases = np.stack([base_pose(x, y, yaw, self.z) for x, y, yaw in self.candidates[first:stop]])
        local = np.einsum("cij,mjk->cmik", np.linalg.inv(bases), self.task_poses).reshape(c * m, 4, 4)
        local[:, 3] = [0.0, 0.0, 0.0, 1.0]
        keep = bound.may_reach(local)
        reached = np.zeros(c * m, dtype=bool)
        manip = np.zeros(c * m)
        if keep.any():
            res = ik(robot, local[keep], None, options, seed=self.seed + first * m)
            success = np.asarray(res.success, dtype=bool)
            reached[keep] = success
            if success.any():
                idx = np.flatnonzero(keep)[success]
                manip[idx] = analyze(robot, np.asarray(res.q)[success], task="full").manipulability
        return {"reached": reached.reshape(c, m), "manipulability": manip.reshape(c, m)}


@dataclass(frozen=True)
class Placement:
    """Ranked base candidates. ``candidates`` (C, 3): x, y (m), yaw (rad), best first; ``poses`` (C, 4, 4)
    their world poses; ``reached`` (C, M) bools per task pose; ``manipulability`` (C, M) (0 where not
    reached); ``score`` (C,): task poses reached; ``mean_manipulability`` (C,) over the reached ones;
    ``meta``: robot, hash, grid, options, elapsed."""

    candidates: np.ndarray
    poses: np.ndarray
    reached: np.ndarray
    manipulability: np.ndarray
    score: np.ndarray
    mean_manipulability: np.ndarray
    meta: dict

    @property
    def best(self) -> np.ndarray:
        """The (4, 4) world pose of the best base."""
        return self.poses[0]

    def __len__(self) -> int:
        return len(self.candidates)


def _floor_grid(region, resolution, yaws) -> np.ndarray:
    try:
        box = np.asarray(region, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(f"expected region ((xmin, ymin), (xmax, ymax)), got {region!r}") from None
    if box.shape != (2, 2):
        raise ShapeError(f"expected region ((xmin, ymin), (xmax, ymax)), got shape {box.shape}")
    if not (np.all(np.isfinite(box)) and np.all(box[1] >= box[0])):
        raise InvalidParameterError(f"invalid region: got {box.tolist()}; it needs finite values and max >= min")
    try:
        h = float(resolution)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"invalid resolution: got {resolution!r}; give a grid step in metres") from None
    if not np.isfinite(h) or h <= 0:
        raise InvalidParameterError(f"invalid resolution: got {resolution!r}; it must be a positive size in metres")
    if isinstance(yaws, bool) or not isinstance(yaws, int | np.integer) or not 1 <= yaws <= 3600:
        raise InvalidParameterError(f"invalid yaws: got {yaws!r}; give a whole number of headings from 1 to 3600")
    n = np.floor((box[1] - box[0]) / h + 1e-9).astype(int) + 1
    if int(np.prod(n)) * yaws > 10_000_000:
        raise InvalidParameterError("invalid resolution: more than 10 million candidates; give a coarser grid")
    xs = box[0, 0] + np.arange(n[0]) * h
    ys = box[0, 1] + np.arange(n[1]) * h
    yaw = 2 * np.pi * np.arange(yaws) / yaws
    X, Y, W = np.meshgrid(xs, ys, yaw, indexing="ij")
    return np.stack([X.ravel(), Y.ravel(), W.ravel()], axis=1)


def base_placement(
    robot,
    task_poses,
    region=((-1.0, -1.0), (1.0, 1.0)),
    resolution: float = 0.1,
    yaws: int = 8,
    z: float = 0.0,
    frame: str | None = None,
    executor: str = "local",
    address: str | None = None,
    chunk_size: int = 20_000,
    checkpoint=None,
    progress: bool = True,
    seed: int = 0,
    max_retries: int = 3,
    **ik_options,
) -> Placement:
    """Candidate base poses ranked by how many of ``task_poses`` ((M, 4, 4) or (4, 4), world frame, m)
    ``frame`` (default: the tip) reaches from them; see the module text. ``chunk_size`` (IK queries per
    chunk, rounded to whole candidates), ``executor``, ``address``, ``checkpoint``, ``progress`` and
    ``seed`` work as in :func:`diffik.reach.map`; other keywords are ``dk.ik`` options."""
    from .. import IkOptions, __version__

    executors.check_executor(executor)
    poses = np.asarray(task_poses, dtype=float)
    if poses.shape == (4, 4):
        poses = poses[None]
    if poses.ndim != 3 or poses.shape[1:] != (4, 4) or len(poses) == 0:
        raise ShapeError(f"expected task_poses of shape (M, 4, 4) or (4, 4), got shape {poses.shape}")
    if not np.all(np.isfinite(poses)):
        raise InvalidParameterError("invalid task_poses: every value must be finite")
    options = {**PLACEMENT_IK_OPTIONS, **ik_options}
    IkOptions(**{**options, "frame": frame})
    candidates = _floor_grid(region, resolution, yaws)
    m = len(poses)
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int | np.integer) or chunk_size < 1:
        raise InvalidParameterError(f"invalid chunk_size: got {chunk_size!r}; give a positive number of queries")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InvalidParameterError(f"invalid seed: got {seed!r}; must be >= 0")
    per_chunk = max(1, int(round(int(chunk_size) / m)))
    chunks = [(a, min(a + per_chunk, len(candidates))) for a in range(0, len(candidates), per_chunk)]
    spec = PlacementSpec(candidates, float(z), poses, frame, options, int(seed))
    meta = {
        "robot": robot.name,
        "model_hash": model_hash(robot),
        "frame": frame or robot.tip,
        "region": np.asarray(region, dtype=float).tolist(),
        "resolution": float(resolution),
        "yaws": int(yaws),
        "z": float(z),
        "task_poses": poses.tolist(),
        "ik_options": {key: options[key] for key in sorted(options)},
        "seed": int(seed),
        "candidates_per_chunk": per_chunk,
        "diffik_version": __version__,
    }
    c = len(candidates)
    reached = np.zeros((c, m), dtype=bool)
    manip = np.zeros((c, m))
    store = Checkpoint(checkpoint, meta) if checkpoint is not None else None

    def take(i, arrays):
        a, b = chunks[i]
        reached[a:b] = arrays["reached"]
        manip[a:b] = arrays["manipulability"]

    done = sorted(store.done()) if store is not None else []
    for i in done:
        take(i, store.read(i))  # type: ignore[union-attr]
    finished_before = set(done)
    todo = [i for i in range(len(chunks)) if i not in finished_before]
    bar = Progress(
        c * m, progress, "base placement", "queries", initial=sum((b - a) * m for a, b in (chunks[i] for i in done))
    )
    start = time.perf_counter()

    def finished(i, arrays):
        if store is not None:
            store.write(i, arrays)
        take(i, arrays)
        a, b = chunks[i]
        bar.update((b - a) * m)

    try:
        executors.run(robot, spec, chunks, todo, finished, executor, address, max_retries)
    finally:
        bar.close()
    meta["elapsed"] = time.perf_counter() - start
    meta["executor"] = executor
    score = reached.sum(axis=1)
    count = np.maximum(score, 1)
    mean = np.where(score > 0, manip.sum(axis=1) / count, 0.0)
    worst = np.where(reached, manip, np.inf).min(axis=1)
    worst = np.where(score > 0, worst, 0.0)
    order = np.lexsort((np.arange(c), -worst, -mean, -score))
    poses_world = np.stack([base_pose(x, y, w, z) for x, y, w in candidates[order]])
    return Placement(candidates[order], poses_world, reached[order], manip[order], score[order], mean[order], meta)


__all__ = ["PLACEMENT_IK_OPTIONS", "Placement", "base_placement", "base_pose"]
