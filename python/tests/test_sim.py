"""dk.sim: diffik models built for MuJoCo and controllers run against its physics (no mocks: MuJoCo's own
forward kinematics, dynamics and contacts)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import CASES, SEED

import diffik as dk

mujoco = pytest.importorskip("mujoco", reason='MuJoCo is not installed (pip install "diffik[sim]")')

Q_READY = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
# The RMS tracking error (m) of the default QP on the Panda circle below, simulated at 1 kHz with velocity
# actuators: measured 0.77 mm (the kinematic loop of dk.control.track alone: 0.67 mm at the same rate).
CIRCLE_RMS = 1.0e-3


@pytest.fixture(scope="module")
def panda():
    return dk.robots.panda()


def circle(robot, duration=4.0):
    start = robot.fk(Q_READY)
    return dk.Trajectory.circle(start, start[:3, 3] + [0.0, 0.1, 0.0], [1.0, 0.0, 0.0], duration=duration)


def test_importing_diffik_does_not_import_mujoco():
    code = "import sys, diffik; assert 'mujoco' not in sys.modules and 'viser' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("name", dk.robots.names())
def test_mujoco_forward_kinematics_equals_diffiks(name):
    robot = dk.robots.load(name)
    sim = dk.sim.mujoco_model(robot)
    assert sim.model.nq == robot.nq and sim.model.nu == robot.nq
    Q = robot.random_configurations(CASES, seed=SEED)
    assert sim.fk_error(Q) < 1e-9
    lower, upper = sim.model.jnt_range.T
    bounded = np.isfinite(robot.lower)
    np.testing.assert_array_equal(lower[bounded], robot.lower[bounded])
    np.testing.assert_array_equal(upper[bounded], robot.upper[bounded])
    assert np.all(sim.model.body_subtreemass[sim.model.jnt_bodyid] > 0)  # every moving body has mass


def test_urdf_inertias_and_mesh_hulls():
    """The Panda of example-robot-data: inertias from its URDF, its STL collision meshes as hull geoms;
    MuJoCo's FK agrees, and its masses are the URDF's."""
    from conftest import reference_urdf

    path, base, tip, _ = reference_urdf("panda")
    robot = dk.Model.from_urdf(str(path), base=base, tip=tip)
    cm = dk.collision.CollisionModel(robot, urdf=path, package_dirs=[path.parents[4]])
    sim = dk.sim.mujoco_model(robot, cm, urdf=path)
    assert sim.fk_error(robot.random_configurations(CASES, seed=SEED)) < 1e-9
    inertials = dk.sim.urdf_inertials(path, base, tip)
    for frame in robot.frame_names:
        if frame in inertials:
            assert sim.model.body_mass[sim.frame_bodies[frame]] == pytest.approx(inertials[frame][0], rel=1e-12)
    assert int(np.count_nonzero(sim.model.geom_type == mujoco.mjtGeom.mjGEOM_MESH)) == len(cm.geometry_names)


def test_panda_circle_tracks_in_physics_within_limits(panda):
    res = dk.sim.run(panda, circle(panda), dk.control.QP(panda), rate=1000, q0=Q_READY)
    s = res.summary()
    assert len(res) == 4001 and res.q.shape == (4001, 7) and res.pose.shape == (4001, 4, 4)
    assert s["rms_position_error"] < CIRCLE_RMS, s
    assert s["contact_steps"] == 0 and s["self_contact_steps"] == 0 and s["failed_steps"] == 0
    # The simulated states, not the commands, stay within the joint limits, and MuJoCo never had to push back.
    assert np.all(res.q >= panda.lower) and np.all(res.q <= panda.upper)
    assert s["max_limit_force"] == 0.0
    # The arm really moved round the circle: the tip's path spans the circle's 0.2 m diameter.
    assert np.ptp(res.pose[:, 1, 3]) > 0.19 and np.ptp(res.pose[:, 2, 3]) > 0.19


def test_position_actuators_track_too(panda):
    res = dk.sim.run(panda, circle(panda, 2.0), dk.control.CLIK(panda), rate=500, q0=Q_READY, actuator="position")
    assert res.summary()["rms_position_error"] < 2 * CIRCLE_RMS
    assert res.sim is not None and res.sim.model.nu == 14


def test_mpc_at_its_horizon_step_previews_the_circle(panda):
    """The MPC stepped at its horizon's dt (100 Hz, ten MuJoCo steps per call) with the circle as its reference:
    measured 0.20 mm RMS, below the 1 kHz QP's, since it sees the path coming."""
    mpc = dk.control.MPC(panda, horizon=20, dt=0.01)
    mpc.set_reference(circle(panda))
    res = dk.sim.run(panda, circle(panda), mpc, rate=100, q0=Q_READY)
    assert len(res) == 401 and res.summary()["failed_steps"] == 0
    assert res.summary()["rms_position_error"] < 0.5e-3


