"""Hostile inputs to the control, collision, MPC, reach, sim, viewer and CLI layers: each is refused with a
DiffikError that names what is wrong (never NaN as an answer, a panic, a hang, a traceback), and long work
stops on Ctrl-C. Everything that could crash or hang runs in a child process."""

from __future__ import annotations

import importlib.util
import signal
import sys
import time

import pytest

from .conftest import (
    ChildProcess,
    assert_diffik_error,
    assert_raised,
    python_argv,
    run_child,
    run_command,
    wait_until_ready,
)

PANDA = """
robot = dk.robots.panda(); C = dk.control
q = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8]); T = robot.fk(q)
"""

DIFFIK = [sys.executable, "-m", "diffik"]


def _needs(module: str) -> None:
    if importlib.util.find_spec(module) is None:
        pytest.skip(f"{module} is not installed")


def _by_label(outs: list[dict]) -> dict[str, dict]:
    return {o["label"]: o for o in outs}


# -- trajectories -----------------------------------------------------------------------------------------


def test_trajectories_that_would_sample_nan_are_refused_naming_the_parameter():
    outs = _by_label(
        run_child(
            PANDA
            + """
end = T.copy(); end[0, 3] += 10.0
L = dk.Trajectory.line
report(lambda: L(T, end, v_max=1.0, a_max=5e-324), "a_max")
report(lambda: L(T, end, v_max=5e-324, a_max=1.0), "v_max")
report(lambda: L(T, end, duration=1e-200), "duration")
report(lambda: dk.Trajectory.circle(T, T[:3, 3] + [0, 0.1, 0], [1, 0, 0], 1e200, duration=1.0), "angle")
report(lambda: dk.Trajectory.circle(T, T[:3, 3] + [0, 0.1, 0], [1, 0, 0], -1e200, duration=1.0), "-angle")
"""
        ).ok()
    )
    for name, out in outs.items():
        assert_raised(out, "InvalidParameterError")
        assert name.lstrip("-") in out["message"], out["message"]
    assert "at most 1.00e+06 rad" in outs["angle"]["message"]
    assert "never end" in outs["a_max"]["message"]


def test_accepted_trajectories_sample_finite_values():
    out = run_child(
        PANDA
        + """
end = T.copy(); end[0, 3] += 10.0
ts = [dk.Trajectory.line(T, end, v_max=1e-3, a_max=1e-300),
      dk.Trajectory.circle(T, T[:3, 3] + [0, 0.1, 0], [1, 0, 0], 9e5, duration=1.0)]
ok = []
for t in ts:
    pose, twist, acc = t.sample(np.linspace(0.0, t.duration, 7))
    ok.append(bool(np.isfinite(t.duration) and np.isfinite(pose).all() and np.isfinite(twist).all() and np.isfinite(acc).all()))
emit("ok", ok)
"""
    )
    out.ok()
    assert out.data["ok"] == [True, True]


# -- controllers --------------------------------------------------------------------------------------------


def test_a_nan_twist_is_refused_naming_the_twist():
    outs = run_child(
        PANDA
        + """
nan = np.full(6, np.nan)
report(lambda: C.JacobianTranspose(robot).solve(q, T, nan, dt=0.01), "transpose solve")
report(lambda: C.JacobianTranspose(robot).step(np.tile(q, (2, 1)), T, np.full((2, 6), np.nan), dt=0.01), "transpose batch")
report(lambda: C.CLIK(robot).step(q, T, nan, dt=0.01), "clik")
report(lambda: C.QP(robot).step(q, T, nan, dt=0.01), "qp")
report(lambda: C.MPC(robot, horizon=5).step(np.tile(q, (3, 1)), T, np.full((3, 6), np.inf), dt=0.01), "mpc batch")
"""
    ).ok()
    for out in outs:
        assert_raised(out, "NonFiniteError")
        assert "target_twist" in out["message"], (out["label"], out["message"])
        assert "g must be finite" not in out["message"]


