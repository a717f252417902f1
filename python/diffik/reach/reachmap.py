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


def load(path) -> ReachMap:
    """A map written by :meth:`ReachMap.save`."""
    try:
        z = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as e:
        raise InvalidParameterError(f"invalid map file {path}: {e}; give a file written by ReachMap.save") from None
    with z:
        if "format" not in z.files or str(z["format"]) != FORMAT:
            raise InvalidParameterError(f"invalid map file {path}: not a diffik reach map ({FORMAT})")
        k = int(z["orientations"])
        lo, shape = z["grid_lower"], z["grid_shape"]
        grid = Grid(
            (float(lo[0]), float(lo[1]), float(lo[2])),
            float(z["grid_resolution"]),
            (int(shape[0]), int(shape[1]), int(shape[2])),
        )
        reachable = np.unpackbits(z["reachable_bits"], axis=1, count=k).astype(bool)
        q = z["q"] if "q" in z.files else None
        return ReachMap(
            grid,
            z["rotations"],
            reachable,
            z["manipulability"],
            z["min_sigma"],
            z["best_q"],
            json.loads(str(z["meta"])),
            q,
        )


__all__ = ["AXES", "FORMAT", "ReachMap", "Slice", "load", "model_hash"]
