"""The result of :func:`diffik.reach.map`: a voxel grid with, per voxel, how well the tool reaches it.

Arrays (V voxels in the grid's flat order, x fastest; K orientations; n joints):

- ``centres`` (V, 3), m, in the robot's base frame; ``reachable`` (V, K) bools: orientation k solved at
  voxel v; ``reachability`` (V,): the reachability index, the fraction of the K orientations solved;
- ``manipulability`` (V,): the largest ``sqrt(det(J J^T))`` over the voxel's solved orientations
  (``dk.analyze``, full task), 0 where none; ``min_sigma`` (V,): the largest smallest singular value over
  them, 0 where none; ``best_q`` (V, n): the solution of largest manipulability (neutral where none);
- ``q`` (V, K, n) or None: every solution (NaN where unsolved), when asked with ``solutions=True``;
- ``rotations`` (K, 3, 3), ``grid`` (:class:`~diffik.reach.grid.Grid`), ``meta`` (dict: robot name and
  model hash, resolution, orientation set, IK options, seed, chunking, diffik version, counts).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._errors import InvalidParameterError, UnknownNameError
from .grid import Grid
from .store import plain

#: The axes a map can be sliced across.
AXES = ("x", "y", "z")
#: Format tag of a saved map.
FORMAT = "diffik-reach-map-1"


def model_hash(robot) -> str:
    """A stable 16-hex-digit hash of a model: SHA-256 of ``robot.to_bytes()``."""
    return hashlib.sha256(robot.to_bytes()).hexdigest()[:16]


@dataclass(frozen=True)
class Slice:
    """A plane of a map: ``u`` and ``v`` (the two other axes' centres, m, named ``axes``), and the
    ``(len(v), len(u))`` images ``reachability``, ``manipulability``, ``min_sigma`` (row = v)."""

    axis: str
    value: float
    axes: tuple[str, str]
    u: np.ndarray
    v: np.ndarray
    reachability: np.ndarray
    manipulability: np.ndarray
    min_sigma: np.ndarray


class ReachMap:
    """A reachability and manipulability map (see the module text for the fields)."""

    def __init__(self, grid: Grid, rotations, reachable, manipulability, min_sigma, best_q, meta: dict, q=None):
        self.grid = grid
        self.rotations = np.asarray(rotations, dtype=float)
        self.reachable = np.asarray(reachable, dtype=bool)
        self.manipulability = np.asarray(manipulability, dtype=float)
        self.min_sigma = np.asarray(min_sigma, dtype=float)
        self.best_q = np.asarray(best_q, dtype=float)
        self.q = None if q is None else np.asarray(q, dtype=float)
        self.meta = dict(meta)

    @property
    def centres(self) -> np.ndarray:
        return self.grid.centres()

    @property
    def reachability(self) -> np.ndarray:
        return self.reachable.mean(axis=1)

    @property
    def resolution(self) -> float:
        return self.grid.resolution

    def __len__(self) -> int:
        return self.grid.size

    def __repr__(self) -> str:
        nx, ny, nz = self.grid.shape
        reached = int((self.reachable.any(axis=1)).sum())
        return (
            f"ReachMap(robot='{self.meta.get('robot')}', {nx}x{ny}x{nz} voxels of {self.resolution:g} m, "
            f"{len(self.rotations)} orientations, {reached} voxels reached)"
        )

    def volume(self) -> np.ndarray:
        """(nz, ny, nx) array of the reachability index, for voxel plots (z, y, x order)."""
        nx, ny, nz = self.grid.shape
        return self.reachability.reshape(nz, ny, nx)

    def slice(self, axis: str = "y", value: float = 0.0) -> Slice:
        """The plane of voxels across ``axis`` (``"x"``, ``"y"`` or ``"z"``) nearest ``value`` (m)."""
        if axis not in AXES:
            raise UnknownNameError(f"unknown axis '{axis}'; valid names: {', '.join(AXES)}")
        a = AXES.index(axis)
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise InvalidParameterError(f"invalid value: got {value!r}; give a coordinate in metres") from None
        if not np.isfinite(value):
            raise InvalidParameterError(f"invalid value: got {value}; give a finite coordinate in metres")
        centres = self.grid.axis(a)
        i = int(np.argmin(np.abs(centres - value)))
        nx, ny, nz = self.grid.shape

        def plane(values):
            cube = np.asarray(values).reshape(nz, ny, nx)  # [z, y, x]
            if a == 0:
                return cube[:, :, i]  # rows z, columns y
            if a == 1:
                return cube[:, i, :]  # rows z, columns x
            return cube[i, :, :]  # rows y, columns x

        others = [j for j in range(3) if j != a]
        return Slice(
            axis,
            float(centres[i]),
            (AXES[others[0]], AXES[others[1]]),
            self.grid.axis(others[0]),
            self.grid.axis(others[1]),
            plane(self.reachability),
            plane(self.manipulability),
            plane(self.min_sigma),
        )

    def save(self, path) -> None:
        """Writes the map to ``path`` (``.npz``, compressed; ``reachable`` bit-packed) with its metadata."""
        arrays: dict[str, Any] = {
            "format": np.array(FORMAT),
            "meta": np.array(json.dumps(self.meta, sort_keys=True, default=plain)),
            "grid_lower": np.asarray(self.grid.lower),
            "grid_resolution": np.float64(self.grid.resolution),
            "grid_shape": np.asarray(self.grid.shape, dtype=np.int64),
            "rotations": self.rotations,
            "reachable_bits": np.packbits(self.reachable, axis=1),
            "orientations": np.int64(self.reachable.shape[1]),
            "manipulability": self.manipulability,
            "min_sigma": self.min_sigma,
            "best_q": self.best_q,
        }
        if self.q is not None:
            arrays["q"] = self.q
        with open(path, "wb") as f:
            np.savez_compressed(f, **arrays)


_MAP_KEYS = (
    "format",
    "meta",
    "grid_lower",
    "grid_resolution",
    "grid_shape",
    "rotations",
    "reachable_bits",
    "orientations",
    "manipulability",
    "min_sigma",
    "best_q",
)


def load(path) -> ReachMap:
    """A map written by :meth:`ReachMap.save`. A damaged, truncated, foreign or inconsistent file raises
    InvalidParameterError naming the file and what is wrong; every size is checked against the data
    stored (nothing is allocated from a size the file merely declares)."""
    from .store import read_npz

    hint = "give a file written by ReachMap.save"

    def bad(reason: str) -> InvalidParameterError:
        return InvalidParameterError(f"invalid map file {path}: {reason}; {hint}")

    if isinstance(path, str | bytes) or hasattr(path, "__fspath__"):
        try:
            z = read_npz(path, "map file")
        except InvalidParameterError as e:
            raise InvalidParameterError(f"{e}; {hint}") from None
    else:
        raise InvalidParameterError(f"invalid map file: got {path!r:.80}; give the path of a file")
    if "format" not in z or z["format"].shape != () or str(z["format"]) != FORMAT:
        raise bad(f"not a diffik reach map ({FORMAT})")
    missing = [k for k in _MAP_KEYS if k not in z]
    if missing:
        raise bad(f"it lacks {', '.join(missing)}; it is damaged or was not written by ReachMap.save")

    def array(key: str, ndim: int, kind: str = "f") -> np.ndarray:
        a = z[key]
        if a.ndim != ndim or a.dtype.kind not in kind:
            raise bad(f"'{key}' has shape {a.shape} and dtype {a.dtype}; expected {ndim} dimension(s) of numbers")
        return a

    lo = array("grid_lower", 1, "if")
    shape = array("grid_shape", 1, "iu")
    h = array("grid_resolution", 0, "if")
    if lo.shape != (3,) or shape.shape != (3,) or not np.all(np.isfinite(lo)):
        raise bad(f"the grid's corner {lo.tolist()} and shape {shape.tolist()} must be 3 finite values and 3 counts")
    if not (np.isfinite(h) and h > 0):
        raise bad(f"the grid's resolution is {float(h)}; it must be a positive size in metres")
    if np.any(shape < 1):
        raise bad(f"the grid's shape {shape.tolist()} must be positive counts")
    v = int(np.prod(shape.astype(object)))
    k_arr = array("orientations", 0, "iu")
    k = int(k_arr)
    bits = array("reachable_bits", 2, "u")
    rotations = array("rotations", 3)
    manipulability = array("manipulability", 1)
    min_sigma = array("min_sigma", 1)
    best_q = array("best_q", 2)
    if not (1 <= k and rotations.shape == (k, 3, 3) and bits.shape == (v, -(-k // 8))):
        raise bad(
            f"{k} orientations, {rotations.shape[0]} rotations and reachability bits of shape {bits.shape} "
            f"do not agree with each other and with the grid's {v} voxels"
        )
    for key, a in (("manipulability", manipulability), ("min_sigma", min_sigma), ("best_q", best_q)):
        if a.shape[0] != v:
            raise bad(f"'{key}' has {a.shape[0]} rows for the grid's {v} voxels {tuple(shape.tolist())}")
    q = None
    if "q" in z:
        q = array("q", 3)
        if q.shape[:2] != (v, k) or q.shape[2] != best_q.shape[1]:
            raise bad(f"'q' has shape {q.shape}, expected ({v}, {k}, {best_q.shape[1]})")
    try:
        meta = json.loads(str(z["meta"]))
    except (ValueError, TypeError) as e:
        raise bad(f"its metadata is not JSON ({str(e)[:80]})") from None
    if not isinstance(meta, dict):
        raise bad(f"its metadata is a JSON {type(meta).__name__}, not an object")
    grid = Grid((float(lo[0]), float(lo[1]), float(lo[2])), float(h), (int(shape[0]), int(shape[1]), int(shape[2])))
    reachable = np.unpackbits(bits, axis=1, count=k).astype(bool)
    return ReachMap(grid, rotations, reachable, manipulability, min_sigma, best_q, meta, q)


__all__ = ["AXES", "FORMAT", "ReachMap", "Slice", "load", "model_hash"]
