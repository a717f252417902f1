"""The diffik command: help, version, robots, fk, and one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import diffik as dk
from diffik.cli import main


def run(*args):
    return subprocess.run([sys.executable, "-m", "diffik", *args], capture_output=True, text=True)


def test_help_and_version():
    r = run("--help")
    assert r.returncode == 0 and "robots" in r.stdout and "fk" in r.stdout
    r = run("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"diffik {dk.__version__}"


def test_robots_lists_every_builtin_with_joint_count(capsys):
    assert main(["robots", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {r["name"]: r["nq"] for r in rows} == {n: dk.robots.load(n).nq for n in dk.robots.names()}
    assert main(["robots"]) == 0
    assert "puma560" in capsys.readouterr().out


def test_fk_json_matches_api(capsys):
    q = [0.1, -0.7, 0.2, -2.0, 0.1, 1.5, 0.7]
    assert main(["fk", "panda", *map(str, q), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    T = dk.robots.panda().fk(q)
    np.testing.assert_allclose(out["matrix"], T, atol=1e-15)
    np.testing.assert_allclose(out["position"], T[:3, 3], atol=1e-15)
    assert out["frame"] == "panda_link8"


def test_fk_degrees_and_frame(capsys):
    assert main(["fk", "planar2", "90", "0", "--degrees", "--json", "--frame", "link1"]) == 0
    out = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(out["position"], [0, 1, 0], atol=1e-15)


@pytest.mark.parametrize(
    "args,message",
    [
        (["fk", "panda", "1", "2"], "q takes 7 values, one per joint; got 2"),
        (["fk", "nope"], "unknown robot 'nope'; valid names: planar2"),
        (["fk", "panda", "--frame", "hand"], "unknown frame 'hand'"),
    ],
)
def test_errors_are_one_line_and_nonzero(args, message):
    r = run(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and lines[0].startswith("diffik: error:")


def test_fk_without_a_robot_names_only_what_is_required():
    r = run("fk")
    assert r.returncode == 2
    assert "required: robot" in r.stderr and "robot, q" not in r.stderr


def test_fk_degrees_reads_and_prints_degrees(capsys):
    deg = [0, -45, 0, -135, 0, 90, 45]
    assert main(["fk", "panda", *map(str, deg), "--degrees", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["degrees"] is True
    np.testing.assert_allclose(out["q"], deg, atol=1e-12)
    np.testing.assert_allclose(out["matrix"], dk.robots.panda().fk(np.deg2rad(deg)), atol=1e-15)
    assert main(["fk", "panda", *map(str, deg), "--degrees"]) == 0
    assert "q (deg) = [   0.,  -45.," in capsys.readouterr().out


def test_fk_prints_no_negative_zeros(capsys):
    assert main(["fk", "panda"]) == 0
    text = capsys.readouterr().out
    assert "-0.000000" not in text and "-0. " not in text and "-0.," not in text, text
    assert main(["fk", "panda", "--json"]) == 0
    values = json.loads(capsys.readouterr().out)["matrix"]
    assert not any(np.signbit(v) and v == 0 for row in values for v in row)
