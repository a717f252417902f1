"""Shared fixtures: where the reference URDFs live, seeds and case counts, a ball scene."""

from __future__ import annotations

import os
import pathlib
import sys

import numpy as np
import pytest

# Randomised tests draw this many cases (quick by default, large in CI).
CASES = int(os.environ.get("DIFFIK_TEST_CASES", "25"))
SEED = int(os.environ.get("DIFFIK_TEST_SEED", "0"))


# The reference robots and where their files live: one table, shared with the benchmarks.
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "benchmarks"))
from _robots import REFERENCE as REFERENCE_ROBOTS  # noqa: E402
from _robots import find_data_file  # noqa: E402


def reference_urdf(name: str) -> tuple[pathlib.Path, str | None, str, str]:
    rel, base, tip, builtin = REFERENCE_ROBOTS[name]
    path = find_data_file(*rel)
    if path is None:
        pytest.skip(f"{'/'.join(rel)} is not installed (pip install example-robot-data pybullet)")
    return path, base, tip, builtin


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(SEED)


def ball_scene(robot, centre: np.ndarray, radius: float):
    """The robot's built-in capsules and a ball of ``radius`` (m) at ``centre`` (base frame), and a function
    giving the smallest robot-ball distance (m) at a configuration, by an independent query of every pair."""
    import diffik as dk

    pose = np.eye(4)
    pose[:3, 3] = centre
    cm = dk.collision.CollisionModel.builtin(robot)
    cm.add_obstacle("ball", dk.collision.Sphere(radius), pose)

    def clearance(q: np.ndarray) -> float:
        d = cm.distances(q)
        return min(dist for (_, b), dist in zip(d.names, d.distance, strict=True) if b == "ball")

    return cm, clearance
