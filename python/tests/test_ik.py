"""Position IK from Python: round trips, limits, determinism, batches, masks, ik_all, bad input."""

from __future__ import annotations

import concurrent.futures
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import CASES, SEED

import diffik as dk
from diffik.ik import STATUSES, quaternion_matrix, rotation_angle, rpy_matrix, solved, target_pose

NAMES = dk.robots.names()


def _targets(robot, n, seed, frame=None):
    Q = robot.random_configurations(n, seed=seed)
    return Q, robot.fk(Q, frame=frame)


def _check_solution(robot, q, T, pos_tol=1e-5, rot_tol=1e-4, frame=None):
    F = robot.fk(q, frame=frame)
    assert np.linalg.norm(F[:3, 3] - T[:3, 3]) < pos_tol
    assert rotation_angle(F[:3, :3], T[:3, :3]) < rot_tol


def _inside(robot, q):
    q = np.asarray(q)
    lo, hi = robot.lower, robot.upper
    wraps = ~np.isfinite(lo) & ~np.isfinite(hi)
    ok = (q >= lo) & (q <= hi)
    # Continuous joints come back wrapped to [-pi, pi].
    ok &= ~wraps | ((q >= -np.pi) & (q <= np.pi))
    return bool(np.all(ok))


# --- round trips -------------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_round_trip_every_builtin(name):
    """FK -> IK from the neutral start. With the fixed seed set every target is solved (rate 100 %)."""
    robot = dk.robots.load(name)
    Q, T = _targets(robot, CASES, SEED + 11)
    solved_count = 0
    for k in range(CASES):
        res = dk.ik(robot, T[k], seed=k, max_time=None)
        assert np.all(np.isfinite(res.q))
        assert _inside(robot, res.q)
        if res.success:
            solved_count += 1
            assert res.status == "converged"
            assert res.position_error <= 1e-6 and res.rotation_error <= 1e-6
            _check_solution(robot, res.q, T[k])
    # All of the default 25 (and up to 199); at least 99.5 % of a larger set.
    assert solved_count >= CASES - CASES // 200, f"{name}: solved {solved_count} of {CASES}"


@pytest.mark.parametrize("name", NAMES)
def test_round_trip_random_starts(name):
    """TRAC-IK's protocol in small: random targets, separately drawn random starts. With the default 25
    cases every robot solves all but at most one (the UR5 misses one target next to its wrist
    singularity, q5 = -3e-4, by 2e-6 m); asserted: at least 95 %, and every reported success passes
    the independent check."""
    robot = dk.robots.load(name)
    _, T = _targets(robot, CASES, SEED + 12)
    Q0 = robot.random_configurations(CASES, seed=SEED + 13)
    res = dk.ik(robot, T, Q0, seed=5, max_time=None)
    assert res.success.mean() >= 0.95, res
    # Every reported success passes the independent check (1e-5 m, 1e-4 rad, within limits).
    assert np.all(solved(robot, res.q, T)[res.success])


def test_solutions_within_limits_even_when_unreachable():
    """Every returned q lies within the limits: reachable, unreachable and random-start cases."""
    for name in NAMES:
        robot = dk.robots.load(name)
        _, T = _targets(robot, CASES, SEED + 21)
        far = T.copy()
        far[:, :3, 3] *= 10.0  # mostly out of reach
        Q0 = robot.random_configurations(CASES, seed=SEED + 22)
        for batch in (T, far):
            res = dk.ik(robot, batch, Q0, max_time=0.002, max_restarts=3)
            assert res.q.shape == (CASES, robot.nq)
            assert np.all(np.isfinite(res.q))
            assert all(_inside(robot, q) for q in res.q), name


def test_continuous_joints_wrap():
    robot = dk.robots.planar2()
    target = robot.fk([3.0, 2.5])  # q1 + q2 beyond pi: the solver must wrap
    res = dk.ik(robot, target, [2.9, 2.9], max_time=None)
    assert res.success
    assert np.all(np.abs(res.q) <= np.pi)
    _check_solution(robot, res.q, target)


def test_unreachable_target_is_a_status_with_finite_q():
    robot = dk.robots.panda()
    target = np.eye(4)
    target[:3, 3] = [3.0, 0.0, 0.5]  # the Panda reaches about 0.86 m
    res = dk.ik(robot, target, max_time=0.002)
    assert res.success is False
    assert res.status in STATUSES and res.status != "converged"
    assert np.all(np.isfinite(res.q)) and robot.within_limits(res.q)
    assert np.isfinite(res.position_error) and res.position_error > 1.0
    assert np.isfinite(res.rotation_error)
    # The best q found points the arm at the target: it is nearer than the neutral pose.
    p_best = robot.fk(res.q)[:3, 3]
    p_neutral = robot.fk(robot.neutral())[:3, 3]
    assert np.linalg.norm(p_best - target[:3, 3]) < np.linalg.norm(p_neutral - target[:3, 3])