def twist_to_the_limit(robot):
    """A 2 s line that turns the tool 2.5 rad about its axis: joint 7 (at 0.8 rad) must pass its 2.90 rad limit."""
    start = robot.fk(Q_READY)
    a = 2.5
    end = start.copy()
    end[:3, :3] = start[:3, :3] @ np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    return dk.Trajectory.line(start, end, duration=2.0)


def test_qp_position_limit_holds_the_simulated_joint(panda):
    """The QP's position limit holds joint 7 at its limit in the physics (to the 1e-4 rad MuJoCo's soft limit and
    the joints' coupling leave: measured 4.6e-5 rad), where CLIK, with no position limit, drives it 31 mrad
    past until MuJoCo's limit constraint stops it."""
    line = twist_to_the_limit(panda)
    limits = [dk.control.PositionLimit(gain=0.05), dk.control.VelocityLimit()]
    qp = dk.sim.run(panda, line, dk.control.QP(panda, limits=limits), duration=2.5, q0=Q_READY)
    clik = dk.sim.run(panda, line, dk.control.CLIK(panda), duration=2.5, q0=Q_READY)
    upper = panda.upper[6]
    assert qp.q[:, 6].max() > upper - 1e-3  # it did reach the limit
    assert qp.q[:, 6].max() < upper + 1e-4
    assert np.all(qp.q >= panda.lower - 1e-4) and np.all(qp.q <= panda.upper + 1e-4)
    assert clik.q[:, 6].max() > upper + 1e-2
    assert clik.summary()["max_limit_force"] > 0.0


def ball_on_the_path(robot):
    """A 4 cm ball at the circle's far point (2 s in), where the hand passes."""
    pose = np.eye(4)
    pose[:3, 3] = circle(robot).sample(2.0)[0][:3, 3]
    return ("ball", dk.collision.Sphere(0.04), pose)


def test_collision_limit_keeps_the_arm_off_a_ball_in_physics(panda):
    """The QP with a collision limit goes round the ball (MuJoCo reports no contact with it at any physics
    step); the same QP without the limit runs into it (MuJoCo's contacts and forces)."""
    ball = ball_on_the_path(panda)
    cm = dk.collision.CollisionModel.builtin(panda)
    cm.add_obstacle(*ball)
    limits = [dk.control.PositionLimit(), dk.control.VelocityLimit(), dk.control.CollisionLimit(cm, 0.1, 0.02, 0.5)]
    safe = dk.sim.run(panda, circle(panda), dk.control.QP(panda, limits=limits), q0=Q_READY, obstacles=[ball])
    blind = dk.sim.run(panda, circle(panda), dk.control.QP(panda), q0=Q_READY, obstacles=[ball])
    assert safe.summary()["contact_steps"] == 0 and safe.contact_force.max() == 0.0
    assert blind.summary()["contact_steps"] > 100
    assert blind.contact_force.max() > 1.0 and blind.penetration.max() > 0.0
    # diffik's own distances at the simulated states agree: clear of the ball by about the safety distance.
    pairs = [i for i, (_, b) in enumerate(cm.pairs) if b == "ball"]
    clearance = min(cm.distances(q).distance[pairs].min() for q in safe.q[::20])
    assert 0.015 < clearance
    assert min(cm.distances(q).distance[pairs].min() for q in blind.q[::20]) < 0.0