def test_a_model_without_joints_is_refused_where_a_controller_is_built():
    outs = run_child(
        """
m = dk.Model.from_urdf_string('<robot name="x"><link name="a"/></robot>')
C = dk.control
for name, make in [("CLIK", lambda: C.CLIK(m)), ("ResolvedRate", lambda: C.ResolvedRate(m)),
                   ("JacobianTranspose", lambda: C.JacobianTranspose(m)), ("QP", lambda: C.QP(m)),
                   ("MPC", lambda: C.MPC(m)), ("TaskPriority", lambda: C.TaskPriority(m, [C.FrameTask()]))]:
    report(make, name)
"""
    ).ok()
    assert len(outs) == 6
    for out in outs:
        assert_raised(out, "InvalidParameterError")
        assert "no joints" in out["message"], (out["label"], out["message"])


def test_no_screw_axes_is_refused():
    out = run_child("report(lambda: dk.from_screws(np.eye(4), np.zeros((0, 6))))").single()
    assert_diffik_error(out)


def test_messages_name_the_parameter_that_is_wrong():
    outs = _by_label(
        run_child(
            PANDA
            + """
report(lambda: C.QP(robot, limits=[C.AccelerationLimit(np.zeros(7))]), "acceleration")
report(lambda: C.MPC(robot, horizon=5, dt=1e300), "mpc dt")
report(lambda: C.MPC(robot, horizon=-1), "horizon -1")
report(lambda: C.MPC(robot, horizon=10**30), "horizon huge")
report(lambda: C.MPC(robot, iterations=-1), "iterations")
report(lambda: C.MPC(robot, input_cost=1e300), "costs")
report(lambda: C.CLIK(robot, damping=1e300), "damping")
report(lambda: dk.collision.HalfSpace([1e200, 1e200, 0]).normal, "half-space")
"""
        ).ok()
    )
    acc = outs["acceleration"]
    assert_raised(acc, "InvalidParameterError")
    assert "acceleration" in acc["message"] and "velocity" not in acc["message"], acc["message"]
    dt = outs["mpc dt"]  # refused where the MPC is built, not at its first step
    assert_raised(dt, "InvalidParameterError")
    assert "at most 10 s" in dt["message"] and "H (column-major)" not in dt["message"]
    for label in ("horizon -1", "horizon huge"):
        assert_raised(outs[label], "InvalidParameterError")
        assert "horizon must be 1 to 200" in outs[label]["message"]
    assert_raised(outs["iterations"], "InvalidParameterError")
    assert_raised(outs["costs"], "InvalidParameterError")
    damping = outs["damping"]
    assert_raised(damping, "InvalidParameterError")
    assert "1.00e+300" in damping["message"] and "at most 1.00e+06" in damping["message"]
    assert damping["message_length"] < 200
    assert outs["half-space"]["outcome"] == "returned"


def test_a_normal_of_huge_entries_keeps_its_direction():
    out = run_child('emit("n", dk.collision.HalfSpace([1e200, 1e200, 0]).normal)')
    out.ok()
    assert out.data["n"] == pytest.approx([2**-0.5, 2**-0.5, 0.0], abs=1e-15)


def test_a_controller_shared_by_two_threads_says_it_is_single_threaded():
    outs = run_child(
        PANDA
        + """
import threading
# 400,000 steps: the first track is still running, whatever the machine, when the others start
c = dk.Trajectory.circle(T, T[:3, 3] + [0, 0.1, 0], [1, 0, 0], duration=400.0)
qp = C.QP(robot)
def run():
    report(lambda: C.track(robot, c, qp, 0.001, q), "track")
a = threading.Thread(target=run); b = threading.Thread(target=run)
a.start(); _time.sleep(0.05); b.start()
_time.sleep(0.05)
report(lambda: qp.step(q, T, dt=0.01), "step")
report(lambda: qp.solve(q, T, dt=0.01), "solve")
a.join(); b.join()
""",
        timeout=120,
    ).ok()
    raised = [o for o in outs if o["outcome"] == "raised"]
    assert len(raised) >= 3, outs
    for o in raised:
        assert_diffik_error(o)
        assert "single-threaded" in o["message"] and "one controller per thread" in o["message"]


# -- Ctrl-C ----------------------------------------------------------------------------------------------------

GRACE = 3.0

