"""What the ``diffik`` command reads and says: a robot by built-in name or URDF path, numbers checked by
the flag that gave them, warnings on stderr, and the library's messages in the command's words.

Used by :mod:`diffik.cli` and the ``_command`` modules of the optional layers; not a public module.
"""

from __future__ import annotations

import math
import pathlib
import re
import sys
from collections.abc import Sequence
from typing import Literal

import numpy as np

from . import robots
from ._errors import InvalidParameterError, UnknownNameError

#: Keyword arguments of the library that are flags of the command: ``pass tip= with one of`` in a library
#: message becomes ``pass --tip with one of``.
FLAGS = {
    "base": "--base",
    "tip": "--tip",
    "frame": "--frame",
    "q0": "--q0",
    "task": "--task",
    "seed": "--seed",
    "tolerance": "--tolerance",
    "max_time": "--max-time",
    "objective": "--objective",
    "min_distance": "--min-distance",
    "resolution": "--resolution",
    "orientations": "--orientations",
    "max_restarts": "--max-restarts",
    "chunk_size": "--chunk-size",
}
_KEYWORD = re.compile(r"\b(" + "|".join(FLAGS) + r")=(?=[\s,;:.)]|$)")


def cli_words(message: str) -> str:
    """A library message with its keyword arguments written as the command's flags."""
    return _KEYWORD.sub(lambda m: FLAGS[m.group(1)], message)


def is_builtin(source: str) -> bool:
    return pathlib.Path(source).suffix.lower() != ".urdf" and source in robots.names()


def load(
    source: str, base: str | None = None, tip: str | None = None, floating_base: Literal["free", "planar"] | None = None
):
    """The robot a user named: a built-in (``diffik robots``) or a URDF file: the whole tree, on a
    ``floating_base`` ("free" or "planar") when given, or the chain from ``base`` (default: the root link)
    to ``tip``."""
    from ._diffik import Model

    if is_builtin(source):
        if floating_base is not None:
            raise InvalidParameterError(
                f"--floating-base puts a URDF's tree on a moving base; the built-in '{source}' is a fixed arm: "
                "drop it, or give a URDF file"
            )
        if base is not None or tip is not None:
            raise InvalidParameterError(
                f"--base and --tip choose the chain of a URDF file; the built-in '{source}' has one chain "
                f"({robots.load(source).base} -> {robots.load(source).tip}): drop them, or use --frame for another frame"
            )
        return robots.load(source)
    path = pathlib.Path(source)
    if not path.is_file():
        if path.suffix.lower() == ".urdf" or "/" in source or "\\" in source:
            raise InvalidParameterError(f"no URDF file '{source}': give the path of a URDF file or a built-in robot")
        names = robots.names()
        raise UnknownNameError(
            f"unknown robot '{source}'; valid names: {', '.join(names)} (or the path of a URDF file)"
        )
    if floating_base is not None and tip is not None:
        raise InvalidParameterError(
            "--floating-base loads the whole tree and --tip cuts one chain of it: give one of them "
            "(with --floating-base, name the frame to report with --frame)"
        )
    return Model.from_urdf(str(path), base=base, tip=tip, floating_base=floating_base)


def q_entries(robot) -> list[tuple[int, str, str]]:
    """For each entry of q: (1-based joint number, joint name, unit "rad", "m" or "" (a quaternion's
    entry, no unit)); a free-flyer's q is x, y, z (m) then its quaternion, a planar base's x, y (m) then yaw."""
    out: list[tuple[int, str, str]] = [(0, "", "")] * robot.nq
    for j, (name, kind) in enumerate(zip(robot.joint_names, robot.joint_kinds, strict=True)):
        at = robot.idx_q(name)
        if at is None:  # a mimic joint: no entry of its own
            continue
        units = {
            "prismatic": ["m"],
            "free-flyer": ["m"] * 3 + [""] * 4,
            "planar": ["m", "m", "rad"],
            "spherical": [""] * 4,
        }.get(kind, ["rad"])
        for k, unit in enumerate(units):
            out[at + k] = (j + 1, name, unit)
    return out


def q_layout(robot) -> str:
    """What q holds, for a message: "q takes 7 values, one per joint" or, with a moving base, its parts."""
    base = {"free-flyer": "x y z qx qy qz qw", "planar": "x y yaw"}.get(robot.joint_kinds[0] if robot.nq else "")
    if base is None:
        return f"q takes {robot.nq} values, one per joint"
    n = len(base.split())
    return f"q takes {robot.nq} values: the base's {n} ({base}), then {robot.nq - n} for the joints"


def angular(robot) -> np.ndarray:
    """(nq,) bool: the entries of q that are angles (what --degrees converts)."""
    return np.array([unit == "rad" for _, _, unit in q_entries(robot)], dtype=bool)


def finite(flag: str, values: Sequence[float] | None) -> None:
    """Refuses NaN or infinity in the numbers of ``flag``, naming its position (1-based)."""
    for i, v in enumerate(values or []):
        if not math.isfinite(v):
            raise InvalidParameterError(f"{flag} value {i + 1} is {v}: give finite numbers")


def warn(message: str) -> None:
    print(f"diffik: warning: {message}", file=sys.stderr)


def warn_outside_limits(robot, q: np.ndarray, degrees: bool = False) -> None:
    """One stderr line per joint value outside its limits (joints numbered from 1, as in 'panda_joint4')."""
    entries = q_entries(robot)
    if q.shape != (len(entries),):
        return
    for i in np.flatnonzero((q < robot.lower) | (q > robot.upper)):
        number, name, unit = entries[i]
        lo, hi, v = robot.lower[i], robot.upper[i], q[i]
        if degrees and unit == "rad":
            unit, lo, hi, v = "deg", np.rad2deg(lo), np.rad2deg(hi), np.rad2deg(v)
        unit = f" {unit}" if unit else ""
        warn(
            f"joint {number} '{name}' is {v:.6g}{unit}, outside its limits [{lo:.6g}, {hi:.6g}] "
            "(the pose is computed all the same)"
        )


def warn_unit_quaternion(quat: Sequence[float] | None) -> None:
    """Warns when ``--quat`` is not of unit length (it is normalised)."""
    if quat is None:
        return
    norm = float(np.linalg.norm(quat))
    if norm > 0 and abs(norm - 1.0) > 1e-6:
        unit = np.asarray(quat, dtype=float) / norm
        shown = ", ".join(f"{x:.6g}" for x in unit + 0.0)
        warn(f"--quat has length {norm:.6g}, not 1: normalised to ({shown})")
