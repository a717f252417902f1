"""dk.viewer on whole robots: several task frames, a gizmo each, solved together by multi-target IK (or stepped
by the QP) with fixed frames held; the centre of mass, its ground projection and the support polygon drawn;
a readout line per frame. Servers on 127.0.0.1; one test renders the page in Debian's headless chromium."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import urllib.request

import numpy as np
import pytest
from test_viewer import WINDOW, free_port, needs_chromium, screenshot, wait_for, whole_urdf

import diffik as dk

pytest.importorskip("viser", reason='viser is not installed (pip install "diffik[viewer]")')

HANDS = ["gripper_left_base_link", "gripper_right_base_link"]
FEET = ["left_sole_link", "right_sole_link"]


def talos():
    from diffik.viewer._command import on_the_ground

    robot = dk.Model.from_urdf(whole_urdf("talos"), floating_base="free")
    return robot, on_the_ground(robot, FEET)


def sole_hull(robot, q, feet, half=0.05):
    """The support polygon by scipy: the hull of each foot's square sole corners projected on z = lowest foot."""
    from scipy.spatial import ConvexHull

    corners = np.array([[half, half, 0.0], [-half, half, 0.0], [-half, -half, 0.0], [half, -half, 0.0]])
    points = np.concatenate([corners @ robot.fk(q, f)[:3, :3].T + robot.fk(q, f)[:3, 3] for f in feet])
    hull = ConvexHull(points[:, :2])
    ground = min(robot.fk(q, f)[2, 3] for f in feet)
    return points[hull.vertices, :2], ground


def boundary_distance(polygon, p):
    """The distance (m) from ``p`` (2,) to the closed polygon's edges."""
    out = np.inf
    for a, b in zip(polygon, np.roll(polygon, -1, axis=0), strict=True):
        s = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
        out = min(out, float(np.linalg.norm(p - (a + s * (b - a)))))
    return out


def test_a_hand_target_moves_that_hand_the_feet_stay_and_the_com_and_polygon_are_drawn():
    """Talos on a free-flyer, both hands task frames, both soles fixed: a left-hand target 8 cm ahead, 5 cm
    in, 10 cm up is met (FK to 1e-4 m), the right hand stays at its target, the soles stay (1e-9 m); the CoM
    marker is robot.com(q) and its ground disc below it; the polygon is scipy's hull of the soles' corners."""
    robot, q0 = talos()
    with dk.viewer.Viewer(robot, None, port=free_port(), frames=HANDS, fixed=FEET, q0=q0) as v:
        assert v.following and set(v.gizmos) == set(HANDS) and v.state()["note"] is None
        feet0 = {f: robot.fk(q0, f) for f in FEET}
        right0 = robot.fk(q0, HANDS[1])
        target = v.targets[HANDS[0]]
        target[:3, 3] += [0.08, -0.05, 0.10]
        v.set_target(target, frame=HANDS[0])
        s = v.state()
        q = s["q"]
        assert s["status"] == "converged" and not np.allclose(q, q0, atol=1e-3)
        np.testing.assert_allclose(robot.fk(q, HANDS[0]), target, atol=1e-4)
        np.testing.assert_allclose(robot.fk(q, HANDS[1]), right0, atol=1e-4)
        for f in FEET:
            np.testing.assert_allclose(robot.fk(q, f), feet0[f], atol=1e-9)
        assert s["frames"][HANDS[0]]["position_error"] < 1e-4 and s["position_error"] < 1e-4
        # The markers: the CoM sphere at robot.com(q) (viser keeps float32), its disc on the ground plane.
        com = robot.com(q)
        np.testing.assert_allclose(s["com"], com, atol=1e-12)
        m = v.markers
        np.testing.assert_allclose(m["com"].position, com, atol=1e-6)
        ground = min(feet0[f][2, 3] for f in FEET)
        np.testing.assert_allclose(m["com_ground"].position, [com[0], com[1], ground], atol=1e-6)
        assert abs(ground) < 1e-9  # on_the_ground put the soles on z = 0
        # The polygon: its corners are vertices of scipy's hull (which may keep the two near-collinear middle
        # corners of the soles side by side), every one of those on its boundary, on the ground plane.
        hull, hull_ground = sole_hull(robot, q, FEET)
        polygon = s["support_polygon"]
        assert len(polygon) == 4 and len(hull) >= 4
        assert np.allclose(polygon[:, 2], hull_ground, atol=1e-12)
        for p in polygon[:, :2]:
            assert np.min(np.linalg.norm(hull - p, axis=1)) < 1e-12
        for p in hull:
            assert boundary_distance(polygon[:, :2], p) < 1e-9
        from diffik.viewer._tasks import inside_distance

        centre = polygon[:, :2].mean(axis=0)
        assert inside_distance(polygon[:, :2], centre) > 0.04 and inside_distance(polygon[:, :2], [1.0, 0.0]) < -0.9
        assert s["com_margin"] == inside_distance(polygon[:, :2], com[:2])
        segments = np.asarray(m["support_polygon"].points)
        assert segments.shape == (4, 2, 3)
        np.testing.assert_allclose(segments[:, 1], np.roll(segments[:, 0], -1, axis=0), atol=1e-6)
        np.testing.assert_allclose(segments[:, 0], polygon, atol=1e-6)
        # The readout: a line per hand with its error, the analysis's summary, the CoM.
        for f in HANDS:
            assert f in s["readout"] and "rank 3 of 3" in s["frames"][f]["explain"]
        assert "centre of mass" in s["readout"] and "converged" in s["readout"]