SLOW_TRACK = (
    PANDA
    + """
c = dk.Trajectory.circle(T, T[:3, 3] + [0, 0.1, 0], [1, 0, 0], duration=500.0)
m = C.MPC(robot, horizon=200, dt=0.01, solver="dense")
print("READY", flush=True)
start = _time.perf_counter()
try:
    C.track(robot, c, m, 0.01, q)
    print("FINISHED", flush=True)
except KeyboardInterrupt:
    print("INTERRUPTED", _time.perf_counter() - start, flush=True)
"""
)

# a batch keeps one MPC per robot (a few MB each): 300 robots of 100 QPs a step, many seconds of work
BIG_BATCH = (
    PANDA
    + """
m = C.MPC(robot, horizon=20, iterations=100)
qs = np.tile(q, (300, 1))
far = T.copy(); far[:3, 3] += [0.1, 0.05, 0.0]
print("READY", flush=True)
start = _time.perf_counter()
try:
    m.step(qs, far, dt=0.01)
    print("FINISHED", flush=True)
except KeyboardInterrupt:
    print("INTERRUPTED", _time.perf_counter() - start, flush=True)
"""
)


@pytest.mark.parametrize("code", [SLOW_TRACK, BIG_BATCH], ids=["track-slow-mpc", "mpc-batch-slow"])
def test_sigint_stops_a_slow_track_and_a_big_batched_step(code):
    child = ChildProcess(python_argv(code), memory=4 << 30)
    wait_until_ready(child, 60)
    time.sleep(1.5)
    child.proc.send_signal(signal.SIGINT)
    out = child.wait(GRACE)
    assert not out.timed_out, f"still running {GRACE} s after SIGINT\n{out.describe()}"
    assert "INTERRUPTED" in out.stdout, out.describe()


# -- collision shapes and meshes ------------------------------------------------------------------------------


def test_shapes_whose_distances_would_overflow_are_refused_with_the_bound():
    outs = run_child(
        """
S = dk.collision
report(lambda: S.Capsule(0.1, 1e150), "capsule length")
report(lambda: S.Capsule(1e150, 0.1), "capsule radius")
report(lambda: S.Sphere(1e300), "sphere")
report(lambda: S.Box([1, 1, 1e200]), "box")
report(lambda: S.HalfSpace([0, 0, 1], 1e300), "half-space offset")
"""
    ).ok()
    assert len(outs) == 5
    for out in outs:
        assert_raised(out, "InvalidParameterError")
        assert "at most 1.00e+06 m" in out["message"], out["message"]


def test_an_obstacle_of_the_largest_size_gives_finite_distances():
    out = run_child(
        PANDA
        + """
cm = dk.collision.CollisionModel.builtin(robot)
P = np.eye(4); P[:3, 3] = [0.5, 0, 0.4]
cm.add_obstacle("pole", dk.collision.Capsule(0.1, 1e6), P)
report(lambda: cm.distances(q).distance)
"""
    ).single()
    assert out["outcome"] == "returned" and out["value"]["finite"], out


URDF_WITH_MESH = """<robot name="p"><link name="panda_link0"/><link name="panda_link1">
<visual><geometry><mesh filename="{f}"/></geometry></visual>
<collision><geometry><mesh filename="{f}"/></geometry></collision></link>
<joint name="j" type="revolute"><parent link="panda_link0"/><child link="panda_link1"/>
<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"""


def _tetrahedron_stl() -> bytes:
    import struct

    p = [(0.0, 0.0, 0.0), (0.1, 0.0, 0.0), (0.0, 0.1, 0.0), (0.0, 0.0, 0.1)]
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    out = b"\0" * 80 + struct.pack("<I", len(faces))
    for f in faces:
        out += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *p[v]) for v in f) + b"\0\0"
    return out


