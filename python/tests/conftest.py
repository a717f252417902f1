"""Shared fixtures: where the reference URDFs live, seeds and case counts."""

from __future__ import annotations

import os
import pathlib
import site

import numpy as np
import pytest

# Randomised tests draw this many cases (quick by default, large in CI).
CASES = int(os.environ.get("DIFFIK_TEST_CASES", "25"))
SEED = int(os.environ.get("DIFFIK_TEST_SEED", "0"))


def _site_packages() -> list[pathlib.Path]:
    paths = [pathlib.Path(p) for p in site.getsitepackages()]
    user = site.getusersitepackages()
    if user:
        paths.append(pathlib.Path(user))
    return paths


def find_data_file(*relative: str) -> pathlib.Path | None:
    for base in _site_packages():
        candidate = base.joinpath(*relative)
        if candidate.exists():
            return candidate
    return None


ERD = ("cmeel.prefix", "share", "example-robot-data", "robots")

# (name, URDF location, base, tip, built-in)
REFERENCE_ROBOTS = {
    "panda": (ERD + ("panda_description", "urdf", "panda.urdf"), None, "panda_link8", "panda"),
    "ur5": (ERD + ("ur_description", "urdf", "ur5_robot.urdf"), "base_link", "tool0", "ur5"),
    "iiwa": (("pybullet_data", "kuka_iiwa", "model.urdf"), None, "lbr_iiwa_link_7", "iiwa14"),
}


def reference_urdf(name: str) -> tuple[pathlib.Path, str | None, str, str]:
    rel, base, tip, builtin = REFERENCE_ROBOTS[name]
    path = find_data_file(*rel)
    if path is None:
        pytest.skip(f"{'/'.join(rel)} is not installed (pip install example-robot-data pybullet)")
    return path, base, tip, builtin


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(SEED)
