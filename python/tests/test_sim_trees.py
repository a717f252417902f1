"""dk.sim on whole robots: the MJCF of a kinematic tree (free-flyer, planar, spherical and mimic joints, every
branch) compiled by MuJoCo, whose own forward kinematics (mj_kinematics) at the qpos of q, written here from
the documented layout, equals diffik's fk_all for every frame body; runs of fixed-base trees with a
controller on one named frame; and kinematic replays of floating-base robots."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from conftest import CASES, SEED, find_data_file

import diffik as dk
from diffik.ik import rpy_matrix

mujoco = pytest.importorskip("mujoco", reason='MuJoCo is not installed (pip install "diffik[sim]")')

from _robots import WHOLE  # noqa: E402

TOL = 1e-12
ROBOTS = [("talos", "free"), ("solo12", "free"), ("baxter", None), ("allegro", None), ("solo12", "planar")]


def urdf_path(name):
    path = find_data_file(*WHOLE[name])
    if path is None:
        pytest.skip(f"{name}: example-robot-data is not installed")
    return str(path)


def urdf_mimics(path):
    """{joint: (master, multiplier, offset)} from the URDF's own <mimic> elements."""
    out = {}
    for joint in ET.parse(path).getroot().iter("joint"):
        m = joint.find("mimic")
        if m is not None:
            out[joint.get("name")] = (m.get("joint"), float(m.get("multiplier", "1")), float(m.get("offset", "0")))
    return out


def qpos_of(robot, mj, q, mimics):
    """MuJoCo's qpos of q from the layout docs/sim.md states (not from MujocoModel's converters)."""
    qpos = np.array(mj.qpos0)
    for name, kind in zip(robot.joint_names, robot.joint_kinds, strict=True):
        i = robot.idx_q(name)
        if kind == "planar":
            for k, mj_name in enumerate((f"{name}.x", f"{name}.y", name)):
                qpos[mj.joint(mj_name).qposadr[0]] = q[i + k]
            continue
        a = int(mj.joint(name).qposadr[0])
        if kind == "free-flyer":
            qpos[a : a + 3] = q[i : i + 3]
            x, y, z, w = q[i + 3 : i + 7]
            qpos[a + 3 : a + 7] = [w, x, y, z]
        elif kind == "spherical":
            x, y, z, w = q[i : i + 4]
            qpos[a : a + 4] = [w, x, y, z]
        elif name in mimics:
            _, multiplier, offset = mimics[name]
            qpos[a] = multiplier * q[i] + offset
        else:
            qpos[a] = q[i]
    return qpos


def kinematics_error(sim, Q, mimics):
    robot, mj = sim.robot, sim.model
    data = mujoco.MjData(mj)
    worst = 0.0
    for q in Q:
        data.qpos[:] = qpos_of(robot, mj, q, mimics)
        mujoco.mj_kinematics(mj, data)
        for name, T in zip(robot.frame_names, robot.fk_all(q), strict=True):
            b = sim.frame_bodies[name]
            worst = max(
                worst,
                float(np.abs(data.xpos[b] - T[:3, 3]).max()),
                float(np.abs(data.xmat[b].reshape(3, 3) - T[:3, :3]).max()),
            )
    return worst