@pytest.mark.parametrize("name", ["package://../x.stl", "package://pkg/../../x.stl", "package://pkg//tmp/x.stl"])
def test_package_meshes_that_leave_the_package_are_refused(tmp_path, name):
    (tmp_path / "x.stl").write_bytes(_tetrahedron_stl())  # the file the name reaches for, outside the package
    (tmp_path / "pkg").mkdir()
    urdf = tmp_path / "pkg" / "robot.urdf"
    urdf.write_text(URDF_WITH_MESH.format(f=name))
    code = f"""
robot = dk.Model.from_urdf({str(urdf)!r})
report(lambda: dk.collision.CollisionModel(robot, urdf={str(urdf)!r}, package_dirs=[{str(tmp_path / "pkg")!r}]), "collision")
"""
    if importlib.util.find_spec("trimesh") is not None:
        code += f"""
from diffik.viewer._meshes import urdf_visuals
report(lambda: urdf_visuals(robot, {str(urdf)!r}, [{str(tmp_path / "pkg")!r}]), "visual")
"""
    for out in run_child(code).ok():
        assert_raised(out, "UrdfError")
        assert "leaves its package" in out["message"], (out["label"], out["message"])


# -- simulation, viewer and the CLI ---------------------------------------------------------------------------


def test_sim_refuses_a_rate_that_would_never_return():
    _needs("mujoco")
    outs = run_child(
        PANDA
        + """
circle = dk.Trajectory.circle(T, T[:3, 3] + [0, 0.1, 0], [1, 0, 0], duration=0.2)
report(lambda: dk.sim.run(robot, circle, C.QP(robot), rate=1e-300, q0=q), "1e-300")
report(lambda: dk.sim.run(robot, circle, C.QP(robot), rate=1e-3, q0=q), "1e-3")
""",
        timeout=60,
    ).ok()
    for out in outs:
        assert_raised(out, "InvalidParameterError")
        assert "time steps" in out["message"] and out["seconds"] < 5, out


@pytest.mark.parametrize(
    "args",
    [["sim", "panda", "--radius", "1e300"], ["sim", "panda", "--rate", "1e-300"], ["view", "panda", "--port", "-1"]],
    ids=["sim-radius", "sim-rate", "view-port"],
)
def test_cli_refuses_absurd_numbers_with_one_line_and_status_2(tmp_path, args):
    _needs("mujoco" if args[0] == "sim" else "viser")
    out = run_command([*DIFFIK, *args, *(["--out", str(tmp_path)] if args[0] == "sim" else [])], timeout=60)
    assert not out.timed_out, out.describe()
    assert out.returncode == 2, out.describe()
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("diffik: error:"), out.describe()
    assert "Traceback" not in out.stderr and "RMS inf" not in out.stdout


# -- reach maps and checkpoints ---------------------------------------------------------------------------------

REACH = """
import os, shutil
arm = dk.robots.planar2()
kw = dict(region=((-2.25, -2.25, -0.125), (2.25, 2.25, 0.125)), resolution=0.25, orientations=1, task="position",
          progress=False, chunk_size=36)
"""


def test_corrupt_or_foreign_checkpoints_are_refused_naming_the_file(tmp_path):
    outs = _by_label(
        run_child(
            REACH
            + f"""
tmp = {str(tmp_path)!r}
dk.reach.map(arm, checkpoint=tmp + "/good", **kw)
def attempt(tag, mutate):
    d = f"{{tmp}}/{{tag}}"; shutil.copytree(tmp + "/good", d); mutate(d)
    report(lambda: dk.reach.map(arm, checkpoint=d, **kw), tag)
def trunc(d):
    p = d + "/chunk-000002.npz"; b = open(p, "rb").read(); open(p, "wb").write(b[: len(b) // 2])
def foreign(d):
    np.savez(d + "/chunk-000002.npz", reachable=np.zeros((3, 3)))
attempt("truncated_chunk", trunc)
attempt("chunk_beyond_run", lambda d: shutil.copy(d + "/chunk-000002.npz", d + "/chunk-999999.npz"))
attempt("seven_digit_chunk", lambda d: os.rename(d + "/chunk-000002.npz", d + "/chunk-0000002.npz"))
attempt("run_json_corrupt", lambda d: open(d + "/run.json", "w").write("{{not json"))
attempt("run_json_list", lambda d: open(d + "/run.json", "w").write("[1]"))
attempt("foreign_chunk", foreign)
attempt("text_chunk", lambda d: open(d + "/chunk-000001.npz", "w").write("hello"))
os.chdir(tmp)
report(lambda: dk.reach.map(arm, checkpoint="", **kw), "empty")
emit("cwd", sorted(os.listdir(tmp)))
"""
        ).ok()
    )
    for tag, out in outs.items():
        assert_raised(out, "InvalidParameterError")
        if tag != "empty":
            assert str(tmp_path / tag) in out["message"], (tag, out["message"])
    assert "chunk 999999" in outs["chunk_beyond_run"]["message"]
    assert "chunk-0000002.npz" in outs["seven_digit_chunk"]["message"]


