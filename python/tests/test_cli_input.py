"""The command as a newcomer meets it: every subcommand takes a built-in name or a URDF path, the library's
messages in the command's words, numbers named by their flag, warnings on stderr, the IK answer nearest
the neutral pose, its own time, and units as asked."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys

import numpy as np
import pytest

import diffik as dk
from diffik import _cli_input, demo
from diffik.cli import build_parser, main
from diffik.ik import target_pose

TWO_ARMS = """
<robot name="two_arms">
  <link name="torso"/><link name="l1"/><link name="l2"/><link name="r1"/><link name="r2"/>
  <joint name="lj1" type="revolute"><parent link="torso"/><child link="l1"/>
    <origin xyz="0 0.2 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="lj2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="rj1" type="revolute"><parent link="torso"/><child link="r1"/>
    <origin xyz="0 -0.2 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="rj2" type="revolute"><parent link="r1"/><child link="r2"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
</robot>
"""


def run(*args):
    return subprocess.run([sys.executable, "-m", "diffik", *args], capture_output=True, text=True, timeout=300)


@pytest.fixture
def urdf(tmp_path):
    path = tmp_path / "two_arms.urdf"
    path.write_text(TWO_ARMS)
    return str(path)


def test_fk_and_ik_take_a_urdf_with_its_tip(urdf, capsys):
    assert main(["fk", urdf, "0.3", "0.4", "--tip", "r2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    model = dk.Model.from_urdf(urdf, tip="r2")
    np.testing.assert_allclose(out["matrix"], model.fk([0.3, 0.4]), atol=1e-15)
    assert out["robot"] == "two_arms.urdf" and out["frame"] == "r2"
    goal = model.fk([0.5, -0.2])[:3, 3]
    assert main(["ik", urdf, "--tip", "r2", "--xyz", *map(str, goal), "--json"]) == 0
    found = json.loads(capsys.readouterr().out)
    assert found["success"] and np.linalg.norm(model.fk(found["q"])[:3, 3] - goal) < 1e-6


def test_fk_takes_a_whole_tree_on_a_floating_base(urdf, capsys):
    # q: the base's x y z and quaternion (x, y, z, w), then the four joints in the model's order
    q = [0.1, -0.2, 0.3, 0.0, 0.0, np.sin(0.3), np.cos(0.3), 0.3, 0.4, -0.5, 0.6]
    assert main(["fk", urdf, *map(str, q), "--floating-base", "free", "--frame", "r2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    model = dk.Model.from_urdf(urdf, floating_base="free")
    np.testing.assert_allclose(out["matrix"], model.fk(q, frame="r2"), atol=1e-15)
    assert out["base"] == "universe"
    # a wrong count says what q holds; --tip with the whole tree, or a built-in on a floating base, say why not
    r = run("fk", urdf, "0.1", "0.2", "--floating-base", "planar", "--frame", "r2")
    assert r.returncode == 2 and "q takes 7 values: the base's 3 (x y yaw), then 4 for the joints; got 2" in r.stderr
    r = run("fk", urdf, "--floating-base", "free", "--tip", "r2")
    assert r.returncode == 2 and "give one of them" in r.stderr
    r = run("fk", "panda", "--floating-base", "free")
    assert r.returncode == 2 and "fixed arm" in r.stderr
    # the base's quaternion entries have no unit; --degrees converts only angles
    r = run("fk", urdf, *map(str, q[:7]), "100", "0", "0", "0", "--floating-base", "free", "--frame", "r2", "--degrees")
    assert r.returncode == 0 and "joint 2 'lj1' is 100 deg, outside its limits [-114.592, 114.592]" not in r.stderr
    r = run("fk", urdf, *map(str, q[:7]), "130", "0", "0", "0", "--floating-base", "free", "--frame", "r2", "--degrees")
    assert "joint 2 'lj1' is 130 deg, outside its limits [-114.592, 114.592]" in r.stderr


def test_every_robot_subcommand_takes_base_and_tip():
    parser = build_parser()
    for command in ("fk", "ik", "reach", "sim", "view"):
        sub = parser._subparsers._group_actions[0].choices[command]  # type: ignore[union-attr]
        flags = {s for a in sub._actions for s in a.option_strings}
        assert {"--base", "--tip"} <= flags, command
        assert "URDF" in next(a.help for a in sub._actions if a.dest == "robot"), command


def test_reach_takes_a_urdf(urdf, tmp_path):
    out = tmp_path / "map.npz"
    r = run("reach", urdf, "--tip", "l2", "--position", "--resolution", "0.2", "--no-progress", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 0 and "two_arms.urdf:" in r.stdout


def test_library_messages_speak_the_commands_flags(urdf):
    # a tree with two arms: the command asks for the frame or the chain in its own flags
    r = run("fk", urdf)
    assert r.returncode == 2
    assert "--frame" in r.stderr and "--tip" in r.stderr and "l2, r2" in r.stderr, r.stderr
    assert "tip=" not in r.stderr and "frame=" not in r.stderr
    assert _cli_input.cli_words("several root links (a, b); pass base= to choose one").endswith(
        "pass --base to choose one"
    )
    assert _cli_input.cli_words("got tip='x'") == "got tip='x'"  # a value after = is left as it is


def test_a_missing_urdf_and_an_unknown_name_say_what_is_valid():
    r = run("fk", "./robot.urdf")
    assert r.returncode == 2 and "no URDF file './robot.urdf'" in r.stderr
    r = run("ik", "robotx", "--xyz", "0", "0", "1")
    assert r.returncode == 2 and "unknown robot 'robotx'" in r.stderr and "URDF" in r.stderr
    r = run("fk", "panda", "--tip", "panda_hand")
    assert r.returncode == 2 and "--frame" in r.stderr


@pytest.mark.parametrize(
    "args, message",
    [
        (["ik", "panda", "--xyz", "0.5", "0", "inf"], "--xyz value 3 is inf"),
        (["ik", "panda", "--xyz", "0.5", "0", "0.4", "--rpy", "0", "nan", "0"], "--rpy value 2 is nan"),
        (["fk", "planar2", "0", "inf"], "q value 2 is inf"),
    ],
)
def test_non_finite_numbers_are_named_by_flag_and_position(args, message):
    r = run(*args)
    assert r.returncode == 2 and message in r.stderr and "index" not in r.stderr


def test_joint_beyond_its_limit_is_warned_with_its_number_and_name():
    r = run("fk", "panda", "0", "-0.785", "0", "-2.356", "0", "1.571", "5")
    assert r.returncode == 0 and "position (m):" in r.stdout
    warnings = [line for line in r.stderr.splitlines() if line.startswith("diffik: warning:")]
    assert len(warnings) == 1 and "joint 7 'panda_joint7' is 5 rad" in warnings[0] and "2.8973" in warnings[0]
    r = run("fk", "panda", "0", "-45", "0", "-135", "0", "90", "200", "--degrees")
    assert "joint 7 'panda_joint7' is 200 deg" in r.stderr


def test_a_non_unit_quaternion_is_warned_and_normalised(capsys):
    r = run("ik", "panda", "--xyz", "0.5", "0", "0.4", "--quat", "1", "1", "0", "0", "--json")
    assert (
        r.returncode == 0 and "--quat has length 1.41421, not 1: normalised to (0.707107, 0.707107, 0, 0)" in r.stderr
    )
    r = run("ik", "panda", "--xyz", "0.5", "0", "0.4", "--quat", "1", "0", "0", "0", "--json")
    assert "warning" not in r.stderr


def test_ik_default_is_the_answer_nearest_the_neutral_pose(capsys):
    robot = dk.robots.panda()
    args = ["ik", "panda", "--xyz", "0.5", "0", "0.4", "--rpy", "3.14159", "0", "0", "--json"]
    assert main(args) == 0
    default = json.loads(capsys.readouterr().out)
    assert main([*args, "--objective", "first"]) == 0
    first = json.loads(capsys.readouterr().out)
    target = target_pose([0.5, 0.0, 0.4], rpy=[3.14159, 0.0, 0.0])
    nearest = dk.ik(robot, target, objective="nearest")
    np.testing.assert_allclose(default["q"], nearest.q, atol=1e-9)
    q_n = robot.neutral()
    assert np.linalg.norm(np.array(default["q"]) - q_n) < np.linalg.norm(np.array(first["q"]) - q_n)


def test_ik_reports_the_solves_own_time_and_the_set_up_apart(capsys):
    assert main(["ik", "panda", "--xyz", "0.5", "0", "0.4", "--objective", "first", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["elapsed"] > 0 and out["setup"] > 0
    assert main(["ik", "panda", "--xyz", "0.5", "0", "0.4"]) == 0
    assert "(first-use set-up apart:" in capsys.readouterr().out


def test_degrees_print_degrees(capsys):
    assert main(["fk", "planar2", "90", "0", "--degrees"]) == 0
    out = capsys.readouterr().out
    assert "rpy (deg):      roll=0.000000  pitch=0.000000  yaw=90.000000" in out and "(rad)" not in out
    assert main(["ik", "panda", "--xyz", "0.5", "0", "0.4", "--rpy", "180", "0", "0", "--degrees"]) == 0
    out = capsys.readouterr().out
    assert "reached (deg):  roll=180.000000" in out and "(rad)" not in out


def test_demo_robot_choices_are_the_demos_and_the_help_says_why():
    r = run("demo", "--help")
    assert "{" + ",".join(demo.ROBOTS) + "}" in r.stdout.replace("\n", "")
    assert "placed for its geometry" in " ".join(r.stdout.split())


@pytest.mark.skipif(
    importlib.util.find_spec("mujoco") is None, reason='MuJoCo is not installed (pip install "diffik[sim]")'
)
@pytest.mark.parametrize("name", ["planar2", "planar3"])
def test_sim_reports_sigma_min_of_the_rows_it_controls(name, tmp_path):
    r = run("sim", name, "--duration", "0.5", "--no-video", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    line = next(x for x in r.stdout.splitlines() if "smallest sigma" in x)
    assert "smallest sigma (vx, vy):" in line
    sigma = float(line.split(":")[-1])
    q0 = np.array({"planar2": [0.3, 1.2], "planar3": [0.3, 0.8, 0.8]}[name])
    at_start = dk.analyze(dk.robots.load(name), q0, task=[True, True, False, False, False, False]).singular_values
    assert 0 < sigma <= min(at_start) * (1 + 1e-9)
