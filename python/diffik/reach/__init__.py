"""Reachability and manipulability maps of a workspace, and base placement (``dk.reach``).

>>> import diffik as dk
>>> arm = dk.robots.planar2()                                  # links of 1 m in the plane z = 0
>>> m = dk.reach.map(arm, region=((-2.25, -2.25, -0.125), (2.25, 2.25, 0.125)), resolution=0.25,
...                  orientations=1, task="position", progress=False)
>>> m.grid.shape, int((m.reachability > 0).sum())              # the voxels of the disc of radius 2 m
((18, 18, 1), 208)

``map`` voxelises a box, takes a fixed near-uniform set of tool orientations per voxel
(:func:`orientations`), solves batched IK (``dk.ik``) for every (voxel, orientation), skipping poses an
exact bound proves out of reach (:mod:`~diffik.reach.prefilter`), and analyzes each solution
(``dk.analyze``). :func:`base_placement` asks the inverse question: where to put the base so that a set
of task poses is reachable. Both run chunks ``executor="local"`` (this process, all cores) or
``executor="ray"`` (a Ray cluster, ``pip install "diffik[ray]"``), with the same results; ``checkpoint=DIR``
makes a run resumable. See docs/reach.md.
"""

from __future__ import annotations

from .executors import EXECUTORS
from .grid import Grid
from .mapping import DEFAULT_CHUNK_SIZE, MAP_IK_OPTIONS, map
from .orientation_set import orientations
from .placement import Placement, base_placement
from .reachmap import ReachMap, Slice, load, model_hash

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "EXECUTORS",
    "MAP_IK_OPTIONS",
    "Grid",
    "Placement",
    "ReachMap",
    "Slice",
    "base_placement",
    "load",
    "map",
    "model_hash",
    "orientations",
]
