"""Sticks for a robot without collision geometry: in the MJCF, thin capsules from each joint's origin to
its children's and to its frames', drawn and never touching anything (no contact, no mass), so that a
video of a whole robot (a replay of a floating-base humanoid, a hand) shows the robot."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from .._diffik import Model

#: Radius of a stick, as a share of the robot's size (the largest distance between two joint origins at
#: the neutral pose), between 4 mm and 2 cm.
STICK_SHARE = 0.012
STICK_RGBA = "0.95 0.45 0.1 1"


def _vec(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in v)


def add_sticks(robot: Model, world: ET.Element, joint_bodies: list[ET.Element]) -> None:
    """Into each joint's body (the world for the base's joints): a capsule to each child joint's origin and
    to each of its frames' origins (those more than 1 mm away). Visual only: ``contype = conaffinity = 0``,
    ``mass = 0`` (a body's inertia comes from its ``<inertial>``)."""
    placements = robot.joint_placements
    origins = robot.fk_all(robot.neutral())[:, :3, 3]
    span = float(np.ptp(origins, axis=0).max()) if len(origins) else 1.0
    radius = min(0.02, max(0.004, STICK_SHARE * span))
    ends: list[list[np.ndarray]] = [[] for _ in robot.joint_names]
    base_ends: list[np.ndarray] = []
    for i, parent in enumerate(robot.parents):
        (base_ends if parent is None else ends[parent]).append(placements[i][:3, 3])
    for parent, offset in zip(robot.frame_parents, robot.frame_placements, strict=True):
        if parent is not None:
            ends[parent].append(offset[:3, 3])
    fixed_base = robot.nq == 0 or robot.joint_kinds[0] not in ("free-flyer", "planar")
    for host, points in [(world, base_ends if fixed_base else []), *zip(joint_bodies, ends, strict=True)]:
        for p in points:
            if np.linalg.norm(p) > 1e-3:
                ET.SubElement(
                    host,
                    "geom",
                    type="capsule",
                    fromto=_vec([0.0, 0.0, 0.0, *p]),
                    size=f"{radius:.6g}",
                    rgba=STICK_RGBA,
                    contype="0",
                    conaffinity="0",
                    mass="0",
                )