@pytest.mark.parametrize(("name", "base"), ROBOTS)
def test_mujoco_kinematics_of_a_whole_robot_equals_fk_all(name, base):
    path = urdf_path(name)
    robot = dk.Model.from_urdf(path, floating_base=base)
    sim = dk.sim.mujoco_model(robot, None, urdf=path)
    assert set(sim.frame_bodies) == set(robot.frame_names)
    kinds = robot.joint_kinds
    mimics = {j: m for j, m in urdf_mimics(path).items() if j in robot.joint_names}
    own = [
        n for n, k in zip(robot.joint_names, kinds, strict=True) if k in ("revolute", "prismatic") and n not in mimics
    ]
    assert sim.model.nu == len(own) and sim.model.neq == len(mimics)
    if base == "free":
        assert sim.model.jnt_type[sim.model.joint(robot.joint_names[0]).id] == mujoco.mjtJoint.mjJNT_FREE
        assert sim.model.nq == robot.nq and sim.model.nv == robot.nv
    Q = robot.random_configurations(max(CASES // 5, 5), seed=SEED)
    assert kinematics_error(sim, Q, mimics) < TOL
    assert sim.fk_error(Q) < TOL  # the model's own converters agree
    for q in Q:  # and qpos -> q is their inverse
        np.testing.assert_allclose(sim.qpos_to_q(sim.q_to_qpos(q)), q, atol=1e-15)
    if mimics:  # each mimic joint is held to its master by a joint equality with the URDF's coefficients
        for joint, (master, multiplier, offset) in mimics.items():
            eq = sim.model.equality(f"{joint}.mimic")
            assert sim.model.joint(int(eq.obj1id[0])).name == joint
            assert sim.model.joint(int(eq.obj2id[0])).name == master
            np.testing.assert_allclose(eq.data[:2], [offset, multiplier], atol=1e-12)


def built_tree():
    """A tree of every kind of joint MuJoCo takes: a spherical shoulder, two branches, a mimic with a
    multiplier and an offset, a prismatic finger, a continuous wrist."""
    b = dk.ModelBuilder("every_kind", "base")
    T = np.eye(4)
    T[:3, 3] = [0.0, 0.0, 0.3]
    b.joint("shoulder", "spherical", "base", "upper", T)
    for side, y in (("left", 0.2), ("right", -0.2)):
        S = np.eye(4)
        S[:3, 3] = [0.1, y, 0.05]
        S[:3, :3] = rpy_matrix(0.3, -0.2, 0.5) if side == "left" else np.eye(3)
        b.joint(f"{side}_elbow", "revolute", "upper", f"{side}_fore", S, [0.0, 1.0, 0.0], -2.0, 2.0)
        W = np.eye(4)
        W[:3, 3] = [0.25, 0.0, 0.0]
        b.joint(f"{side}_wrist", "continuous", f"{side}_fore", f"{side}_hand", W, [1.0, 0.0, 0.0])
        F = np.eye(4)
        F[:3, 3] = [0.05, 0.01, 0.0]
        b.joint(f"{side}_finger", "prismatic", f"{side}_hand", f"{side}_tip", F, [0.0, 1.0, 0.0], 0.0, 0.04)
    b.joint("thumb", "revolute", "left_hand", "thumb_link", np.eye(4), [0.0, 0.0, 1.0], -1.0, 1.0)
    b.mimic("thumb", "left_elbow", -0.7, 0.25)
    return b.build("left_tip"), {"thumb": ("left_elbow", -0.7, 0.25)}


def test_every_joint_kind_and_a_mimic_with_an_offset():
    robot, mimics = built_tree()
    sim = dk.sim.mujoco_model(robot, None)
    ball = sim.model.joint("shoulder")
    assert sim.model.jnt_type[ball.id] == mujoco.mjtJoint.mjJNT_BALL
    Q = robot.random_configurations(CASES, seed=SEED)
    assert kinematics_error(sim, Q, mimics) < TOL
    eq = sim.model.equality("thumb.mimic")
    np.testing.assert_allclose(eq.data[:2], [0.25, -0.7], atol=1e-12)


def test_a_free_flyer_below_another_joint_is_refused():
    b = dk.ModelBuilder("odd", "base")
    b.joint("a", "revolute", "base", "l1", np.eye(4), [0.0, 0.0, 1.0], -1.0, 1.0)
    b.joint("f", "free-flyer", "l1", "l2", np.eye(4))
    with pytest.raises(dk.InvalidParameterError, match="free joints on the world only"):
        dk.sim.mujoco_model(b.build("l2"), None)


@pytest.mark.parametrize(
    ("name", "frame", "bend", "task"),
    [
        ("baxter", "left_gripper", {"left_e1": 1.0}, "full"),
        ("allegro", "link_3.0_tip", {"joint_1.0": 0.5, "joint_2.0": 0.6, "joint_3.0": 0.4}, "position"),
    ],
)
def test_a_controller_drives_one_frame_of_a_fixed_base_tree_in_physics(name, frame, bend, task):
    """Baxter's left gripper (both arms and the head simulated) with the QP controller, and the index finger
    tip of the Allegro hand (four joints: its position only) with CLIK, track a line in MuJoCo's physics; the
    pose is MuJoCo's of that frame, and the joints that do not move it stay put."""
    path = urdf_path(name)
    robot = dk.Model.from_urdf(path, mimic=False).with_tip(frame)
    q0 = robot.neutral()
    for joint, value in bend.items():  # away from the stretched (singular) neutral pose
        q0[robot.idx_q(joint)] = value
    start = robot.fk(q0)
    end = start.copy()  # 1 cm along the frame's most easily moved direction there
    u, _, _ = np.linalg.svd(robot.position_jacobian(q0))
    end[:3, 3] += 0.01 * u[:, 0]
    line = dk.Trajectory.line(start, end, duration=0.5)
    controller = dk.control.QP(robot) if task == "full" else dk.control.CLIK(robot, task="position")
    res = dk.sim.run(robot, line, controller, q0=q0, urdf=path, collision=None, duration=0.6)
    assert res.q.shape == (601, robot.nq)
    assert res.summary()["max_position_error"] < 2e-3
    np.testing.assert_allclose(res.pose[-1][:3, 3], end[:3, 3], atol=1e-3)
    others = [i for i in range(robot.nq) if i not in robot.support(robot.tip)]
    assert np.abs(res.q[:, others] - q0[others]).max() < 1e-3


def test_the_simple_controllers_refuse_a_mimic_tree_with_a_way_out_and_the_qp_drives_it():
    path = urdf_path("baxter")
    robot = dk.Model.from_urdf(path).with_tip("left_gripper")
    with pytest.raises(dk.InvalidParameterError, match=r"QP controller drives whole robots.*mimic=False"):
        dk.control.CLIK(robot)
    v = dk.control.QP(robot).step(robot.neutral(), dt=0.01)
    assert v.shape == (robot.nv,) and np.isfinite(v).all()


@pytest.mark.parametrize("name", ["talos", "solo12"])
def test_a_floating_base_robot_replays_kinematically(name):
    replay = dk.sim.replay
    path = urdf_path(name)
    robot = dk.Model.from_urdf(path, floating_base="free")
    sim = dk.sim.mujoco_model(robot, None, urdf=path)
    a, b = robot.random_configurations(2, seed=SEED)
    qs = np.array([robot.interpolate(a, b, t) for t in np.linspace(0.0, 1.0, 11)])
    frame = robot.frame_names[-1]
    res = replay(sim, qs, rate=10.0, frame=frame)
    assert res.q.shape == qs.shape and res.pose.shape == (11, 4, 4)
    assert res.position_error.max() < TOL and res.orientation_error.max() < 1e-7
    np.testing.assert_allclose(res.pose[:, :3, 3], robot.fk(qs, frame=frame)[:, :3, 3], atol=TOL)
    # the base is where q puts it, and the rates are the interpolation's (v of difference over 0.1 s)
    np.testing.assert_allclose(res.q_dot[0], 10.0 * robot.difference(qs[0], qs[1]), atol=1e-12)
    with pytest.raises(dk.InvalidParameterError, match=r"\(K, 39\)|\(K, 19\)"):
        replay(sim, qs[:, :-1])


REPLAY_VIDEO = """
import sys
import numpy as np
from PIL import Image
import diffik as dk
path, out = sys.argv[1], sys.argv[2]
robot = dk.Model.from_urdf(path, floating_base="free")
sim = dk.sim.mujoco_model(robot, None, urdf=path)
a = robot.neutral()
a[2] = 0.3
b = a.copy()
b[:3] = [0.4, 0.2, 0.3]
b[3:7] = [0.0, 0.0, np.sin(0.6), np.cos(0.6)]
qs = np.array([robot.interpolate(a, b, t) for t in np.linspace(0.0, 1.0, 6)])
dk.sim.video(dk.sim.replay(sim, qs, rate=5.0), out, fps=5, size=(160, 120))
with Image.open(out) as gif:
    frames = []
    for k in range(gif.n_frames):
        gif.seek(k)
        frames.append(np.asarray(gif.convert("RGB"), dtype=float))
changed = (np.abs(frames[0] - frames[-1]).max(axis=2) > 40).mean()
print(len(frames), changed)
"""


def test_a_replay_of_a_floating_base_robot_renders(tmp_path):
    """The video of a replay places the base from q (the quaternion reordered for MuJoCo): the robot moves
    across the frames. MuJoCo's offscreen renderer through EGL, in a child process (MUJOCO_GL is read when
    MuJoCo is imported)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "MUJOCO_GL": "egl"}
    out = subprocess.run(
        [sys.executable, "-c", REPLAY_VIDEO, urdf_path("solo12"), str(tmp_path / "replay.gif")],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert out.returncode == 0, out.stderr
    count, change = out.stdout.split()
    assert int(count) >= 2
    assert float(change) > 0.002  # the body moved and turned: its sticks' pixels changed
