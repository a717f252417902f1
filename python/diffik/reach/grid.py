"""The voxel grid of a map: a box cut into cubes of side ``resolution`` (m), and its chunks.

Voxel ``(ix, iy, iz)`` has its centre at ``lower + (index + 1/2) * resolution``; the flat index is
``(iz * ny + iy) * nx + ix`` (x fastest). A *line* is the row of ``nx`` voxels along x at one
``(iy, iz)``; the IK of a line marches along x, each voxel starting from its neighbour's solution, so a
chunk is a run of whole lines (which makes a chunk's result independent of where it runs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._errors import InvalidParameterError, ShapeError


@dataclass(frozen=True)
class Grid:
    """``lower`` (3,) corner of the box (m, map frame), ``resolution`` (m), ``shape`` (nx, ny, nz)."""

    lower: tuple[float, float, float]
    resolution: float
    shape: tuple[int, int, int]

    @property
    def size(self) -> int:
        """Number of voxels."""
        nx, ny, nz = self.shape
        return nx * ny * nz

    @property
    def lines(self) -> int:
        """Number of lines along x (``ny * nz``)."""
        return self.shape[1] * self.shape[2]

    def axis(self, i: int) -> np.ndarray:
        """Centres along axis ``i`` (0, 1, 2 for x, y, z), m."""
        return self.lower[i] + (np.arange(self.shape[i]) + 0.5) * self.resolution

    def centres(self, first_line: int = 0, stop_line: int | None = None) -> np.ndarray:
        """Voxel centres (V, 3), m, of lines ``first_line`` to ``stop_line`` (default all), in flat order."""
        nx, ny, _ = self.shape
        stop = self.lines if stop_line is None else stop_line
        line = np.arange(first_line, stop)
        iy, iz = line % ny, line // ny
        out = np.empty((len(line), nx, 3))
        out[:, :, 0] = self.axis(0)[None, :]
        out[:, :, 1] = (self.lower[1] + (iy + 0.5) * self.resolution)[:, None]
        out[:, :, 2] = (self.lower[2] + (iz + 0.5) * self.resolution)[:, None]
        return out.reshape(-1, 3)

    def index(self, point) -> tuple[int, int, int]:
        """The voxel holding ``point`` (3,), clipped to the box."""
        p = (np.asarray(point, dtype=float) - np.asarray(self.lower)) / self.resolution
        i = [int(np.clip(np.floor(v), 0, n - 1)) for v, n in zip(p, self.shape, strict=True)]
        return (i[0], i[1], i[2])

    def chunks(self, lines_per_chunk: int) -> list[tuple[int, int]]:
        """The ``(first_line, stop_line)`` of each chunk."""
        return [(a, min(a + lines_per_chunk, self.lines)) for a in range(0, self.lines, lines_per_chunk)]


def make_grid(robot, region, resolution, frame=None, max_voxels: int = 50_000_000) -> Grid:
    """The grid of ``region`` (``((xmin, ymin, zmin), (xmax, ymax, zmax))``, m; None: the cube around the
    robot's reach sphere, ``centre +- radius``), cut at ``resolution`` m (the box is widened to whole voxels,
    symmetrically)."""
    try:
        h = float(resolution)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"invalid resolution: got {resolution!r}; give a voxel size in metres") from None
    if not np.isfinite(h) or h <= 0:
        raise InvalidParameterError(f"invalid resolution: got {resolution!r}; it must be a positive size in metres")
    if region is None:
        centre, radius = robot.reach(frame)
        lo, hi = centre - radius, centre + radius
    else:
        try:
            box = np.asarray(region, dtype=float)
        except (TypeError, ValueError):
            raise ShapeError(f"expected region ((xmin, ymin, zmin), (xmax, ymax, zmax)), got {region!r}") from None
        if box.shape != (2, 3):
            raise ShapeError(f"expected region ((xmin, ymin, zmin), (xmax, ymax, zmax)), got shape {box.shape}")
        lo, hi = box
        if not (np.all(np.isfinite(box)) and np.all(hi > lo)):
            raise InvalidParameterError(f"invalid region: got {box.tolist()}; it needs finite values and max > min")
    n = np.maximum(1, np.ceil((hi - lo) / h - 1e-9)).astype(np.int64)
    total = int(np.prod(n))
    if total > max_voxels:
        raise InvalidParameterError(
            f"invalid resolution: {h} m cuts the region into {total} voxels, more than {max_voxels}; "
            "give a coarser resolution or a smaller region"
        )
    pad = (n * h - (hi - lo)) / 2
    lower = lo - pad
    return Grid((float(lower[0]), float(lower[1]), float(lower[2])), h, (int(n[0]), int(n[1]), int(n[2])))


__all__ = ["Grid", "make_grid"]
