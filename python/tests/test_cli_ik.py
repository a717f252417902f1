"""The `diffik ik` command: text and JSON output, orientation forms, exit statuses, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import diffik as dk
from diffik.cli import main
from diffik.ik import rotation_angle, rpy_matrix


def run(*args):
    return subprocess.run([sys.executable, "-m", "diffik", *args], capture_output=True, text=True)


def _json(capsys, argv, expected_rc=0):
    assert main(argv) == expected_rc
    return json.loads(capsys.readouterr().out)


def test_help_lists_ik():
    r = run("--help")
    assert r.returncode == 0 and " ik " in r.stdout
    r = run("ik", "--help")
    assert r.returncode == 0 and "--xyz" in r.stdout and "--quat" in r.stdout


def test_ik_rpy_json_reaches_the_pose(capsys):
    robot = dk.robots.panda()
    argv = ["ik", "panda", "--xyz", "0.4", "0.2", "0.5", "--rpy", "3.0", "0.1", "-0.2", "--json"]
    out = _json(capsys, argv)
    assert out["success"] is True and out["status"] == "converged" and out["task"] == "full"
    assert out["frame"] == "panda_link8" and out["base"] == robot.base
    q = np.array(out["q"])
    assert robot.within_limits(q)
    T = robot.fk(q)
    np.testing.assert_allclose(T[:3, 3], [0.4, 0.2, 0.5], atol=1e-6)
    assert rotation_angle(T[:3, :3], rpy_matrix(3.0, 0.1, -0.2)) < 1e-6
    np.testing.assert_allclose(out["reached"]["matrix"], T, atol=1e-12)
    assert out["position_error"] <= 1e-6 and out["rotation_error"] <= 1e-6
    assert out["iterations"] >= 1 and out["elapsed"] > 0


def test_ik_quaternion_matches_rpy(capsys):
    # Rotation of pi about x: quaternion (1, 0, 0, 0) equals rpy (pi, 0, 0).
    a = _json(capsys, ["ik", "ur5", "--xyz", "0.3", "0.2", "0.3", "--quat", "1", "0", "0", "0", "--json"])
    robot = dk.robots.ur5()
    T = robot.fk(a["q"])
    assert a["success"] and rotation_angle(T[:3, :3], rpy_matrix(np.pi, 0, 0)) < 1e-6


def test_ik_position_only_without_orientation(capsys):
    out = _json(capsys, ["ik", "planar2", "--xyz", "1.2", "0.5", "0", "--json"])
    assert out["task"] == "position" and out["success"]
    T = dk.robots.planar2().fk(out["q"])
    np.testing.assert_allclose(T[:3, 3], [1.2, 0.5, 0.0], atol=1e-6)


def test_ik_q0_and_degrees(capsys):
    robot = dk.robots.planar2()
    # Start near the elbow-down branch (in degrees); the solver stays on it.
    out = _json(capsys, ["ik", "planar2", "--xyz", "1.2", "0.5", "0", "--q0", "60", "-80", "--degrees", "--json"])
    assert out["degrees"] is True and out["success"]
    q = np.deg2rad(out["q"])
    assert q[1] < 0
    np.testing.assert_allclose(robot.fk(q)[:3, 3], [1.2, 0.5, 0.0], atol=1e-6)


def test_ik_text_output(capsys):
    assert main(["ik", "panda", "--xyz", "0.4", "0.2", "0.5", "--rpy", "3.14159", "0", "0"]) == 0
    text = capsys.readouterr().out
    assert "panda: IK of 'panda_link8' in 'panda_link0', task full: converged" in text
    assert "position error:" in text and "rotation error:" in text and "iterations:" in text


def test_ik_unreachable_exits_1_with_best_q(capsys):
    out = _json(capsys, ["ik", "panda", "--xyz", "3", "0", "0.5", "--max-time", "0.002", "--json"], expected_rc=1)
    assert out["success"] is False and out["status"] != "converged"
    assert np.all(np.isfinite(out["q"])) and out["position_error"] > 1.0
    r = run("ik", "panda", "--xyz", "3", "0", "0.5", "--max-time", "0.002")
    assert r.returncode == 1
    assert r.stderr.strip().splitlines() == [r.stderr.strip()]
    assert "not converged" in r.stderr


@pytest.mark.parametrize(
    "args, message",
    [
        (["ik", "nope", "--xyz", "0", "0", "0"], "unknown robot 'nope'; valid names: planar2"),
        (["ik", "panda", "--xyz", "0.4", "0", "0.5", "--q0", "1", "2"], "expected 7 joint values in q0, got 2"),
        (["ik", "panda", "--xyz", "nan", "0", "0.5"], "--xyz value 1 is nan: give finite numbers"),
        (["ik", "panda", "--xyz", "0.4", "0", "0.5", "--quat", "0", "0", "0", "0"], "invalid quaternion"),
        (["ik", "panda", "--xyz", "0.4", "0", "0.5", "--method", "bfgs"], "unknown IK method 'bfgs'"),
        (["ik", "panda", "--xyz", "0.4", "0", "0.5", "--frame", "hand"], "unknown frame 'hand'"),
        (["ik", "panda", "--xyz", "0.4", "0", "0.5", "--max-time", "-1"], "invalid max_time: got -1"),
        (
            ["ik", "panda", "--xyz", "0.4", "0", "0.5", "--q0", "0", "0", "0", "1.5", "0", "0", "0"],
            "outside its limits",
        ),
    ],
)
def test_ik_errors_one_line(args, message):
    r = run(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("diffik: error: ") and message in lines[0]
    assert r.stdout == ""


def test_ik_argument_errors():
    r = run("ik", "panda")  # --xyz is required
    assert r.returncode == 2 and "--xyz" in r.stderr
    r = run("ik", "panda", "--xyz", "0", "0", "0", "--rpy", "0", "0", "0", "--quat", "0", "0", "0", "1")
    assert r.returncode == 2 and "not allowed with" in r.stderr


def test_out_of_reach_target_is_named_with_the_distances():
    r = subprocess.run(
        [sys.executable, "-m", "diffik", "ik", "panda", "--xyz", "2", "0", "0.5", "--max-time", "0.05"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 1
    centre, radius = dk.robots.panda().reach()
    distance = float(np.linalg.norm(np.array([2.0, 0.0, 0.5]) - centre))
    assert f"out of reach: {distance:.3f} m from the first joint" in r.stderr
    assert f"at most {radius:.3f} m" in r.stderr
    assert "Traceback" not in r.stderr


def test_ik_objective_and_self_collision(capsys):
    robot = dk.robots.panda()
    base = ["ik", "panda", "--xyz", "0.4", "0.1", "0.5", "--rpy", "3.14", "0", "0", "--json"]
    first = _json(capsys, base)
    best = _json(capsys, [*base, "--objective", "manipulability", "--avoid-self-collision", "--min-distance", "0.01"])
    assert first["success"] and best["success"]

    def manipulability(q):
        return float(np.prod(np.linalg.svd(robot.jacobian(np.array(q)), compute_uv=False)))

    assert manipulability(best["q"]) >= manipulability(first["q"]) * (1 - 1e-9)
    cm = dk.collision.CollisionModel.builtin(robot)
    assert cm.min_distance(np.array(best["q"])) >= 0.01 - 1e-9
    r = run("ik", "planar2", "--xyz", "1", "0.5", "0", "--avoid-self-collision")
    assert r.returncode != 0 and "built-in capsules" in r.stderr and "panda" in r.stderr
    r = run("ik", "panda", "--xyz", "0.4", "0.1", "0.5", "--objective", "best")
    assert r.returncode != 0 and "limit_margin" in r.stderr