def test_bad_input_says_how_to_fix_it(panda):
    ctl = dk.control.QP(panda)
    with pytest.raises(dk.InvalidParameterError, match="velocity, position"):
        dk.sim.mujoco_model(panda, actuator="torque")
    with pytest.raises(dk.InvalidParameterError, match="at most"):
        dk.sim.run(panda, circle(panda), ctl, duration=1e9, q0=Q_READY)
    with (
        pytest.warns(DeprecationWarning, match="order of dk.control.track"),
        pytest.raises(dk.InvalidParameterError, match="at most"),
    ):
        dk.sim.run(panda, ctl, circle(panda), duration=1e9, q0=Q_READY)  # the old order: taken, with a warning
    with pytest.raises(dk.InvalidParameterError, match="whole number"):
        dk.sim.run(panda, circle(panda), ctl, rate=300, q0=Q_READY)
    with pytest.raises(dk.InvalidParameterError, match="another robot"):
        dk.sim.run(dk.robots.ur5(), circle(panda), ctl, q0=np.zeros(6))
    with pytest.raises(dk.InvalidParameterError, match="7 finite joint values"):
        dk.sim.run(panda, circle(panda), ctl, q0=[0.0, np.nan])
    with pytest.raises(dk.InvalidParameterError, match="outside the joint limits at panda_joint4"):
        dk.sim.run(panda, circle(panda), ctl, q0=np.zeros(7))
    with pytest.raises(dk.InvalidParameterError, match="tuple"):
        dk.sim.run(panda, circle(panda), ctl, q0=Q_READY, obstacles=["ball"])
    with pytest.raises(dk.InvalidParameterError, match="shape must be"):
        dk.sim.run(panda, circle(panda), ctl, q0=Q_READY, obstacles=[("ball", 0.1, np.eye(4))])
    with pytest.raises(dk.InvalidParameterError, match="another robot"):
        dk.sim.mujoco_model(panda, dk.collision.CollisionModel.builtin(dk.robots.ur5()))
    with pytest.raises(dk.InvalidParameterError, match="CollisionModel"):
        dk.sim.mujoco_model(panda, collision=42)
    screw = dk.from_screws(np.eye(4), [[0, 0, 1, 0, 0, 0.1]])
    assert screw.joint_kinds == ["helical"]
    with pytest.raises(dk.InvalidParameterError, match="helical"):
        dk.sim.mujoco_model(screw)


def test_the_sim_command_reports_and_writes_a_plot_and_a_video(tmp_path):
    """``diffik sim panda`` as a user runs it: the figures on stdout, sim.png, and sim.gif from MuJoCo's offscreen
    renderer (EGL, headless) showing the orange arm."""
    from PIL import Image

    out = subprocess.run(
        [sys.executable, "-m", "diffik", "sim", "panda", "--duration", "1", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    assert "position error (m):  RMS" in out.stdout and "joint limits held" in out.stdout
    rms = float(out.stdout.split("RMS")[1].split()[0])
    assert 0 < rms < 6e-3  # once round in 1 s (0.63 m/s at the tip): measured 4.0 mm
    assert (tmp_path / "sim.png").stat().st_size > 10_000
    assert "video: " in out.stdout and "not written" not in out.stdout, out.stdout
    from diffik.sim import _media

    gif = Image.open(tmp_path / "sim.gif")
    every = round(1000 / _media.FPS)  # one frame per 1000 / FPS simulated states of 1 ms
    assert gif.n_frames == len(range(0, 1001, every))
    frame = np.asarray(gif.convert("RGB"), dtype=float)
    orange = (
        (frame[..., 0] > 120) & (frame[..., 1] > 40) & (frame[..., 1] < 0.75 * frame[..., 0]) & (frame[..., 2] < 80)
    )
    assert 0.01 < orange.mean() < 0.5  # the arm fills part of the picture
    assert frame.std() > 20  # not blank
    blue = (frame[..., 2] > 180) & (frame[..., 0] < 90) & (frame[..., 1] < 150)
    assert blue.sum() > 50  # the desired path is drawn


@pytest.mark.parametrize("name", [n for n in dk.robots.names() if n != "spherical_wrist"])
def test_every_arm_tracks_the_command_circle(name, tmp_path, capsys):
    """``diffik sim`` on every built-in arm (the wrist alone has no position to move): its ready pose, its circle,
    the QP (position only for arms of fewer than six joints) in physics within 2 mm RMS and the joint limits
    (measured: 0.22 to 1.3 mm, the UR5 and the PUMA largest)."""
    from diffik.sim import _command

    assert _command.command(name, duration=5.0, out=tmp_path, video=False) == 0
    text = capsys.readouterr().out
    assert float(text.split("RMS")[1].split()[0]) < 2e-3 and "joint limits held" in text