def test_corrupt_inconsistent_or_forged_maps_are_refused_without_large_allocations(tmp_path):
    out = run_child(
        REACH
        + f"""
import zipfile
tmp = {str(tmp_path)!r}
m = dk.reach.map(arm, **kw)
p = tmp + "/m.npz"; m.save(p); b = open(p, "rb").read(); z = dict(np.load(p))
open(tmp + "/truncated.npz", "wb").write(b[: len(b) // 2])
open(tmp + "/flipped.npz", "wb").write(bytes(x ^ (0xFF if i == len(b) // 2 else 0) for i, x in enumerate(b)))
def variant(tag, **change):
    d = dict(z); d.update(change); d = {{k: v for k, v in d.items() if v is not None}}
    np.savez(tmp + f"/{{tag}}.npz", **d)
variant("nokey", orientations=None)
variant("grid", grid_shape=np.array([1000, 1000, 1000]))
variant("orientations", orientations=np.int64(10**9))
variant("meta", meta=np.array("[1, 2"))
variant("object", best_q=np.array([None, 1], dtype=object))
np.save(tmp + "/x.npy", np.zeros(3))
# a member whose header claims 1e12 doubles
import io
with zipfile.ZipFile(tmp + "/forged.npz", "w") as f:
    for k, v in z.items():
        buf = io.BytesIO()
        if k == "manipulability":
            header = np.lib.format.header_data_from_array_1_0(v)
            header["shape"] = (10**12,)
            np.lib.format.write_array_header_1_0(buf, header)
            buf.write(v.tobytes())
        else:
            np.lib.format.write_array(buf, np.asarray(v))
        f.writestr(k + ".npy", buf.getvalue())
for tag in ["truncated", "flipped", "nokey", "grid", "orientations", "meta", "object", "forged"]:
    report(lambda: dk.reach.load(tmp + f"/{{tag}}.npz").slice("z", 0.0), tag)
report(lambda: dk.reach.load(tmp + "/x.npy"), "npy")
report(lambda: dk.reach.load(tmp + "/missing.npz"), "missing")
report(lambda: dk.reach.load(tmp), "directory")
report(lambda: len(dk.reach.load(p)), "good")
""",
        memory=1 << 30,
        timeout=60,
    )
    outs = _by_label(out.ok())
    good = outs.pop("good")
    assert good["outcome"] == "returned", good
    for tag, o in outs.items():
        assert_raised(o, "InvalidParameterError")
        assert "invalid map file" in o["message"] and str(tmp_path) in o["message"], (tag, o["message"])
        assert o["peak_rss_mb"] < 500, (tag, o["peak_rss_mb"])


def test_cli_reach_plot_of_a_truncated_map_is_one_line_and_status_2(tmp_path):
    run_child(
        f"""
m = dk.reach.map(dk.robots.planar2(), region=((-1, -1, -0.1), (1, 1, 0.1)), resolution=0.5, orientations=1,
                 task="position", progress=False)
m.save({str(tmp_path / "m.npz")!r}); b = open({str(tmp_path / "m.npz")!r}, "rb").read()
open({str(tmp_path / "t.npz")!r}, "wb").write(b[: len(b) // 2])
"""
    ).ok()
    out = run_command([*DIFFIK, "reach", "--plot", str(tmp_path / "t.npz"), "--out", str(tmp_path)], timeout=60)
    assert out.returncode == 2, out.describe()
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "invalid map file" in lines[0] and "Traceback" not in out.stderr, out.describe()
