"""dk.control.TaskPriority is strict: a lower level never changes a higher level's task velocity, whether it
depends on the higher ones (a frame rigid on the same link, copies of one task), nearly depends on them (a
frame 1e-9 m from the first) or not; against the textbook recursion in the scaled coordinates of the weighted
inverse, computed here with numpy."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CASES, SEED

import diffik as dk

C = dk.control
Q = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
DT = 0.01
INF = np.full(7, np.inf)
WEIGHTS = np.array([1.0, 2.0, 0.5, 4.0, 1.0, 3.0, 0.7])
INVERSES = ["pinv", "dls", "adaptive", "selective", "weighted"]
MASKS = {"pose": (1.0, 1.0), "position": (1.0, 0.0), "orientation": (0.0, 1.0)}


@pytest.fixture(scope="module")
def panda() -> dk.Model:
    """The Panda with a frame ``near`` 1e-9 m from ``panda_link8``, rigid on the same link."""
    offset = np.eye(4)
    offset[0, 3] = 1e-9
    return dk.robots.panda().with_tool(offset, name="near").with_tip("panda_link8")


def options(inverse: str) -> dict:
    return {"inverse": inverse, "joint_weights": WEIGHTS if inverse == "weighted" else None}


def task(frame: str, mask: str = "pose", gain: float = 5.0) -> C.FrameTask:
    p, o = MASKS[mask]
    return C.FrameTask(frame, position_cost=p, orientation_cost=o, gain=gain)


def rows(robot: dk.Model, q: np.ndarray, frame: str, mask: str) -> np.ndarray:
    J = robot.jacobian(q, frame=frame)
    return {"pose": J, "position": J[:3], "orientation": J[3:]}[mask]


def moved(robot: dk.Model, q: np.ndarray, frame: str, dz: float) -> np.ndarray:
    T = robot.fk(q, frame=frame).copy()
    T[2, 3] += dz
    return T


def solve(robot, tasks, inverse, targets, limits=INF) -> np.ndarray:
    """Rates of a TaskPriority over ``tasks``; ``targets`` are the poses of tasks 1.. (task 0's is ``top``)."""
    c = C.TaskPriority(robot, tasks, velocity_limits=limits, **options(inverse))
    for k, T in enumerate(targets[1:], start=1):
        c.set_task_target(k, T)
    q_dot = c.solve(Q, targets[0], dt=DT).q_dot
    assert np.isfinite(q_dot).all()
    return q_dot


def top_deviation(robot, top, top_mask, lower, inverse) -> tuple[float, float]:
    """The top task's velocity change when the tasks ``lower`` ([(FrameTask, target)]) go below it."""
    T = robot.fk(Q)
    T[0, 3] += 0.05
    alone = solve(robot, [top], inverse, [T])
    both = solve(robot, [top] + [t for t, _ in lower], inverse, [T] + [p for _, p in lower])
    J = rows(robot, Q, "panda_link8", top_mask)
    return float(np.abs(J @ both - J @ alone).max()), float(np.abs(both).max())


@pytest.mark.parametrize("inverse", INVERSES)
def test_the_top_level_is_the_single_task_controller(panda, inverse):
    T = panda.fk(Q)
    T[0, 3] += 0.05
    single = C.CLIK(panda, gain=5.0, velocity_limits=INF, **options(inverse)).step(Q, T, dt=DT)
    got = solve(panda, [task("panda_link8")], inverse, [T])
    J = panda.jacobian(Q)
    np.testing.assert_allclose(J @ got, J @ single, atol=1e-9)
    np.testing.assert_allclose(got, single, atol=1e-8)


@pytest.mark.parametrize("inverse", INVERSES)
@pytest.mark.parametrize("frame", ["panda_hand", "near"])
def test_a_dependent_lower_task_leaves_the_top_task_alone(panda, inverse, frame):
    # the hand (and `near`) are rigid on link 8: the lower task is all in the top task's directions
    lower = [(task(frame), moved(panda, Q, frame, -0.02))]
    dev, rate = top_deviation(panda, task("panda_link8"), "pose", lower, inverse)
    assert dev < 1e-9
    assert rate < 10.0


@pytest.mark.parametrize("inverse", INVERSES)
@pytest.mark.parametrize("copies", [2, 3, 50])
def test_copies_of_the_top_task_change_nothing(panda, inverse, copies):
    T = panda.fk(Q)
    T[0, 3] += 0.05
    lower = [(task("panda_link8"), T)] * (copies - 1)
    dev, _ = top_deviation(panda, task("panda_link8"), "pose", lower, inverse)
    assert dev < 1e-9


@pytest.mark.parametrize("inverse", INVERSES)
@pytest.mark.parametrize("mask", ["position", "pose"])
def test_a_nearly_dependent_lower_task_leaves_the_top_task_alone(panda, inverse, mask):
    # link 8's position first: the frame 1e-9 m away differs from it only by turning link 8 about it
    lower = [(task("near", mask), moved(panda, Q, "near", -0.02))]
    dev, rate = top_deviation(panda, task("panda_link8", "position"), "position", lower, inverse)
    # undamped, the 1e-9 directions are solved at rates of 1e8: the top task holds to their rounding
    assert dev < 1e-9 + 1e-15 * rate
    if inverse in ("dls", "adaptive", "selective"):
        assert rate < 10.0


def test_the_reproducers_of_a_leaking_priority(panda):
    T2 = panda.fk(Q).copy()
    T2[0, 3] += 0.05
    J = panda.jacobian(Q)
    want = J @ C.TaskPriority(panda, [C.FrameTask()], inverse="pinv").solve(Q, T2, dt=DT).q_dot
    c = C.TaskPriority(panda, [C.FrameTask(), C.FrameTask("panda_hand")], inverse="pinv")
    c.set_task_target(1, moved(panda, Q, "panda_hand", -0.02))
    r = c.solve(Q, T2, dt=DT)
    np.testing.assert_allclose(J @ r.q_dot, want, atol=1e-9)
    assert np.abs(r.q_dot).max() < 10.0
    want = J @ C.TaskPriority(panda, [C.FrameTask()], velocity_limits=INF).solve(Q, T2, dt=DT).q_dot
    for copies in (3, 50):
        got = J @ C.TaskPriority(panda, [C.FrameTask()] * copies, velocity_limits=INF).solve(Q, T2, dt=DT).q_dot
        np.testing.assert_allclose(got, want, atol=1e-9)


@pytest.mark.parametrize("inverse", INVERSES)
def test_speed_limits_scale_every_level_alike(panda, inverse):
    T = panda.fk(Q)
    T[0, 3] += 0.05
    tasks = [task("panda_link8"), task("panda_link4", "position")]
    targets = [T, moved(panda, Q, "panda_link4", 0.3)]
    free = solve(panda, tasks, inverse, targets)
    c = C.TaskPriority(panda, tasks, velocity_limits=np.full(7, 0.1), **options(inverse))
    c.set_task_target(1, targets[1])
    r = c.solve(Q, T, dt=DT)
    assert r.status == "scaled" and r.scale < 1.0 and np.abs(r.q_dot).max() <= 0.1 + 1e-15
    for frame, mask in [("panda_link8", "pose"), ("panda_link4", "position")]:
        J = rows(panda, Q, frame, mask)
        np.testing.assert_allclose(J @ r.q_dot, r.scale * (J @ free), atol=1e-9)


def reference(jacobians, velocities, w, rcond=1e-10) -> np.ndarray:
    """The textbook recursion in x = W^(1/2) q_dot: ``x += A^+ (v - Jt x)``, ``P -= A^+ A`` with
    ``Jt = J W^(-1/2)``, ``A = Jt P``, and singular values of A below ``rcond sigma_max(Jt)`` cut."""
    s = 1.0 / np.sqrt(w)
    n = len(w)
    P, x = np.eye(n), np.zeros(n)
    for J, v in zip(jacobians, velocities, strict=True):
        Jt = J * s
        A = Jt @ P
        cut = rcond * np.linalg.svd(Jt, compute_uv=False).max()
        sa = np.linalg.svd(A, compute_uv=False).max()
        A_pinv = np.linalg.pinv(A, rtol=cut / sa) if sa > cut else np.zeros((n, len(v)))
        x = x + A_pinv @ (v - Jt @ x)
        P = P - A_pinv @ A
    return s * x


def test_random_chains_match_the_textbook_recursion_and_keep_every_level(panda):
    rng = np.random.default_rng(SEED + 41)
    # no `near`: with it, chains hold 1e-9 singular values (tested above), too ill-conditioned to compare
    frames = ["panda_link8", "panda_link4", "panda_link6", "panda_hand", "panda_link3"]
    worst = 0.0
    for case in range(CASES):
        q = panda.random_configurations(1, seed=int(rng.integers(1 << 31)))[0]
        count = int(rng.integers(2, 6))
        picks = [(str(rng.choice(frames)), str(rng.choice(list(MASKS)))) for _ in range(count)]
        twists = rng.uniform(-1, 1, (count, 6))
        weighted = case % 2 == 1
        w = rng.uniform(0.2, 5.0, 7) if weighted else np.ones(7)
        kwargs = {"inverse": "weighted", "joint_weights": w} if weighted else {"inverse": "pinv"}
        jacobians = [rows(panda, q, f, m) for f, m in picks]
        sel = {"pose": slice(0, 6), "position": slice(0, 3), "orientation": slice(3, 6)}
        velocities = [t[sel[m]] for t, (_, m) in zip(twists, picks, strict=True)]
        seen = []
        for levels in range(1, count + 1):
            # open loop (gain 0): each task's velocity is its target twist
            c = C.TaskPriority(panda, [task(f, m, gain=0.0) for f, m in picks[:levels]], velocity_limits=INF, **kwargs)
            for k in range(1, levels):
                c.set_task_target(k, np.eye(4), twists[k])
            got = c.solve(q, np.eye(4), twists[0], dt=DT).q_dot
            assert np.isfinite(got).all()
            want = reference(jacobians[:levels], velocities[:levels], w)
            size = 1.0 + np.abs(want).max()
            # the levels above keep the velocities they had alone
            for k, v in enumerate(seen):
                assert np.abs(jacobians[k] @ got - v).max() < 1e-9 * size, (case, k, levels)
            err = np.abs(got - want).max() / size
            worst = max(worst, err)
            assert err < 1e-6, (case, levels, picks, got, want)
            seen.append(jacobians[levels - 1] @ got)
    print(f"rates within {worst:.1e} of the numpy reference (relative)")


def three_sliders() -> dk.Model:
    """Three prismatic joints whose world x and y rows are [1, 1, 0] / sqrt 2 and [1, 0, 0] / sqrt 2."""
    b = dk.ModelBuilder("sliders", "base")
    h = np.sqrt(0.5)
    parent = "base"
    for i, axis in enumerate([(h, h, 0), (h, 0, h), (0, 0, 1)]):
        b.joint(f"j{i}", "prismatic", parent, f"l{i}", axis=axis, lower=-1, upper=1)
        parent = f"l{i}"
    return b.build(parent)


def test_the_weighted_inverse_projects_in_its_own_metric():
    # J1 = [1, 1, 0] / sqrt 2 held still, J2 = [1, 0, 0] / sqrt 2 at 1 / sqrt 2, w = [1, 4, 1]:
    # in x = W^(1/2) q_dot the recursion gives q_dot = [1, -1, 0] (an unweighted projector gave [1.6, -0.4, 0])
    robot = three_sliders()
    x = C.FrameTask(position_cost=[1, 0, 0], orientation_cost=0.0, gain=0.0)
    y = C.FrameTask(position_cost=[0, 1, 0], orientation_cost=0.0, gain=0.0)
    c = C.TaskPriority(
        robot, [x, y], inverse="weighted", joint_weights=[1.0, 4.0, 1.0], velocity_limits=np.full(3, np.inf)
    )
    c.set_task_target(1, np.eye(4), [0, np.sqrt(0.5), 0, 0, 0, 0])
    q_dot = c.solve(np.zeros(3), np.eye(4), dt=DT).q_dot
    np.testing.assert_allclose(q_dot, [1.0, -1.0, 0.0], atol=1e-12)
    J = robot.jacobian(np.zeros(3))
    np.testing.assert_allclose(J[:2] @ q_dot, [0.0, np.sqrt(0.5)], atol=1e-12)