def test_both_hands_at_once_and_a_slider_moves_the_targets_with_the_frames():
    robot, q0 = talos()
    with dk.viewer.Viewer(robot, None, port=free_port(), frames=HANDS, fixed=FEET, q0=q0) as v:
        targets = v.targets
        targets[HANDS[0]][:3, 3] += [0.05, 0.0, 0.05]
        targets[HANDS[1]][:3, 3] += [0.05, 0.0, -0.05]
        v.set_targets(targets)
        q = v.q
        for f in HANDS:
            np.testing.assert_allclose(robot.fk(q, f), targets[f], atol=1e-4)
        labels = [s.label for s in v.sliders]
        v.sliders[labels.index("arm_left_4_joint")].value = -1.0
        assert wait_for(lambda: v.q[robot.idx_q("arm_left_4_joint")] == -1.0)
        q = v.q
        for f in HANDS:
            np.testing.assert_allclose(v.targets[f], robot.fk(q, f), atol=1e-12)
            np.testing.assert_allclose(v.gizmos[f].position, robot.fk(q, f)[:3, 3], atol=1e-6)
        np.testing.assert_allclose(v.markers["com"].position, robot.com(q), atol=1e-6)


def test_the_qp_follows_several_targets_with_the_feet_held():
    """follow="qp": FrameTasks and FixedFrames stepped at the viewer's rate; the hand gets within 1 mm, the
    soles drift at most one step's second-order term (FixedFrame's feedback, docs/wholebody.md: below 1e-6)."""
    robot, q0 = talos()
    with dk.viewer.Viewer(robot, None, port=free_port(), frames=HANDS, fixed=FEET, q0=q0, follow="qp") as v:
        target = v.targets[HANDS[0]]
        target[:3, 3] += [0.05, 0.0, 0.05]
        v.set_target(target, frame=HANDS[0])
        assert wait_for(lambda: v.state()["frames"][HANDS[0]]["position_error"] < 1e-3, timeout=30.0)
        q = v.q
        for f in FEET:
            assert np.linalg.norm(robot.fk(q, f)[:3, 3] - robot.fk(q0, f)[:3, 3]) < 1e-6
        assert v.state()["frames"][HANDS[1]]["position_error"] < 1e-3


def test_fixed_base_trees_baxter_hands_and_allegro_fingertips_by_position():
    baxter = dk.Model.from_urdf(whole_urdf("baxter"))
    hands = ["left_gripper", "right_gripper"]
    q0 = baxter.neutral()
    with dk.viewer.Viewer(baxter, None, port=free_port(), frames=hands, q0=q0) as v:
        q1 = baxter.neutral()
        for side in ("left", "right"):
            q1[baxter.idx_q(f"{side}_s1")] = -0.3
            q1[baxter.idx_q(f"{side}_e1")] = 0.6
        v.set_targets({f: baxter.fk(q1, f) for f in hands})  # poses both arms reach
        for f in hands:
            np.testing.assert_allclose(baxter.fk(v.q, f), baxter.fk(q1, f), atol=1e-4)
        assert v.state()["support_polygon"].shape == (0, 3)
    allegro = dk.Model.from_urdf(whole_urdf("allegro"))
    tips = [f for f in allegro.frame_names if f.startswith("link_") and f.endswith("_tip")]
    q0 = allegro.neutral()
    q0[1:4] = 0.3
    with dk.viewer.Viewer(allegro, None, port=free_port(), frames=tips, masks="position", q0=q0) as v:
        q1 = q0 + 0.1 * np.sign(allegro.upper - q0)
        targets = {f: allegro.fk(q1, f) for f in tips}
        for T in targets.values():  # the orientations are not tasks: turn them, the positions are still met
            T[:3, :3] = np.eye(3)
        v.set_targets(targets)
        for f in tips:
            assert np.linalg.norm(allegro.fk(v.q, f)[:3, 3] - targets[f][:3, 3]) < 1e-4
        assert v.state()["status"] == "converged"