def test_modern_robotics_ikinbody_example():
    """Modern Robotics IKinBody docstring example (Lynch & Park, mr library): converges to (pi/2, 3, pi)
    within its tolerances eomg = 0.01 rad, ev = 0.001 m."""
    M = np.array([[-1, 0, 0, 0], [0, 1, 0, 6], [0, 0, -1, 2], [0, 0, 0, 1.0]])
    blist = np.array([[0, 0, -1, 2, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 1, 0, 0, 0.1]])
    robot = dk.from_screws(M, blist, body=True)
    T = np.array([[0, 1, 0, -5], [1, 0, 0, 4], [0, 0, -1, 1.6858], [0, 0, 0, 1.0]])
    res = dk.ik(robot, T, [1.5, 2.5, 3.0], position_tolerance=1e-3, rotation_tolerance=1e-2, max_restarts=0)
    assert res.success
    np.testing.assert_allclose(res.q, [np.pi / 2, 3.0, np.pi], atol=1e-3)


# --- determinism, batches ----------------------------------------------------------------------


def test_seed_determinism():
    robot = dk.robots.panda()
    _, T = _targets(robot, 8, SEED + 31)
    Q0 = robot.random_configurations(8, seed=SEED + 32)
    for k in range(8):
        a = dk.ik(robot, T[k], Q0[k], seed=7, max_time=None)
        b = dk.ik(robot, T[k], Q0[k], seed=7, max_time=None)
        assert np.array_equal(a.q, b.q)
        assert (a.status, a.iterations, a.restarts) == (b.status, b.iterations, b.restarts)


def test_restarts_depend_on_seed():
    """An unreachable target uses every restart: after q0, the first ten start from the model's pose
    library (nearest the target, whatever the seed), the later ones from random starts drawn from the
    seed. Without q0 the first attempt takes the first of the library's ten starts."""
    robot = dk.robots.panda()
    target = np.eye(4)
    target[:3, 3] = [2.0, 0.0, 0.5]
    for q0, library_only in ((robot.neutral(), 10), (None, 9)):
        a, b = (dk.ik(robot, target, q0, seed=s, max_restarts=library_only, max_time=None) for s in (1, 2))
        assert a.restarts == b.restarts == library_only
        assert np.array_equal(a.q, b.q) and a.iterations == b.iterations
        a, b = (dk.ik(robot, target, q0, seed=s, max_restarts=15, max_time=None) for s in (1, 2))
        assert a.restarts == b.restarts == 15
        assert not (np.array_equal(a.q, b.q) and a.iterations == b.iterations)


def test_batch_equals_singles():
    robot = dk.robots.ur5()
    n = max(CASES, 12)  # above the batch's parallel threshold
    _, T = _targets(robot, n, SEED + 41)
    Q0 = robot.random_configurations(n, seed=SEED + 42)
    batch = dk.ik(robot, T, Q0, seed=100, max_time=None)
    assert isinstance(batch, dk.IkBatchResult) and len(batch) == n
    assert batch.q.shape == (n, robot.nq) and batch.success.shape == (n,) and batch.success.dtype == bool
    assert isinstance(batch.status, list) and len(batch.status) == n
    assert batch.iterations.dtype == np.int64 and batch.elapsed.shape == (n,)
    for i in range(n):
        single = dk.ik(robot, T[i], Q0[i], seed=100 + i, max_time=None)
        assert np.array_equal(batch.q[i], single.q)
        assert batch.status[i] == single.status
        assert batch.iterations[i] == single.iterations
        item = batch[i]
        assert isinstance(item, dk.IkResult) and np.array_equal(item.q, single.q)
    assert np.array_equal(batch[-1].q, batch.q[n - 1])


def test_batch_shared_start_and_no_start():
    robot = dk.robots.iiwa14()
    _, T = _targets(robot, 10, SEED + 43)
    q0 = robot.random_configurations(1, seed=SEED + 44)[0]
    shared = dk.ik(robot, T, q0, max_time=None)
    for i in (0, 9):
        assert np.array_equal(shared.q[i], dk.ik(robot, T[i], q0, seed=i, max_time=None).q)
    none = dk.ik(robot, T, max_time=None)
    assert np.array_equal(none.q[3], dk.ik(robot, T[3], seed=3, max_time=None).q)


def test_batch_independent_of_thread_count():
    """Each item has its own seed, so one thread gives the same results as the pool."""
    code = (
        "import numpy as np, diffik as dk, sys;"
        "r = dk.robots.panda(); T = r.fk(r.random_configurations(64, seed=5));"
        "Q0 = r.random_configurations(64, seed=6);"
        "res = dk.ik(r, T, Q0, seed=3, max_time=None);"
        "sys.stdout.write(res.q.tobytes().hex())"
    )
    outs = []
    for threads in ("1", "2"):
        env = dict(os.environ, RAYON_NUM_THREADS=threads)
        outs.append(
            subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
        )
    assert outs[0] == outs[1] and len(outs[0]) == 64 * 7 * 16


