"""Collision geometry beside a robot model: shapes on its links, world obstacles, signed distances,
witness points and distance Jacobians, for collision constraints of a velocity controller.

Units are metres; poses are (4, 4) in the robot's base frame. A distance is signed (negative =
penetration depth); ``normals`` point from side a (always a robot geometry) to side b, and
``points_b - points_a = distance * normals``. The distance Jacobian row of a pair is
``n^T (J_b(p_b) - J_a(p_a))`` with ``J(p)`` the (3, n) Jacobian of the witness point fixed on its link
(zero for an obstacle), so ``d_dot = row @ q_dot``.

>>> import numpy as np, diffik as dk
>>> robot = dk.robots.panda()
>>> cm = dk.collision.CollisionModel.builtin(robot)
>>> cm.add_obstacle("ball", dk.collision.Sphere(0.1), np.eye(4))
>>> d = cm.distances(robot.neutral())
>>> d.distance.shape == (len(cm.pairs),), cm.distance_jacobian(robot.neutral()).shape[1]
(True, 7)
"""

from __future__ import annotations

from ._diffik import Box, Capsule, CollisionModel, ConvexHull, Distances, HalfSpace, Shape, Sphere

__all__ = [
    "Box",
    "Capsule",
    "CollisionModel",
    "ConvexHull",
    "Distances",
    "HalfSpace",
    "Shape",
    "Sphere",
]
