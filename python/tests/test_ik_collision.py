"""Collision-free IK and solve objectives from Python: options, statuses, alternatives, errors.

The core's tests check every success against parry's distances (crates/diffik/tests/collision/ik.rs) and
every objective against the first solution (crates/diffik/tests/ik_objectives.rs); these check the same
properties through the binding, with the collision model's own query and numpy."""

from __future__ import annotations

import importlib.util
import pathlib

import numpy as np
import pytest
from conftest import CASES, SEED

import diffik as dk
from diffik.ik import STATUSES

MIN_DISTANCE = 0.01


def _ball(cm, name, centre, radius):
    pose = np.eye(4)
    pose[:3, 3] = centre
    cm.add_obstacle(name, dk.collision.Sphere(radius), pose)


def _load_scene():
    """The scenes of examples/09_collision_free_ik.py: a collision-free configuration's flange pose and three
    balls 12-25 cm from it, none within 3 cm of the arm there."""
    path = pathlib.Path(__file__).resolve().parents[2] / "examples" / "09_collision_free_ik.py"
    spec = importlib.util.spec_from_file_location("example_09", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.scene


_scene = _load_scene()


def test_every_success_keeps_min_distance_and_plain_ik_would_not():
    robot = dk.robots.panda()
    rng = np.random.default_rng(SEED)
    n = min(CASES, 60)
    solved = plain_collides = 0
    for i in range(n):
        target, cm = _scene(robot, rng)
        res = dk.ik(robot, target, collision=cm, min_distance=MIN_DISTANCE, seed=i)
        assert np.all(np.isfinite(res.q)) and robot.within_limits(res.q)
        if res.success:
            solved += 1
            assert cm.min_distance(res.q) >= MIN_DISTANCE - 1e-9
            assert np.abs(robot.fk(res.q) - target).max() < 1e-5
        plain = dk.ik(robot, target, seed=i)
        plain_collides += bool(plain.success and cm.min_distance(plain.q) < MIN_DISTANCE)
    assert solved >= 0.99 * n, f"{solved} of {n}"
    assert plain_collides > 0 or n < 20


def test_solver_with_a_collision_model_matches_ik():
    robot = dk.robots.panda()
    target, cm = _scene(robot, np.random.default_rng(SEED + 1))
    solver = dk.IkSolver(robot, collision=cm, min_distance=MIN_DISTANCE)
    a = solver.solve(target)
    b = dk.ik(robot, target, collision=cm, min_distance=MIN_DISTANCE)
    assert a.success and b.success
    np.testing.assert_array_equal(a.q, b.q)
    opts = dk.IkOptions(collision=cm, min_distance=0.02)
    assert opts.collision is cm and opts.min_distance == 0.02
    assert "collision=" in repr(opts) and "min_distance=0.02" in repr(opts)


def test_a_target_inside_an_obstacle_reports_collision():
    robot = dk.robots.panda()
    q = np.array([0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.6])
    target = robot.fk(q)
    cm = dk.collision.CollisionModel.builtin(robot)
    _ball(cm, "around", target[:3, 3], 0.15)
    res = dk.ik(robot, target, collision=cm, min_distance=MIN_DISTANCE, max_restarts=5)
    assert not res.success and res.status == "collision"
    assert res.status in STATUSES
    assert np.all(np.isfinite(res.q))


def test_bad_collision_options_say_how_to_fix():
    robot = dk.robots.panda()
    cm = dk.collision.CollisionModel.builtin(robot)
    with pytest.raises(dk.InvalidParameterError, match="CollisionModel"):
        dk.IkOptions(collision="panda")
    for bad in (-1.0, -1e-300, float("nan"), float("inf"), "1 cm"):
        with pytest.raises(dk.InvalidParameterError, match="min_distance"):
            dk.IkOptions(collision=cm, min_distance=bad)
    # Extreme but valid distances end in bounded time with a status, never NaN.
    target = robot.fk(robot.neutral())
    far = dk.ik(robot, target, collision=cm, min_distance=1e308)
    assert far.status == "collision" and np.all(np.isfinite(far.q))
    assert dk.ik(robot, target, collision=cm, min_distance=5e-324).success
    ur5 = dk.robots.ur5()
    with pytest.raises(dk.InvalidParameterError, match="pass the model it was made from"):
        dk.ik(ur5, ur5.fk(np.zeros(6)), collision=cm)
    with pytest.raises(dk.UnknownNameError, match="limit_margin"):
        dk.IkOptions(objective="best")


def _manipulability(robot, q):
    return float(np.prod(np.linalg.svd(robot.jacobian(q), compute_uv=False)))


def _margin(robot, q):
    lo, hi = robot.lower, robot.upper
    return float(np.min(np.minimum(q - lo, hi - q) / (hi - lo)))


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_objectives_are_no_worse_than_the_first_solution(name):
    robot = dk.robots.load(name)
    rng = np.random.default_rng(SEED)
    opts = dk.IkOptions(max_restarts=12)
    for _ in range(min(CASES, 30)):
        target = robot.fk(rng.uniform(robot.lower, robot.upper))
        q0 = rng.uniform(robot.lower, robot.upper)
        first = dk.ik(robot, target, q0, opts)
        if not first.success:
            continue
        assert first.alternatives.shape == (0, robot.nq)
        near = dk.ik(robot, target, q0, opts, objective="nearest")
        assert np.linalg.norm(near.q - q0) <= np.linalg.norm(first.q - q0) + 1e-12
        manip = dk.ik(robot, target, q0, opts, objective="manipulability")
        assert _manipulability(robot, manip.q) >= _manipulability(robot, first.q) * (1 - 1e-9)
        margin = dk.ik(robot, target, q0, opts, objective="limit_margin")
        assert _margin(robot, margin.q) >= _margin(robot, first.q) - 1e-12
        for res in (near, manip, margin):
            assert res.success and res.alternatives.ndim == 2 and res.alternatives.shape[1] == robot.nq
            for alt in res.alternatives:
                assert np.abs(robot.fk(alt) - target).max() < 1e-5
        d = np.linalg.norm(near.alternatives - q0, axis=1)
        assert np.all(d >= np.linalg.norm(near.q - q0) - 1e-12) and np.all(np.diff(d) >= -1e-12)