@pytest.mark.parametrize("batched", [False, True])
def test_gil_is_released_during_solves(batched):
    """Another Python thread runs while a solve is in Rust. The switch interval is raised so that,
    were the GIL held, the main thread could not run at all during the call (a C loop that holds the
    GIL, ``sum(range(3_000_000))``, gives 0 here; a solve about a million)."""
    import threading

    robot = dk.robots.planar2()
    far = np.eye(4)
    far[0, 3] = 5.0  # unreachable: the solve runs until max_time
    target = np.stack([far, far]) if batched else far
    counter = [0]
    seen = {}

    def work():
        before = counter[0]
        dk.ik(robot, target, task="position", max_restarts=10**9, max_time=0.05)
        seen["during"] = counter[0] - before

    old = sys.getswitchinterval()
    sys.setswitchinterval(0.5)
    try:
        t = threading.Thread(target=work)
        t.start()
        while t.is_alive():
            counter[0] += 1
        t.join()
    finally:
        sys.setswitchinterval(old)
    assert seen["during"] > 1000


def test_empty_batch():
    robot = dk.robots.panda()
    res = dk.ik(robot, np.zeros((0, 4, 4)))
    assert len(res) == 0 and res.q.shape == (0, 7) and res.success.shape == (0,)


def test_result_object():
    robot = dk.robots.panda()
    T = robot.fk(robot.random_configurations(1, seed=SEED + 51)[0])
    res = dk.ik(robot, T, max_time=None)
    text = repr(res)
    assert text.startswith("IkResult(success=True, status='converged', q=[")
    assert "position_error=" in text and "elapsed=" in text
    assert isinstance(res.iterations, int) and isinstance(res.restarts, int)
    assert isinstance(res.elapsed, float) and 0 < res.elapsed < 1
    assert res.q is res.q  # cached, not rebuilt per access
    with pytest.raises(TypeError):
        len(res)
    with pytest.raises(TypeError):
        bool(res)
    batch = dk.ik(robot, np.stack([T, T]), max_time=None)
    assert isinstance(batch, dk.IkBatchResult)
    assert "batch of 2" in repr(batch) and "2/2" in repr(batch)
    with pytest.raises(IndexError, match="out of range"):
        batch[2]
    assert [r.success for r in batch] == [True, True]  # iteration through len and indexing
    assert isinstance(batch[-1], dk.IkResult) and isinstance(batch[-1].success, bool)
    assert batch.q.shape == (2, 7) and batch.success.dtype == bool and batch.iterations.dtype == np.int64


def test_result_repr_prints_numbers_as_python_does():
    robot = dk.robots.planar2()
    res = dk.ik(robot, robot.fk([0.0, 0.5]), [0.0, 0.5], task="position")
    text = repr(res)
    assert "-0.000000" not in text and "e0 " not in text, text
    assert "position_error=0.000e+00 m" in text, text


# --- IkOptions and IkSolver ------------------------------------------------------------------


def test_options_object_defaults_repr_and_replace():
    o = dk.IkOptions()
    assert o.method == "lm" and o.max_time is None and o.max_restarts == 100 and o.seed == 0
    assert o.max_iterations == 60 and o.stall_window == 2 and o.max_step == np.inf
    assert o.task == "full" and o.weights == (1.0,) * 6 and o.frame is None and o.axes == "base"
    text = repr(o)
    assert text.startswith("IkOptions(method='lm', frame=None, task='full'") and "max_time=None" in text
    # The method's defaults follow the method, unless set.
    t = o.replace(method="transpose")
    assert (t.max_iterations, t.max_step, t.stall_window) == (2000, 0.5, 0)
    t = dk.IkOptions(max_iterations=7, method="transpose")
    assert (t.max_iterations, t.max_step) == (7, 0.5)
    assert t.replace(method="lm").max_iterations == 7
    both = dk.IkOptions(tolerance=1e-8)
    assert both.position_tolerance == both.rotation_tolerance == 1e-8
    assert dk.IkOptions(task=[1, 1, 1, 0, 0, 2]).task == (1.0, 1.0, 1.0, 0.0, 0.0, 1.0)
    assert o.replace(seed=None).seed == 0 and o.replace(max_time=0.5).max_time == 0.5
    assert o.max_restarts == 100  # replace makes a copy
    with pytest.raises(AttributeError):
        o.seed = 3  # read-only


