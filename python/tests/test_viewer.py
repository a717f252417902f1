"""dk.viewer in a real browser: the viser server on 127.0.0.1, Debian's chromium headless rendering the page
(WebGL through SwiftShader), screenshots checked for the robot's colours, and the robot following a target
moved through the server's API."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request

import numpy as np
import pytest

import diffik as dk

pytest.importorskip("viser", reason='viser is not installed (pip install "diffik[viewer]")')
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="Debian's chromium is not installed (apt-get install chromium; .ci/run does)"
)

Q_READY = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
# An internal singularity of the Panda: q6 minimising sigma_min at this pose (sigma_min 3e-12; joints 5 and 7
# then turn the tip the same way).
Q_SINGULAR = np.array([0.0, 0.0, 0.0, -np.pi / 2, 0.0, 3.3313685296548834, 0.0])
WINDOW = (1000, 700)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def robot_pixels(png: str) -> np.ndarray:
    """(H, W) bool: the robot's orange (ROBOT_RGB under the page's lights) in the 3D view, left of the panel and
    right of the software-WebGL notice."""
    from PIL import Image

    a = np.asarray(Image.open(png).convert("RGB")).astype(int)
    R, G, B = a[..., 0], a[..., 1], a[..., 2]
    mask = (R > 150) & (R - B > 90) & (G > 70) & (G < R - 30)
    mask[:, : WINDOW[0] * 32 // 100] = False  # the notice
    mask[:, WINDOW[0] * 66 // 100 :] = False  # the control panel
    return mask


def screenshot(url: str, png: str, viewer: dk.viewer.Viewer) -> np.ndarray:
    """Opens ``url`` in headless chromium and saves a screenshot once the robot is drawn: the page runs for a
    virtual-time budget, doubled (up to 3 tries) until the robot's colour shows. Returns the robot's pixels."""
    connections = viewer.state()["connections"]
    budget = 6000
    for _ in range(3):
        cmd = [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--use-gl=angle",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            f"--window-size={WINDOW[0]},{WINDOW[1]}",
            f"--virtual-time-budget={budget}",
            f"--screenshot={png}",
            url,
        ]
        subprocess.run(cmd, capture_output=True, timeout=180, check=True)
        mask = robot_pixels(png)
        if mask.sum() > 2000:
            break
        budget *= 2
    assert viewer.state()["connections"] > connections, "the page never opened the websocket"
    return mask


@pytest.fixture
def viewer():
    v = dk.viewer.Viewer(dk.robots.panda(), port=free_port(), q0=Q_READY)
    yield v
    v.close()


def test_importing_diffik_does_not_import_viser():
    code = "import sys, diffik; assert 'viser' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_the_target_moves_and_the_robot_follows_by_ik(viewer):
    target = viewer.target
    target[:3, 3] += [0.0, 0.1, -0.05]
    viewer.set_target(target)
    s = viewer.state()
    assert not np.allclose(s["q"], Q_READY, atol=1e-2)
    np.testing.assert_allclose(viewer.robot.fk(s["q"]), target, atol=1e-6)
    assert s["position_error"] < 1e-6 and s["tip"].shape == (4, 4)
    assert viewer.robot.within_limits(s["q"])


def test_the_robot_follows_by_a_controller(viewer):
    """With the QP chosen the joints move at the viewer's rate until the tip is at the target."""
    viewer.set_follow("qp")
    target = viewer.target
    target[:3, 3] += [0.05, -0.05, 0.05]
    viewer.set_target(target)
    deadline = time.monotonic() + 20.0
    while viewer.state()["position_error"] > 1e-3 and time.monotonic() < deadline:
        time.sleep(0.05)
    s = viewer.state()
    assert s["position_error"] < 1e-3 and s["follow"] == "qp"
    assert viewer.robot.within_limits(s["q"])


