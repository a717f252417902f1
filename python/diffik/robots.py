"""Built-in robots, written from published kinematic parameters; nothing is downloaded.

>>> import diffik as dk
>>> dk.robots.names()[:3]
['planar2', 'planar3', 'three_link']
>>> dk.robots.panda().nq
7
"""

from __future__ import annotations

from . import _diffik
from ._diffik import Model


def names() -> list[str]:
    """Names of the built-in robots, for :func:`load`."""
    return list(_diffik.robot_names())


def load(name: str) -> Model:
    """A built-in robot by name (see :func:`names`) with its default parameters."""
    return _diffik.robot(name)


def planar2(l1: float = 1.0, l2: float = 1.0) -> Model:
    """Planar 2-link arm in the x-y plane (m); det of its position Jacobian is l1 l2 sin(q2)."""
    return _diffik.robot("planar2", [l1, l2])


def planar3(l1: float = 1.0, l2: float = 1.0, l3: float = 1.0) -> Model:
    """Planar 3-link arm in the x-y plane (m)."""
    return _diffik.robot("planar3", [l1, l2, l3])


def three_link(l1: float = 1.0, l2: float = 1.0, l3: float = 1.0) -> Model:
    """The three-link spatial arm of the Cartesian-control notes: waist at height l1, links l2, l3 (m)."""
    return _diffik.robot("three_link", [l1, l2, l3])


def spherical_wrist() -> Model:
    """Roll-pitch-roll spherical wrist (joints 4, 5, 6 of the notes); det J_rot = -sin(q[1])."""
    return _diffik.robot("spherical_wrist")


def puma560() -> Model:
    """PUMA 560, standard DH of the Robotics Toolbox; q = 0 is its ``qz`` pose."""
    return _diffik.robot("puma560")


def panda() -> Model:
    """Franka Emika Panda; tip ``panda_link8`` (the flange)."""
    return _diffik.robot("panda")


def ur5() -> Model:
    """Universal Robots UR5; tip ``tool0``."""
    return _diffik.robot("ur5")


def iiwa14() -> Model:
    """KUKA LBR iiwa 14 R820; tip ``lbr_iiwa_link_7``."""
    return _diffik.robot("iiwa14")


__all__ = ["iiwa14", "load", "names", "panda", "planar2", "planar3", "puma560", "spherical_wrist", "three_link", "ur5"]