def test_options_are_checked_when_made():
    with pytest.raises(
        dk.UnknownNameError, match=r"unknown IK option 'max_iter'; valid names: method, .*tolerance"
    ) as e:
        dk.IkOptions(max_iter=3)
    assert "max_iterations" in e.value.available
    with pytest.raises(dk.InvalidParameterError, match="max_iterations"):
        dk.IkOptions(max_iterations=0)
    with pytest.raises(dk.InvalidParameterError, match="damping: expected a number, got str"):
        dk.IkOptions(damping="big")
    with pytest.raises(dk.InvalidParameterError, match="seed"):
        dk.IkOptions(seed=10**100)
    with pytest.raises(dk.InvalidParameterError, match="weights"):
        dk.IkOptions(weights=[0.0] * 6)
    with pytest.raises(dk.UnknownNameError, match="unknown IK option"):
        dk.ik(dk.robots.planar2(), np.eye(4), bogus=1)
    # The frame is a name, resolved against the robot of the solve.
    with pytest.raises(dk.UnknownNameError, match="unknown frame 'hand'"):
        dk.IkSolver(dk.robots.panda(), frame="hand")


def test_options_object_and_keywords_give_the_same_results():
    robot = dk.robots.panda()
    _, T = _targets(robot, 6, SEED + 61)
    Q0 = robot.random_configurations(6, seed=SEED + 62)
    opts = dk.IkOptions(seed=4, task=[1, 1, 1, 1, 1, 0], axes="target", max_restarts=20)
    a = dk.ik(robot, T, Q0, opts)
    b = dk.ik(robot, T, Q0, seed=4, task=[1, 1, 1, 1, 1, 0], axes="target", max_restarts=20)
    c = dk.ik(robot, T, Q0, opts.replace(seed=0), seed=4)  # overrides win over the options object
    assert np.array_equal(a.q, b.q) and np.array_equal(a.q, c.q)


def test_solver_equals_ik_and_keeps_its_options():
    robot = dk.robots.panda()
    _, T = _targets(robot, 8, SEED + 71)
    Q0 = robot.random_configurations(8, seed=SEED + 72)
    opts = dk.IkOptions(seed=2, max_restarts=30)
    solver = dk.IkSolver(robot, opts)
    assert solver.options is opts and solver.robot is robot
    assert repr(solver).startswith("IkSolver(robot='panda', options=IkOptions(method='lm'")
    for i in range(8):
        a, b = solver.solve(T[i], Q0[i]), dk.ik(robot, T[i], Q0[i], opts)
        assert isinstance(a, dk.IkResult) and np.array_equal(a.q, b.q) and a.status == b.status
        assert a.q.flags.writeable is False
    batch = solver.solve(T, Q0)
    assert isinstance(batch, dk.IkBatchResult)
    assert np.array_equal(batch.q, dk.ik(robot, T, Q0, opts).q)
    assert dk.IkSolver(robot, opts, seed=5).options.seed == 5
    assert dk.IkSolver(robot, frame="panda_link5").solve(robot.fk(Q0[0], frame="panda_link5"), Q0[1]).success
    # Bad input to one solve leaves the solver usable.
    with pytest.raises(dk.ShapeError):
        solver.solve(T[0], Q0[0][:3])
    assert solver.solve(T[0], Q0[0]).success


def test_solver_threads_share_one_solver_safely():
    robot = dk.robots.panda()
    _, T = _targets(robot, 16, SEED + 73)
    solver = dk.IkSolver(robot)
    expected = [dk.ik(robot, t).q for t in T]
    with concurrent.futures.ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda t: solver.solve(t).q, T))
    assert all(np.array_equal(a, b) for a, b in zip(got, expected, strict=True))


# --- options -----------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["lm", "newton"])
def test_methods_solve_panda(method):
    robot = dk.robots.panda()
    _, T = _targets(robot, 10, SEED + 61)
    res = dk.ik(robot, T, method=method, max_time=None)
    assert res.success.all(), res.status
    assert np.all(solved(robot, res.q, T))


def test_transpose_method_position_task():
    robot = dk.robots.planar2()
    target = robot.fk([0.7, 0.9])
    res = dk.ik(robot, target, [0.5, 0.5], method="transpose", task="position", tolerance=1e-5, max_time=None)
    assert res.success
    assert np.linalg.norm(robot.fk(res.q)[:3, 3] - target[:3, 3]) < 1e-5


def test_position_mask():
    robot = dk.robots.panda()
    _, T = _targets(robot, 5, SEED + 71)
    R = rpy_matrix(0.3, 2.0, -1.0)
    for k in range(5):
        target = T[k].copy()
        target[:3, :3] = R  # an orientation the position task must ignore
        res = dk.ik(robot, target, task="position", max_time=None)
        assert res.success and res.rotation_error == 0.0
        assert np.linalg.norm(robot.fk(res.q)[:3, 3] - target[:3, 3]) < 1e-6


