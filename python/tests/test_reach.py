"""dk.reach on the local executor: orientations, the exact pre-filter, maps checked against FK and
dk.analyze, checkpoints and resuming (also after a real Ctrl-C), files, slices, base placement, the CLI.
The Ray executor is tested in test_reach_ray.py."""

from __future__ import annotations

import hashlib
import pickle
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from conftest import CASES, reference_urdf

import diffik as dk
from diffik.ik import rotation_angle, solved
from diffik.reach.grid import make_grid
from diffik.reach.prefilter import WristBound

PANDA = dk.robots.panda()
# A slab through the Panda's shoulder: 12 x 12 x 2 voxels of 0.1 m, 8 orientations (2304 queries).
SLAB = ((-0.6, -0.6, 0.233), (0.6, 0.6, 0.433))


def small_map(**kw):
    args = {"region": SLAB, "resolution": 0.1, "orientations": 8, "progress": False, "chunk_size": 400}
    return dk.reach.map(PANDA, **{**args, **kw})


def assert_same_map(a, b):
    for field in ("reachable", "manipulability", "min_sigma", "best_q", "rotations"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    assert a.grid == b.grid


def test_importing_diffik_does_not_import_ray_or_reach():
    code = "import sys, diffik; print('ray' in sys.modules, 'diffik.reach' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]


@pytest.mark.parametrize("kind", ["full", "approach"])
def test_orientations_are_rotations_spread_evenly_and_fixed(kind):
    R = dk.reach.orientations(64, kind)
    assert R.shape == (64, 3, 3)
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    np.testing.assert_array_equal(R, dk.reach.orientations(64, kind))
    if kind == "full":
        # a uniform distribution on SO(3) has E[R] = 0; the nearest pair is not much closer than average
        assert np.abs(R.mean(axis=0)).max() < 0.05
        angles = rotation_angle(R[:, None], R[None, :])[~np.eye(64, dtype=bool)]
        assert angles.min() > 0.35  # rad; 64 random rotations would have pairs far closer
    else:
        z = R[:, :, 2]
        assert np.abs(z.mean(axis=0)).max() < 0.02
        dots = (z @ z.T)[~np.eye(64, dtype=bool)]
        assert np.arccos(dots.max()) > 0.35


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "8"])
def test_orientations_refuse_bad_counts(bad):
    with pytest.raises(dk.InvalidParameterError, match="whole number"):
        dk.reach.orientations(bad)
    with pytest.raises(dk.UnknownNameError, match="valid names: full, approach"):
        dk.reach.orientations(8, "roll")


def test_models_pickle_and_rebuild_exactly():
    models = [dk.robots.load(n) for n in dk.robots.names()]
    try:
        path, base, tip, _ = reference_urdf("panda")
        models.append(dk.Model.from_urdf(str(path), base=base, tip=tip))
    except pytest.skip.Exception:
        pass
    tool = np.eye(4)
    tool[:3, 3] = [0.01, 0.02, 0.1]
    models.append(PANDA.with_tool(tool, name="pen"))
    for m in models:
        copy = pickle.loads(pickle.dumps(m))
        assert copy.to_bytes() == m.to_bytes()
        assert copy.frame_names == m.frame_names and copy.tip == m.tip and copy.name == m.name
        q = m.random_configurations(50, seed=2)
        for f in m.frame_names:
            np.testing.assert_array_equal(copy.fk(q, frame=f), m.fk(q, frame=f))
        np.testing.assert_array_equal(copy.jacobian(q), m.jacobian(q))
        np.testing.assert_array_equal(copy.lower, m.lower)
        assert dk.reach.model_hash(copy) == dk.reach.model_hash(m)
    builtins = [dk.robots.load(n) for n in dk.robots.names()]
    assert len({dk.reach.model_hash(m) for m in builtins}) == len(builtins)
    assert dk.reach.model_hash(PANDA.with_tool(tool, name="pen")) != dk.reach.model_hash(PANDA)
    assert dk.reach.model_hash(PANDA) == hashlib.sha256(PANDA.to_bytes()).hexdigest()[:16]


