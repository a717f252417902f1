"""Where the benchmarks' robot descriptions live: the reference robots the solver is compared on, and a
held-out set it was not tuned on. Files come from installed packages (example-robot-data, pybullet);
a robot whose package is missing is skipped by the caller.
"""

from __future__ import annotations

import pathlib
import site
from dataclasses import dataclass


@dataclass(frozen=True)
class Reference:
    """A robot description file and the chain of it that is benchmarked."""

    name: str
    path: str
    base: str | None
    tip: str
    builtin: str | None = None  # diffik's built-in model of the same robot, if any


def site_dirs() -> list[pathlib.Path]:
    """This interpreter's site-packages directories, the user's included."""
    paths = [pathlib.Path(p) for p in site.getsitepackages()]
    user = site.getusersitepackages()
    if user:
        paths.append(pathlib.Path(user))
    return paths


def find_data_file(*relative: str) -> pathlib.Path | None:
    """The first site-packages directory holding `relative`, joined with it; None if none does."""
    for base in site_dirs():
        candidate = base.joinpath(*relative)
        if candidate.exists():
            return candidate
    return None


ERD = ("cmeel.prefix", "share", "example-robot-data", "robots")

# name: (location under site-packages, base link (None: the root), tip link, diffik built-in)
REFERENCE = {
    "panda": (ERD + ("panda_description", "urdf", "panda.urdf"), None, "panda_link8", "panda"),
    "ur5": (ERD + ("ur_description", "urdf", "ur5_robot.urdf"), "base_link", "tool0", "ur5"),
    "iiwa": (("pybullet_data", "kuka_iiwa", "model.urdf"), None, "lbr_iiwa_link_7", "iiwa14"),
}

# Whole robots (trees): name -> location under site-packages. Humanoids, a quadruped, a dual arm, a hand,
# mobile manipulators, and the Panda's own URDF with its fingers.
WHOLE = {
    "talos": ERD + ("talos_data", "robots", "talos_reduced.urdf"),
    "solo12": ERD + ("solo_description", "robots", "solo12.urdf"),
    "baxter": ERD + ("baxter_description", "urdf", "baxter.urdf"),
    "allegro": ERD + ("allegro_hand_description", "urdf", "allegro_right_hand.urdf"),
    "romeo": ERD + ("romeo_description", "urdf", "romeo.urdf"),
    "tiago": ERD + ("tiago_description", "robots", "tiago.urdf"),
    "pr2": ERD + ("pr2_description", "urdf", "pr2.urdf"),
    "panda_tree": ERD + ("panda_description", "urdf", "panda.urdf"),
}

# Robots the IK solver's defaults were never tuned on (all of example-robot-data).
HELD_OUT = {
    "xarm7": (ERD + ("xarm_description", "urdf", "xarm7.urdf"), "link_base", "link_eef", None),
    "z1": (ERD + ("z1_description", "urdf", "z1.urdf"), "link00", "link06", None),
    "ur10": (ERD + ("ur_description", "urdf", "ur10_robot.urdf"), "base_link", "tool0", None),
}


def _installed(table: dict, quiet: bool) -> list[Reference]:
    out = []
    for name, (rel, base, tip, builtin) in table.items():
        path = find_data_file(*rel)
        if path is None:
            if not quiet:
                print(f"# {name}: {'/'.join(rel)} is not installed (pip install example-robot-data pybullet); skipped")
            continue
        out.append(Reference(name, str(path), base, tip, builtin))
    return out


def reference_robots(quiet: bool = False) -> list[Reference]:
    """Panda and UR5 of example-robot-data, the KUKA iiwa of pybullet_data: those that are installed."""
    return _installed(REFERENCE, quiet)


def held_out_robots(quiet: bool = False) -> list[Reference]:
    """xArm7, Unitree Z1 and UR10 of example-robot-data: those that are installed."""
    return _installed(HELD_OUT, quiet)