def test_orientation_mask():
    robot = dk.robots.panda()
    _, T = _targets(robot, 5, SEED + 72)
    for k in range(5):
        target = T[k].copy()
        target[:3, 3] = [5.0, 5.0, 5.0]  # unreachable position, ignored
        res = dk.ik(robot, target, task="orientation", max_time=None)
        assert res.success and res.position_error == 0.0
        assert rotation_angle(robot.fk(res.q)[:3, :3], target[:3, :3]) < 1e-6


def test_five_axis_mask_in_target_axes():
    """Rotation about the tool z axis free: the tool axis and position match, the roll does not matter."""
    robot = dk.robots.panda()
    q = robot.random_configurations(1, seed=SEED + 73)[0]
    target = robot.fk(q)
    spun = target.copy()
    spun[:3, :3] = target[:3, :3] @ rpy_matrix(0.0, 0.0, 1.2)  # roll about the tool's own z
    res = dk.ik(robot, spun, task=[1, 1, 1, 1, 1, 0], axes="target", max_time=None)
    assert res.success
    F = robot.fk(res.q)
    np.testing.assert_allclose(F[:3, 3], target[:3, 3], atol=1e-6)
    np.testing.assert_allclose(F[:3, 2], target[:3, 2], atol=1e-5)


def test_weights_and_tolerance():
    robot = dk.robots.ur5()
    _, T = _targets(robot, 4, SEED + 74)
    weights = [1, 1, 1, 0.2, 0.2, 0.2]
    res = dk.ik(robot, T, weights=weights, tolerance=1e-9, max_time=None)
    assert res.success.all()
    assert np.all(res.position_error <= 1e-9) and np.all(res.rotation_error <= 1e-9)
    loose = dk.ik(robot, T, weights=weights, position_tolerance=1e-2, rotation_tolerance=1e-1, max_time=None)
    assert loose.success.all()
    assert np.all(loose.position_error <= 1e-2) and np.all(loose.rotation_error <= 1e-1)


def test_search_options_are_passed():
    robot = dk.robots.panda()
    _, T = _targets(robot, 6, SEED + 77)
    Q0 = robot.random_configurations(6, seed=SEED + 78)
    base = dk.ik(robot, T, Q0, max_time=None)
    plain = dk.ik(robot, T, Q0, stall_window=0, polish=False, limit_avoidance=0.0, max_time=None)
    assert plain.success.all() and base.success.all()
    # Switching the search aids off changes the path on at least one of these targets.
    assert not np.array_equal(base.iterations, plain.iterations)
    one = dk.ik(robot, T, Q0, max_iterations=1, max_restarts=0, max_time=None)
    assert np.all(one.iterations == 1) and not one.success.any()
    assert set(one.status) == {"max_iterations"}


def test_frame_option():
    robot = dk.robots.panda()
    q = robot.random_configurations(1, seed=SEED + 75)[0]
    target = robot.fk(q, frame="panda_link5")
    res = dk.ik(robot, target, frame="panda_link5", max_time=None)
    assert res.success
    _check_solution(robot, res.q, target, frame="panda_link5")


def test_prefer_nearest():
    robot = dk.robots.planar2()
    q_true = np.array([0.4, 1.1])
    target = robot.fk(q_true)
    # Start near the other (elbow-down) branch; the nearest solution is that branch.
    q0 = np.array([1.4, -1.0])
    res = dk.ik(robot, target, q0, task="position", prefer_nearest=True, max_time=None, max_restarts=20)
    assert res.success
    np.testing.assert_allclose(res.q, [1.5, -1.1], atol=1e-5)
    # prefer_nearest never returns a farther solution than the plain search.
    for k in range(CASES):
        rng = np.random.default_rng(SEED + k)
        q0 = rng.uniform(-np.pi, np.pi, 2)
        a = dk.ik(robot, target, q0, task="position", max_time=None)
        b = dk.ik(robot, target, q0, task="position", prefer_nearest=True, max_time=None)
        assert b.success
        da = np.abs((a.q - q0 + np.pi) % (2 * np.pi) - np.pi)
        db = np.abs((b.q - q0 + np.pi) % (2 * np.pi) - np.pi)
        assert np.linalg.norm(db) <= np.linalg.norm(da) + 1e-9


def test_inputs_as_lists_and_other_dtypes():
    robot = dk.robots.panda()
    q = robot.random_configurations(1, seed=SEED + 76)[0]
    target = robot.fk(q)
    a = dk.ik(robot, target.tolist(), robot.neutral().tolist(), max_time=None)
    strided = np.repeat(robot.neutral(), 2)[::2]  # a non-contiguous view
    b = dk.ik(robot, np.asfortranarray(target), strided, max_time=None)
    assert a.success and np.array_equal(a.q, b.q)
    c = dk.ik(robot, target, np.zeros(7, dtype=int) + robot.neutral().astype(int), max_time=None)
    assert c.success