def test_a_joint_slider_moves_the_joint_and_the_target_follows_the_tip(viewer):
    before = viewer.state()
    slider = viewer.sliders[3]
    assert (slider.min, slider.max) == (viewer.robot.lower[3], viewer.robot.upper[3])
    slider.value = -1.2  # as a user's drag does: the GUI handle's value, its update callback
    deadline = time.monotonic() + 5.0
    while viewer.q[3] != -1.2 and time.monotonic() < deadline:
        time.sleep(0.02)
    s = viewer.state()
    q = Q_READY.copy()
    q[3] = -1.2
    np.testing.assert_array_equal(s["q"], q)
    np.testing.assert_allclose(s["target"], viewer.robot.fk(q), atol=1e-12)
    assert s["manipulability"] != before["manipulability"]


def test_readouts_turn_red_near_a_singularity(viewer):
    viewer.set_q(Q_READY)
    ok = viewer.state()
    assert not ok["near_singular"] and "#d21e1e" not in ok["readout"] and "Regular" in ok["explain"]
    viewer.set_q(Q_SINGULAR)
    near = viewer.state()
    assert near["near_singular"] and near["sigma_min"] < 1e-6
    assert "#d21e1e" in near["readout"] and "At a singularity" in near["explain"]
    assert near["condition_number"] > 1e6 and near["manipulability"] < 1e-6


@needs_chromium
def test_the_page_renders_the_robot_in_a_browser_and_it_follows(viewer, tmp_path):
    """The page as a user sees it: headless chromium draws the robot (its orange in the screenshot, a page that is
    not blank); after the target moves through the server's API the robot is drawn elsewhere."""
    from PIL import Image

    before = screenshot(viewer.url, str(tmp_path / "before.png"), viewer)
    pixels = np.asarray(Image.open(tmp_path / "before.png").convert("RGB")).reshape(-1, 3).astype(int)
    # Not blank: a page that drew nothing is one colour. The scene (grid, robot, gizmo, panels) covers
    # 8-15 % of the window with colours away from the background (the most common colour); the robot's
    # own colour is counted below. (The contents of the control panel may or may not be drawn yet.)
    colours, counts = np.unique(pixels, axis=0, return_counts=True)
    background = colours[counts.argmax()]
    drawn = (np.abs(pixels - background).max(axis=1) > 10).mean()
    assert drawn > 0.02, f"only {100 * drawn:.1f} % of the page differs from its background"
    assert before.sum() > 2000, f"only {before.sum()} robot pixels"
    target = viewer.target
    target[:3, 3] += [0.0, 0.25, 0.0]
    viewer.set_target(target)
    np.testing.assert_allclose(viewer.robot.fk(viewer.q)[:3, 3], target[:3, 3], atol=1e-6)
    after = screenshot(viewer.url, str(tmp_path / "after.png"), viewer)
    assert after.sum() > 2000
    shift = np.argwhere(after).mean(axis=0) - np.argwhere(before).mean(axis=0)
    assert np.abs(shift).max() > 5, f"the robot's pixels moved by {shift} px"


def test_the_view_command_serves_the_page():
    port = free_port()
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "diffik", "view", "panda", "--port", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        line = ""
        deadline = time.monotonic() + 60
        while "open http" not in line and time.monotonic() < deadline:
            line = proc.stdout.readline()
        assert f"http://127.0.0.1:{port}" in line
        with urllib.request.urlopen(f"http://127.0.0.1:{port}", timeout=10) as page:
            assert page.status == 200 and b"<html" in page.read().lower()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()