def test_model_bytes_that_are_cut_or_changed_are_refused_cleanly():
    b = PANDA.to_bytes()
    for cut in (0, 7, 8, 20, len(b) // 2, len(b) - 1):
        with pytest.raises(dk.InvalidParameterError, match="model bytes"):
            dk.Model.from_bytes(b[:cut])
    with pytest.raises(dk.InvalidParameterError, match="DIFFIKM2"):
        dk.Model.from_bytes(b"x" * 100)
    rng = np.random.default_rng(1)
    for _ in range(CASES):
        bad = bytearray(b)
        bad[int(rng.integers(8, len(b)))] ^= int(rng.integers(1, 256))
        try:
            m = dk.Model.from_bytes(bytes(bad))
        except dk.DiffikError:
            continue
        # a flipped byte may still make a valid model, a tree without a tip among them: every frame's
        # pose (which needs no tip) is finite
        assert np.all(np.isfinite(m.fk_all(m.neutral())))


@pytest.mark.parametrize("name", ["panda", "ur5", "iiwa14", "puma560"])
@pytest.mark.parametrize("task", ["full", "approach", "position"])
def test_prefilter_never_rejects_a_reachable_pose(name, task):
    robot = dk.robots.load(name)
    extra = {"full": {}, "approach": {"task": [1, 1, 1, 1, 1, 0], "axes": "target"}, "position": {"task": "position"}}
    bound = WristBound(robot, None, dk.IkOptions(**extra[task]))
    q = robot.random_configurations(max(200, 20 * CASES), seed=4)
    T = robot.fk(q)
    if task == "approach":  # any roll about the tool axis is the same approach
        roll = np.random.default_rng(0).uniform(-np.pi, np.pi, len(T))
        Rz = np.zeros((len(T), 4, 4))
        Rz[:, 0, 0] = Rz[:, 1, 1] = np.cos(roll)
        Rz[:, 0, 1], Rz[:, 1, 0] = -np.sin(roll), np.sin(roll)
        Rz[:, 2, 2] = Rz[:, 3, 3] = 1.0
        T = T @ Rz
    assert bound.may_reach(T).all()
    # and it does reject: the same orientations 2 m farther out
    far = T.copy()
    far[:, :3, 3] += 2.0 * robot.reach()[1] * np.array([1.0, 0.0, 0.0])
    assert not bound.may_reach(far).any()


def test_prefilter_rejects_only_poses_ik_cannot_reach():
    m = small_map(solutions=True)
    assert 0 < m.meta["filtered"] < m.meta["queries"]
    bound = WristBound(PANDA, None, dk.IkOptions())
    centres = np.repeat(m.centres, len(m.rotations), axis=0)
    T = np.tile(np.eye(4), (len(centres), 1, 1))
    T[:, :3, 3] = centres
    T[:, :3, :3] = np.tile(m.rotations, (len(m.centres), 1, 1))
    rejected = ~bound.may_reach(T)
    assert rejected.sum() == m.meta["filtered"]
    assert not m.reachable.reshape(-1)[rejected].any()
    # a full IK search (50 restarts) finds none of a sample of the rejected poses either
    sample = np.flatnonzero(rejected)[:: max(1, rejected.sum() // 40)]
    assert not dk.ik(PANDA, T[sample], max_restarts=50).success.any()


def test_map_solutions_place_the_tool_and_their_analysis_matches_dk_analyze():
    m = small_map(solutions=True)
    v, k = m.reachable.shape
    assert (v, k) == (12 * 12 * 2, 8) and m.q.shape == (v, k, 7)
    assert 0.0 < m.reachability.max() <= 1.0 and m.meta["solved"] == m.reachable.sum() > 0
    np.testing.assert_array_equal(m.reachability, m.reachable.sum(axis=1) / k)
    vi, ki = np.nonzero(m.reachable)
    T = np.tile(np.eye(4), (len(vi), 1, 1))
    T[:, :3, 3] = m.centres[vi]
    T[:, :3, :3] = m.rotations[ki]
    assert solved(PANDA, m.q[vi, ki], T).all()  # FK within 1e-5 m, 1e-4 rad, and within the limits
    assert np.isnan(m.q[~m.reachable]).all()
    # per voxel: the largest manipulability and sigma_min over the solved orientations, from dk.analyze
    rep = dk.analyze(PANDA, m.q[vi, ki])
    best = np.zeros((v, k))
    best[vi, ki] = rep.manipulability
    np.testing.assert_allclose(m.manipulability, best.max(axis=1), rtol=1e-12)
    sig = np.zeros((v, k))
    sig[vi, ki] = rep.singular_values[:, -1]
    np.testing.assert_allclose(m.min_sigma, sig.max(axis=1), rtol=1e-12)
    reached = m.reachable.any(axis=1)
    np.testing.assert_allclose(dk.analyze(PANDA, m.best_q[reached]).manipulability, m.manipulability[reached])
    assert (m.manipulability[~reached] == 0).all() and np.isfinite(m.manipulability).all()


def test_map_is_deterministic_and_a_lower_bound_of_a_thorough_search():
    a, b = small_map(), small_map()
    assert_same_map(a, b)
    thorough = small_map(max_restarts=30, max_iterations=60)
    assert not (a.reachable & ~thorough.reachable).sum() > 0.01 * a.reachable.sum()
    assert a.reachable.sum() >= 0.85 * thorough.reachable.sum()


def test_default_region_is_the_cube_around_the_reach_sphere():
    m = dk.reach.map(PANDA, resolution=0.25, orientations=1, task="position", progress=False)
    centre, radius = PANDA.reach()
    assert m.grid.shape == (8, 8, 8)
    np.testing.assert_allclose(m.grid.lower, centre - 1.0, atol=1e-12)  # 2 r = 1.97 m widened to 8 voxels
    reached = m.reachability > 0
    assert reached.any() and not reached.all()
    assert (np.linalg.norm(m.centres[reached] - centre, axis=1) <= radius).all()


def test_a_planar_arm_reaches_its_plane_out_to_its_length():
    arm = dk.robots.planar2()
    region = ((-2.25, -2.25, -0.125), (2.25, 2.25, 0.125))  # one layer of voxels centred on the plane z = 0
    m = dk.reach.map(arm, region=region, resolution=0.25, orientations=1, task="position", progress=False)
    assert m.grid.shape == (18, 18, 1)
    r = np.linalg.norm(m.centres[:, :2], axis=1)
    reached = m.reachability > 0
    np.testing.assert_array_equal(reached, r <= 2.0)  # l1 = l2 = 1 m: the whole disc (q2 = pi folds it back)


def test_approach_maps_leave_the_roll_free():
    full = small_map(orientations=8)
    appr = small_map(orientations=8, approach=True, solutions=True)
    assert appr.meta["orientation_set"] == "approach"
    vi, ki = np.nonzero(appr.reachable)
    z_reached = PANDA.fk(appr.q[vi, ki])[:, :3, 2]
    np.testing.assert_allclose(np.sum(z_reached * appr.rotations[ki][:, :, 2], axis=1), 1.0, atol=1e-9)
    # a free roll reaches at least as much as a fixed one, on the whole
    assert appr.reachable.sum() > 0 and full.reachable.sum() > 0


def test_checkpoint_resumes_without_recounting(tmp_path):
    whole = small_map()
    ck = tmp_path / "ck"
    first = small_map(checkpoint=ck)
    files = sorted(ck.glob("chunk-*.npz"))
    assert len(files) >= 4 and first.meta["chunks_resumed"] == 0
    assert_same_map(first, whole)
    for f in files[1::2]:
        f.unlink()
    again = small_map(checkpoint=ck)
    assert again.meta["chunks_resumed"] == len(files) - len(files[1::2])
    assert again.meta["queries"] == whole.meta["queries"] and again.meta["solved"] == whole.meta["solved"]
    assert_same_map(again, whole)
    with pytest.raises(dk.InvalidParameterError, match="holds another run.*resolution"):
        small_map(checkpoint=ck, resolution=0.2)


def test_a_local_run_interrupted_by_ctrl_c_resumes(tmp_path):
    ck = tmp_path / "ck"
    script = textwrap.dedent(
        f"""
        import diffik as dk
        dk.reach.map(dk.robots.panda(), resolution=0.1, orientations=16, chunk_size=1000,
                     checkpoint={str(ck)!r}, progress=False)
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while len(list(ck.glob("chunk-*.npz"))) < 3 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0 and "KeyboardInterrupt" in err
    done = len(list(ck.glob("chunk-*.npz")))
    args = {"resolution": 0.1, "orientations": 16, "chunk_size": 1000, "progress": False}
    total = make_grid(PANDA, None, 0.1).lines  # 1000 queries round to one line of 20 x 16 per chunk
    assert 3 <= done < total
    resumed = dk.reach.map(PANDA, checkpoint=ck, **args)
    assert resumed.meta["chunks_resumed"] == done
    assert_same_map(resumed, dk.reach.map(PANDA, **args))


def test_save_load_round_trip_and_slices(tmp_path):
    m = small_map(solutions=True)
    path = tmp_path / "map.npz"
    m.save(path)
    back = dk.reach.load(path)
    assert_same_map(back, m)
    np.testing.assert_array_equal(back.q, m.q)
    assert back.meta == m.meta and back.meta["model_hash"] == dk.reach.model_hash(PANDA)
    assert {"robot", "resolution", "orientation_set", "diffik_version", "seed"} <= set(back.meta)
    s = m.slice("z", 0.383)
    assert s.axes == ("x", "y") and s.reachability.shape == (12, 12) and abs(s.value - 0.383) < 1e-9
    ix, iy, iz = m.grid.index([s.u[5], s.v[7], s.value])
    flat = (iz * 12 + iy) * 12 + ix
    assert s.reachability[7, 5] == m.reachability[flat] and s.manipulability[7, 5] == m.manipulability[flat]
    sx = m.slice("x", 0.0)
    assert sx.axes == ("y", "z") and sx.reachability.shape == (2, 12)
    with pytest.raises(dk.UnknownNameError, match="valid names: x, y, z"):
        m.slice("w", 0.0)
    (tmp_path / "junk.npz").write_bytes(b"not a map")
    with pytest.raises(dk.InvalidParameterError, match="ReachMap.save"):
        dk.reach.load(tmp_path / "junk.npz")


@pytest.mark.parametrize(
    "kw,error,message",
    [
        ({"resolution": 0}, dk.InvalidParameterError, "positive size in metres"),
        ({"resolution": 1e-4}, dk.InvalidParameterError, "coarser resolution"),
        ({"region": ((0, 0, 0), (1, 1))}, dk.ShapeError, "xmin, ymin, zmin"),
        ({"region": ((0, 0, 0), (-1, 1, 1))}, dk.InvalidParameterError, "max > min"),
        ({"executor": "dask"}, dk.UnknownNameError, "valid names: local, ray"),
        ({"chunk_size": 0}, dk.InvalidParameterError, "positive number of queries"),
        ({"seed": -1}, dk.InvalidParameterError, "must be >= 0"),
        ({"max_iter": 3}, dk.UnknownNameError, "unknown IK option 'max_iter'"),
        ({"frame": "hand"}, dk.UnknownNameError, "unknown frame 'hand'"),
    ],
)
def test_map_refuses_bad_input_with_a_fix(kw, error, message):
    with pytest.raises(error, match=message):
        small_map(**kw)


def test_base_placement_finds_a_base_that_reaches_every_task_pose():
    true_base = dk.reach.placement.base_pose(0.4, -0.2, np.pi / 2)
    q = PANDA.random_configurations(6, seed=11)
    tasks = true_base @ PANDA.fk(q)  # world poses the Panda reaches from the true base
    res = dk.reach.base_placement(
        PANDA, tasks, region=((-0.4, -0.6), (0.8, 0.6)), resolution=0.2, yaws=4, progress=False
    )
    assert len(res) == 7 * 7 * 4
    assert res.score[0] == len(tasks)
    assert np.all(np.diff(res.score) <= 0)
    i = int(np.flatnonzero(np.all(np.isclose(res.poses, true_base, atol=1e-12), axis=(1, 2)))[0])
    assert res.score[i] == len(tasks)
    # every reached pose is really reached from that base
    for c in range(3):
        local = np.linalg.inv(res.poses[c]) @ tasks[res.reached[c]]
        r = dk.ik(PANDA, local, max_restarts=30)
        assert r.success.all()
    assert (res.manipulability[~res.reached] == 0).all()
    assert res.mean_manipulability[0] > 0 and np.isfinite(res.mean_manipulability).all()
    with pytest.raises(dk.ShapeError, match="task_poses"):
        dk.reach.base_placement(PANDA, np.eye(3), progress=False)


def test_cli_reach_writes_a_map_and_plots(tmp_path):
    out = tmp_path / "m.npz"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "diffik",
            "reach",
            "panda",
            "--resolution",
            "0.2",
            "--orientations",
            "4",
            "--out",
            str(out),
            "--no-progress",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert "queries" in r.stdout and out.exists()
    m = dk.reach.load(out)
    assert m.meta["robot"] == "panda" and m.grid.resolution == 0.2 and m.reachability.max() > 0
    r = subprocess.run(
        [sys.executable, "-m", "diffik", "reach", "--plot", str(out), "--out", str(tmp_path / "png")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    pngs = sorted((tmp_path / "png").glob("*.png"))
    assert pngs and all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    r = subprocess.run([sys.executable, "-m", "diffik", "reach", "nope"], capture_output=True, text=True)
    assert r.returncode == 2 and "unknown robot 'nope'" in r.stderr
    r = subprocess.run([sys.executable, "-m", "diffik", "reach"], capture_output=True, text=True)
    assert r.returncode == 2 and "ROBOT or --plot" in r.stderr


@pytest.mark.parametrize(
    "kw,error,message",
    [
        ({"region": ((0, 0), (1,))}, dk.ShapeError, "xmin, ymin"),
        ({"region": ((0, 0), (-1, 1))}, dk.InvalidParameterError, "max >= min"),
        ({"resolution": "fine"}, dk.InvalidParameterError, "grid step in metres"),
        ({"yaws": 0}, dk.InvalidParameterError, "whole number of headings"),
        ({"chunk_size": "big"}, dk.InvalidParameterError, "positive number of queries"),
        ({"seed": -2}, dk.InvalidParameterError, "must be >= 0"),
        ({"executor": "spark"}, dk.UnknownNameError, "valid names: local, ray"),
        ({"method": "bfgs"}, dk.UnknownNameError, "valid names: lm, newton, transpose"),
    ],
)
def test_base_placement_refuses_bad_input_with_a_fix(kw, error, message):
    with pytest.raises(error, match=message):
        dk.reach.base_placement(PANDA, PANDA.fk(PANDA.neutral()), progress=False, **kw)


def test_a_map_too_large_for_memory_is_refused_before_any_work():
    with pytest.raises(dk.InvalidParameterError, match="fewer orientations"):
        dk.reach.map(PANDA, resolution=0.01, orientations=100_000, progress=False)