def test_bad_input_says_how_to_fix_it():
    robot, _ = talos()
    with pytest.raises(dk.InvalidParameterError, match="not a frame"):
        dk.viewer.Viewer(robot, None, port=free_port(), frames=["no_such_hand"])
    with pytest.raises(dk.InvalidParameterError, match="both follow a target and are fixed"):
        dk.viewer.Viewer(robot, None, port=free_port(), frames=HANDS, fixed=[HANDS[0]])
    with pytest.raises(dk.InvalidParameterError, match="not both"):
        dk.viewer.Viewer(robot, None, port=free_port(), frames=HANDS, frame=HANDS[0])
    with pytest.raises(dk.InvalidParameterError, match="go with frames"):
        dk.viewer.Viewer(robot, None, port=free_port(), fixed=FEET)
    with pytest.raises(dk.InvalidParameterError, match="CLIK takes one frame"):
        dk.viewer.Viewer(robot, None, port=free_port(), frames=HANDS, follow="clik")
    with dk.viewer.Viewer(robot, None, port=free_port(), frames=HANDS, fixed=FEET) as v:
        with pytest.raises(dk.InvalidParameterError, match="not a task frame"):
            v.set_targets({FEET[0]: np.eye(4)})
        with pytest.raises(dk.InvalidParameterError, match="finite"):
            v.set_target(np.full((4, 4), np.nan), frame=HANDS[0])


@needs_chromium
def test_the_page_shows_a_gizmo_per_hand_and_the_robot_follows(tmp_path):
    """Headless chromium: Talos as sticks with the two hands' gizmos (their red, green and blue handles), the
    CoM's magenta; a hand target moved through the API moves the drawn robot."""
    from PIL import Image

    robot, q0 = talos()
    with dk.viewer.Viewer(robot, None, port=free_port(), frames=HANDS, fixed=FEET, q0=q0) as v:
        before = screenshot(v.url, str(tmp_path / "before.png"), v)
        assert before.sum() > 2000, f"only {before.sum()} robot pixels"
        a = np.asarray(Image.open(tmp_path / "before.png").convert("RGB")).astype(int)[:, : WINDOW[0] * 66 // 100]
        R, G, B = a[..., 0], a[..., 1], a[..., 2]
        gizmo = {
            "red": ((R > 180) & (G < 90) & (B < 90)).sum(),
            "green": ((G > 150) & (R < 120) & (B < 120)).sum(),
            "blue": ((B > 180) & (R < 90) & (G < 150)).sum(),
        }
        assert min(gizmo.values()) > 50, f"the gizmos' handles: {gizmo} pixels"
        target = v.targets[HANDS[0]]
        target[:3, 3] += [0.0, 0.15, 0.2]
        v.set_target(target, frame=HANDS[0])
        assert v.state()["position_error"] < 1e-4
        after = screenshot(v.url, str(tmp_path / "after.png"), v)
        changed = (before != after).sum()
        assert changed > 300, f"only {changed} robot pixels changed"


def test_the_view_command_takes_frames_and_fixed_frames():
    port = free_port()
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [sys.executable, "-m", "diffik", "view", whole_urdf("talos"), "--floating-base", "free", "--port", str(port)]
    cmd += ["--frames", ",".join(HANDS), "--fixed", ",".join(FEET)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        lines = []
        deadline = time.monotonic() + 90
        while not (lines and "open http" in lines[-1]) and time.monotonic() < deadline:
            lines.append(proc.stdout.readline())
        text = "".join(lines)
        assert f"http://127.0.0.1:{port}" in text and "following their targets by ik" in text and FEET[1] in text
        with urllib.request.urlopen(f"http://127.0.0.1:{port}", timeout=10) as page:
            assert page.status == 200
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()


def test_the_hull_is_scipys_on_random_points():
    """convex_hull against scipy's ConvexHull (Qhull) on random point clouds in general position: the same
    vertices, counter-clockwise."""
    from scipy.spatial import ConvexHull

    from diffik.viewer._tasks import convex_hull

    rng = np.random.default_rng(7)
    for _ in range(int(os.environ.get("DIFFIK_TEST_CASES", "20"))):
        points = rng.normal(size=(int(rng.integers(3, 40)), 2))
        hull = convex_hull(points)
        reference = points[ConvexHull(points).vertices]  # counter-clockwise for 2-D input
        assert len(hull) == len(reference)
        start = int(np.argmin(np.linalg.norm(reference - hull[0], axis=1)))
        np.testing.assert_allclose(np.roll(reference, -start, axis=0), hull, atol=0)