def test_bad_input_says_how_to_fix_it():
    robot = dk.robots.panda()
    with pytest.raises(dk.InvalidParameterError, match="ik, qp, clik"):
        dk.viewer.Viewer(robot, port=free_port(), follow="teleport")
    with pytest.raises(dk.InvalidParameterError, match="another robot"):
        dk.viewer.Viewer(robot, dk.collision.CollisionModel.builtin(dk.robots.ur5()), port=free_port())
    out = subprocess.run(
        [sys.executable, "-m", "diffik", "view", "no_such_robot"], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 2 and "neither a built-in robot" in out.stderr


def test_a_robot_without_geometry_is_drawn_as_sticks():
    arm = dk.robots.puma560()
    sticks = dk.viewer.stick_collision(arm)
    joints_with_frames = {p for p in arm.frame_parents if p is not None}
    assert len(sticks.geometry_names) == len(joints_with_frames)
    with dk.viewer.Viewer(arm, port=free_port()) as v:
        assert v.state()["q"].shape == (6,)


def test_a_urdf_is_drawn_from_its_visual_meshes_else_its_collision_geometry(tmp_path):
    """example-robot-data's Panda: its nine COLLADA visual meshes on the chain's links, placed so that they sit
    where diffik's FK puts the links (the hand's mesh around the flange); a URDF whose visual mesh is missing
    falls back to its collision boxes, one without either to sticks."""
    from conftest import reference_urdf

    from diffik.viewer._command import load

    path, base, tip, _ = reference_urdf("panda")
    robot, collision, visuals, what = load(str(path), base, tip)
    assert "visual meshes" in what and len(visuals) == 9
    q = Q_READY
    poses = dict(zip(robot.frame_names, robot.fk_all(q), strict=True))
    frame, mesh, placement = next(v for v in visuals if v[0] == "panda_hand")
    T = poses[frame] @ placement
    centre = (T[:3, :3] @ np.asarray(mesh.vertices).mean(axis=0)) + T[:3, 3]
    assert np.linalg.norm(centre - poses["panda_link8"][:3, 3]) < 0.05
    with dk.viewer.Viewer(robot, collision, port=free_port(), visuals=visuals, q0=q) as v:
        assert v.state()["position_error"] < 1e-12
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(
        """<robot name="arm">
  <link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="link1">
    <visual><geometry><mesh filename="package://nowhere/link1.stl"/></geometry></visual>
    <collision><origin xyz="0.25 0 0"/><geometry><box size="0.5 0.05 0.05"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>"""
    )
    robot, collision, visuals, what = load(str(urdf))
    assert visuals is None and "collision geometry" in what and len(collision.geometry_names) == 2
    urdf.write_text(urdf.read_text().replace("<collision>", "<!--").replace("</collision>", "-->"))
    robot, collision, visuals, what = load(str(urdf))
    assert visuals is None and collision is None and "sticks" in what


# -- whole robots (kinematic trees) ------------------------------------------------------------------------


def whole_urdf(name):
    from _robots import WHOLE
    from conftest import find_data_file

    path = find_data_file(*WHOLE[name])
    if path is None:
        pytest.skip(f"{name}: example-robot-data is not installed")
    return str(path)


def test_a_floating_base_tree_is_drawn_whole_and_its_sliders_move_it():
    """Talos on a free-flyer, as sticks: every joint's frame is drawn, every branch; the base's x, y, z, yaw
    and each joint with a value of its own have a slider; a leg's slider moves that leg's frames only, the
    base's z slider every frame; the page's poses are diffik's fk_all; no gizmo, and the page says why."""
    robot = dk.Model.from_urdf(whole_urdf("talos"), floating_base="free")
    with dk.viewer.Viewer(robot, None, port=free_port()) as v:
        assert not v.following and "one value" in v.state()["note"] and "one value" in v.state()["readout"]
        with pytest.raises(dk.InvalidParameterError, match="cannot follow a target"):
            v.set_target(np.eye(4))
        labels = [s.label for s in v.sliders]
        assert labels[:4] == ["root_joint x (m)", "root_joint y (m)", "root_joint z (m)", "root_joint yaw (rad)"]
        assert labels[4:] == robot.joint_names[1:]
        drawn = set(v.frame_poses())
        moved_by = {robot.frame_parents[robot.frame_names.index(f)] for f in drawn}
        assert moved_by == set(range(len(robot.joint_names)))  # a stick on every joint, every branch

        def check(q):
            poses = dict(zip(robot.frame_names, robot.fk_all(q), strict=True))
            for frame, T in v.frame_poses().items():
                np.testing.assert_allclose(T, poses[frame], atol=1e-6)

        check(v.q)
        before = v.frame_poses()
        knee = labels.index("leg_left_4_joint")
        v.sliders[knee].value = 1.0
        assert wait_for(lambda: v.q[robot.idx_q("leg_left_4_joint")] == 1.0)
        after = v.frame_poses()
        moved = {f for f in drawn if not np.allclose(after[f], before[f], atol=1e-9)}
        leg = {f for f in drawn if robot.joint_id("leg_left_4_joint") in robot.support(f)}
        assert moved and moved == leg
        check(v.q)
        v.sliders[2].value = 0.5  # the base's height
        v.sliders[3].value = 0.7  # and yaw
        assert wait_for(lambda: abs(v.q[2] - 0.5) < 1e-12)
        raised = v.frame_poses()
        assert all(not np.allclose(raised[f], after[f]) for f in drawn)
        check(v.q)
        assert abs(np.linalg.norm(v.q[3:7]) - 1.0) < 1e-12


def wait_for(ok, timeout=5.0):
    deadline = time.monotonic() + timeout
    while not ok() and time.monotonic() < deadline:
        time.sleep(0.02)
    return ok()


def test_a_fixed_base_tree_follows_a_target_with_a_named_frame():
    """The Allegro hand: without a frame it says one is needed; with the index finger's tip it follows by IK."""
    robot = dk.Model.from_urdf(whole_urdf("allegro"))
    with dk.viewer.Viewer(robot, None, port=free_port()) as v:
        assert not v.following and "several end frames" in v.state()["note"]
    q0 = robot.neutral()
    q0[1:4] = 0.5
    with dk.viewer.Viewer(robot, None, port=free_port(), frame="link_3.0_tip", q0=q0) as v:
        assert v.following and v.state()["note"] is None
        q1 = q0.copy()
        q1[1:4] += 0.1  # a pose the finger reaches (four joints: not every pose near it)
        v.set_target(robot.fk(q1, frame="link_3.0_tip"))
        assert v.state()["position_error"] < 1e-6
        np.testing.assert_allclose(robot.fk(v.q, frame="link_3.0_tip"), v.state()["tip"], atol=1e-12)


@needs_chromium
def test_the_page_draws_a_whole_humanoid_and_a_slider_moves_it(tmp_path):
    """Talos on a free-flyer in headless chromium: its sticks (every branch) are drawn; after the base's yaw
    and a leg slider move, the robot is drawn elsewhere."""
    robot = dk.Model.from_urdf(whole_urdf("talos"), floating_base="free")
    with dk.viewer.Viewer(robot, None, port=free_port()) as v:
        before = screenshot(v.url, str(tmp_path / "before.png"), v)
        assert before.sum() > 2000, f"only {before.sum()} robot pixels"
        rows = np.flatnonzero(before.any(axis=1))
        assert rows.max() - rows.min() > WINDOW[1] // 4  # the whole height, legs to head, not one part
        labels = [s.label for s in v.sliders]
        v.sliders[labels.index("root_joint yaw (rad)")].value = 1.2
        v.sliders[labels.index("leg_left_1_joint")].value = 0.3
        assert wait_for(lambda: v.q[robot.idx_q("leg_left_1_joint")] == 0.3)
        after = screenshot(v.url, str(tmp_path / "after.png"), v)
        assert after.sum() > 2000
        changed = (before != after).sum()
        assert changed > 500, f"only {changed} robot pixels changed"


def test_the_view_command_serves_a_whole_tree():
    port = free_port()
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "diffik", "view", whole_urdf("talos"), "--port", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        lines = []
        deadline = time.monotonic() + 90
        while not (lines and "open http" in lines[-1]) and time.monotonic() < deadline:
            lines.append(proc.stdout.readline())
        text = "".join(lines)
        assert f"http://127.0.0.1:{port}" in text and "33 joints" not in text and "several end frames" in text
        with urllib.request.urlopen(f"http://127.0.0.1:{port}", timeout=10) as page:
            assert page.status == 200
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