def test_max_time_bounds_the_solve():
    robot = dk.robots.panda()
    target = np.eye(4)
    target[:3, 3] = [3.0, 0.0, 0.0]
    res = dk.ik(robot, target, max_time=0.001, max_restarts=10**6)
    assert res.status == "timeout" and not res.success
    assert res.elapsed < 0.5  # generous: a loaded machine may pause the thread


# --- ik_all ------------------------------------------------------------------------------------


def test_ik_all_planar2_two_analytic_solutions():
    l1, l2 = 1.0, 0.7
    robot = dk.robots.planar2(l1, l2)
    rng = np.random.default_rng(SEED + 81)
    for _ in range(CASES):
        q = np.array([rng.uniform(-3, 3), rng.uniform(0.2, 2.9) * rng.choice([-1, 1])])
        target = robot.fk(q)
        x, y = target[0, 3], target[1, 3]
        c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        expected = []
        for s in (1, -1):
            q2 = s * np.arccos(np.clip(c2, -1, 1))
            q1 = np.arctan2(y, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
            expected.append(np.array([(q1 + np.pi) % (2 * np.pi) - np.pi, q2]))
        sols = dk.ik_all(robot, target, task="position", max_time=None, max_restarts=30)
        assert len(sols) == 2
        for e in expected:
            d = [np.max(np.abs((s.q - e + np.pi) % (2 * np.pi) - np.pi)) for s in sols]
            assert min(d) < 1e-5, (q, e, [s.q for s in sols])


def test_ik_all_puma560_distinct_solutions():
    robot = dk.robots.puma560()
    q = np.array([0.3, -0.5, 0.4, 0.2, 0.7, -0.3])
    target = robot.fk(q)
    sols = dk.ik_all(robot, target, q, max_time=None, max_restarts=200)
    assert len(sols) >= 2
    np.testing.assert_allclose(sols[0].q, q, atol=1e-5)  # sorted by distance from q0
    for i, s in enumerate(sols):
        assert s.success and robot.within_limits(s.q)
        _check_solution(robot, s.q, target)
        for t in sols[:i]:
            assert np.max(np.abs(s.q - t.q)) >= 1e-3


def test_ik_all_puma560_eight_solutions_with_one_turn_limits():
    """The Robotics Toolbox's standard-DH PUMA 560 with every joint limited to [-pi, pi] (from_dh's
    default), where a generic pose has all eight arm / elbow / wrist solutions."""
    table = np.array(
        [
            [0.0, np.pi / 2, 0.67183, 0.0],
            [0.4318, 0.0, 0.0, 0.0],
            [0.0203, -np.pi / 2, 0.15005, 0.0],
            [0.0, np.pi / 2, 0.4318, 0.0],
            [0.0, -np.pi / 2, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0],
        ]
    )
    robot = dk.from_dh(table)
    q = np.array([0.3, 0.4, -0.6, 0.5, 0.7, 0.2])
    target = robot.fk(q)
    sols = dk.ik_all(robot, target, q, max_restarts=300, max_time=None)
    assert len(sols) == 8
    np.testing.assert_allclose(sols[0].q, q, atol=1e-6)
    for s in sols:
        _check_solution(robot, s.q, target, pos_tol=1e-6, rot_tol=1e-6)
    # Wrist flip pairs them: (q4 + pi, -q5, q6 + pi).
    for s in sols:
        f = s.q.copy()
        f[3], f[4], f[5] = f[3] + np.pi, -f[4], f[5] + np.pi
        gaps = [np.max(np.abs((t.q - f + np.pi) % (2 * np.pi) - np.pi)) for t in sols]
        assert min(gaps) < 1e-5


def test_ik_all_unreachable_is_empty():
    robot = dk.robots.planar2()
    target = np.eye(4)
    target[0, 3] = 5.0
    assert dk.ik_all(robot, target, task="position", max_restarts=5) == []


# --- bad input ---------------------------------------------------------------------------------


def _good(robot):
    return robot.fk(robot.neutral())


def test_non_finite_target():
    robot = dk.robots.panda()
    T = _good(robot)
    T[1, 3] = np.nan
    with pytest.raises(dk.NonFiniteError, match=r"target must be finite, got NaN at index 7"):
        dk.ik(robot, T)
    batch = np.stack([_good(robot)] * 4)
    batch[3, 0, 0] = np.inf
    with pytest.raises(dk.NonFiniteError, match=r"targets\[3\] must be finite, got inf at index 0"):
        dk.ik(robot, batch)


def test_non_orthonormal_rotation():
    robot = dk.robots.panda()
    T = _good(robot)
    T[:3, :3] *= 1.01
    with pytest.raises(dk.InvalidParameterError, match=r"invalid target: its rotation is not orthonormal"):
        dk.ik(robot, T)
    T = _good(robot)
    T[:3, 0] *= -1  # a reflection, det -1
    with pytest.raises(dk.InvalidParameterError, match="det R = -1"):
        dk.ik(robot, T)
    # Within the stated tolerance (1e-6) a rotation is accepted and made exact.
    T = _good(robot)
    T[:3, :3] *= 1 + 1e-8
    assert dk.ik(robot, T, max_time=None).success


def test_bad_bottom_row_and_shapes():
    robot = dk.robots.panda()
    T = _good(robot)
    T[3, 0] = 0.5
    with pytest.raises(dk.InvalidParameterError, match=r"bottom row \[0, 0, 0, 1\]"):
        dk.ik(robot, T)
    with pytest.raises(dk.ShapeError, match=r"expected target of shape \(4, 4\) or \(N, 4, 4\), got shape \(3, 4\)"):
        dk.ik(robot, np.eye(4)[:3])
    with pytest.raises(dk.ShapeError, match="one target of shape"):
        dk.ik_all(robot, np.stack([_good(robot)] * 2))


def test_wrong_q0_size():
    robot = dk.robots.panda()
    with pytest.raises(dk.ShapeError, match="expected 7 joint values in q0, got 6"):
        dk.ik(robot, _good(robot), np.zeros(6))
    batch = np.stack([_good(robot)] * 3)
    with pytest.raises(dk.ShapeError, match=r"expected q0 of shape \(7,\) or \(3, 7\), got shape \(2, 7\)"):
        dk.ik(robot, batch, np.zeros((2, 7)))
    with pytest.raises(dk.ShapeError, match=r"expected q0 of shape \(7,\), got shape \(1, 7\)"):
        dk.ik(robot, _good(robot), np.zeros((1, 7)))


def test_q0_outside_limits_or_non_finite():
    robot = dk.robots.panda()
    q0 = robot.neutral()
    q0[3] = 1.5  # panda_joint4 lies in [-3.0718, -0.0698]
    with pytest.raises(dk.InvalidParameterError, match=r"joint 4 'panda_joint4' is 1.5, outside its limits \[-3.0718"):
        dk.ik(robot, _good(robot), q0)
    q0 = robot.neutral()
    q0[2] = np.nan
    with pytest.raises(dk.NonFiniteError, match="panda_joint3"):
        dk.ik(robot, _good(robot), q0)
    # Up to 1e-4 outside a limit (an encoder reading) a start is clamped, not refused; beyond it the
    # error says by how much.
    q0 = robot.neutral()
    q0[0] = robot.upper[0] + 0.9e-4
    assert dk.ik(robot, _good(robot), q0, max_time=None).success
    q0[0] = robot.upper[0] + 2e-4
    with pytest.raises(
        dk.InvalidParameterError, match=r"outside its limits \[-2.8973, 2.8973\] by 2.00e-04; .*up to 0.0001 outside"
    ):
        dk.ik(robot, _good(robot), q0)
    Q0 = np.tile(robot.neutral(), (3, 1))
    Q0[2, 0] = 10.0
    with pytest.raises(dk.InvalidParameterError, match=r"q0\[2\]"):
        dk.ik(robot, np.stack([_good(robot)] * 3), Q0)


def test_unknown_names():
    robot = dk.robots.panda()
    with pytest.raises(dk.UnknownNameError, match=r"unknown frame 'hand'; valid names: .*panda_link8") as e:
        dk.ik(robot, _good(robot), frame="hand")
    assert e.value.name == "hand" and "panda_link8" in e.value.available
    with pytest.raises(dk.UnknownNameError, match=r"unknown IK method 'bfgs'; valid names: lm, newton, transpose"):
        dk.ik(robot, _good(robot), method="bfgs")
    with pytest.raises(dk.UnknownNameError, match=r"unknown task 'pos'; valid names: full, position, orientation"):
        dk.ik(robot, _good(robot), task="pos")
    with pytest.raises(dk.UnknownNameError, match=r"unknown task axes 'tip'; valid names: base, target"):
        dk.ik(robot, _good(robot), axes="tip")


def test_invalid_options():
    robot = dk.robots.panda()
    T = _good(robot)
    with pytest.raises(dk.InvalidParameterError, match="weight 2 is -1"):
        dk.ik(robot, T, weights=[1, 1, -1, 1, 1, 1])
    with pytest.raises(dk.InvalidParameterError, match="every weight is 0"):
        dk.ik(robot, T, task=[0, 0, 0, 0, 0, 0])
    with pytest.raises(dk.ShapeError, match=r"expected 6 weights values \[x, y, z, rx, ry, rz\], got 5"):
        dk.ik(robot, T, weights=[1, 1, 1, 1, 1])
    with pytest.raises(dk.NonFiniteError, match="weights must be finite"):
        dk.ik(robot, T, weights=[1, 1, 1, 1, 1, np.nan])
    with pytest.raises(dk.InvalidParameterError, match="invalid max_time: got -1"):
        dk.ik(robot, T, max_time=-1.0)
    with pytest.raises(dk.InvalidParameterError, match="invalid max_time"):
        dk.ik(robot, T, max_time=0.0)
    with pytest.raises(dk.InvalidParameterError, match="invalid max_iterations"):
        dk.ik(robot, T, max_iterations=0)
    with pytest.raises(dk.InvalidParameterError, match="invalid position_tolerance"):
        dk.ik(robot, T, position_tolerance=-1e-3)
    with pytest.raises(dk.InvalidParameterError, match="invalid stall_window: got 99; must be at most 8"):
        dk.ik(robot, T, stall_window=99)
    with pytest.raises(dk.InvalidParameterError, match="invalid stall_ratio"):
        dk.ik(robot, T, stall_ratio=0.0)
    with pytest.raises(dk.InvalidParameterError, match="invalid seed: got -1; must be >= 0"):
        dk.ik(robot, T, seed=-1)
    with pytest.raises(
        dk.InvalidParameterError, match="invalid max_restarts: got 1180591620717411303424; is too large"
    ):
        dk.ik(robot, T, max_restarts=2**70)
    # beyond any machine integer: still the same error, not an OverflowError
    with pytest.raises(dk.InvalidParameterError, match="invalid seed: got an integer beyond 128 bits"):
        dk.ik(robot, T, seed=10**100)
    with pytest.raises(dk.InvalidParameterError, match="invalid max_time: got 1e300"):
        dk.ik(robot, T, max_time=1e300)
    assert dk.ik(robot, T, seed=2**64 - 1, max_time=None).success  # the largest seed; a batch wraps past it
    assert dk.ik(robot, np.stack([T, T]), seed=2**64 - 1, max_time=None).success.all()
    with pytest.raises(dk.InvalidParameterError, match="invalid merge_tolerance"):
        dk.ik_all(robot, T, merge_tolerance=0.0)
    with pytest.raises(dk.InvalidParameterError, match="target must be an array of real numbers"):
        dk.ik(robot, "not a pose")


def test_errors_are_diffik_errors():
    robot = dk.robots.panda()
    T = _good(robot)
    T[0, 0] = np.nan
    with pytest.raises(dk.DiffikError):
        dk.ik(robot, T)
    with pytest.raises(ValueError):
        dk.ik(robot, _good(robot), np.zeros(3))


# --- helpers -----------------------------------------------------------------------------------


def test_target_pose_helpers_match_scipy():
    Rotation = pytest.importorskip("scipy.spatial.transform").Rotation
    rng = np.random.default_rng(SEED + 91)
    for _ in range(CASES):
        rpy = rng.uniform(-np.pi, np.pi, 3)
        np.testing.assert_allclose(rpy_matrix(*rpy), Rotation.from_euler("xyz", rpy).as_matrix(), atol=1e-12)
        quat = rng.normal(size=4)
        np.testing.assert_allclose(quaternion_matrix(*quat), Rotation.from_quat(quat).as_matrix(), atol=1e-12)
        T = target_pose([1, 2, 3], quat=quat)
        assert T[3, 3] == 1 and np.array_equal(T[:3, 3], [1, 2, 3])
        angle = rng.uniform(0, np.pi)
        axis = rng.normal(size=3)
        R = Rotation.from_rotvec(angle * axis / np.linalg.norm(axis)).as_matrix()
        assert abs(rotation_angle(np.eye(3), R) - angle) < 1e-9
    with pytest.raises(dk.InvalidParameterError, match="not both"):
        target_pose([0, 0, 0], rpy=[0, 0, 0], quat=[0, 0, 0, 1])
    with pytest.raises(dk.InvalidParameterError, match="finite and non-zero"):
        target_pose([0, 0, 0], quat=[0, 0, 0, 0])
    with pytest.raises(dk.ShapeError, match="expected 3 position values"):
        target_pose([0, 0])


def test_batch_in_chunks_equals_single_solves_and_names_the_bad_start():
    """Long batches run in chunks (Ctrl-C is checked between them); item i keeps seed + i."""
    robot = dk.robots.panda()
    Q = robot.random_configurations(2100, seed=4)
    T = robot.fk(Q)
    starts = robot.random_configurations(2100, seed=5)
    batch = dk.ik(robot, T, starts, max_time=None, seed=7)
    for i in (0, 2047, 2048, 2099):
        one = dk.ik(robot, T[i], starts[i], max_time=None, seed=7 + i)
        np.testing.assert_array_equal(batch.q[i], one.q)
    starts[2090, 0] = 10.0
    with pytest.raises(dk.InvalidParameterError, match=r"invalid q0\[2090\]: joint 1 'panda_joint1' is 10"):
        dk.ik(robot, T, starts)
