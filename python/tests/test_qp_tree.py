"""The QP controller on whole robots from Python: Talos on a free flyer (two hands, both feet fixed, the
centre of mass, a posture, position and velocity limits) stepped with ``robot.integrate``; one step against
clarabel solving the same QP built here from diffik's Jacobians (the CoM Jacobian checked against
Pinocchio's); the new tasks' rates against finite differences through ``integrate``; task handles'
targets; Baxter's two hands; Solo12's body over four point contacts; the errors."""

from __future__ import annotations

import numpy as np
import pytest
from _pin_pairs import urdf

import diffik as dk
from diffik.control import (
    QP,
    ComTask,
    FixedFrame,
    FrameTask,
    PositionLimit,
    PostureTask,
    RelativeFrameTask,
    SupportPolygonLimit,
    VelocityLimit,
)

DT = 0.01
FEET = ("left_sole_link", "right_sole_link")
HANDS = ("gripper_left_base_link", "gripper_right_base_link")


def talos() -> tuple[dk.Model, np.ndarray]:
    robot = dk.Model.from_urdf(urdf("talos"), floating_base="free")
    q = robot.neutral()
    q[2] = 1.02
    for side in ("left", "right"):
        for k, v in (("3", -0.411354), ("4", 0.859395), ("5", -0.448041)):
            q[robot.idx_q(f"leg_{side}_{k}_joint")] = v
    return robot, q


def one_value_joints(robot: dk.Model) -> list[str]:
    return [n for n in robot.joint_names if n != robot.joint_names[0]]


def arms_moved(robot: dk.Model, q: np.ndarray, rng: np.random.Generator, amplitude: float) -> np.ndarray:
    q = q.copy()
    lo, hi = robot.lower, robot.upper
    for name in one_value_joints(robot):
        if name.startswith("arm_"):
            i = robot.idx_q(name)
            q[i] = np.clip(q[i] + rng.uniform(-amplitude, amplitude), lo[i], hi[i])
    return q


def within_limits(robot: dk.Model, q: np.ndarray) -> bool:
    idx = [robot.idx_q(n) for n in one_value_joints(robot)]
    return bool(np.all(q[idx] >= robot.lower[idx] - 1e-12) and np.all(q[idx] <= robot.upper[idx] + 1e-12))


def talos_qp(robot, q0, targets, feedback=0.0):
    tasks = [
        FrameTask(HANDS[0], gain=2.0, target=targets[0]),
        FrameTask(HANDS[1], gain=2.0, target=targets[1]),
        ComTask(cost=10.0, gain=2.0),
        PostureTask(q0, cost=1e-3, gain=1.0),
    ]
    feet = [FixedFrame(f, gain=feedback) for f in FEET]
    return QP(robot, tasks=tasks, limits=[PositionLimit(0.5), VelocityLimit(), *feet]), tasks


def pose_error(goal: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """``[p_d - p; log(R_d R^T)]`` (world axes)."""
    return np.concatenate([goal[:3, 3] - pose[:3, 3], log_rotation(goal[:3, :3] @ pose[:3, :3].T)])


@pytest.mark.parametrize("feedback", [0.0, 0.5])
def test_talos_reaches_with_both_feet_fixed(feedback):
    """Without feedback each step's foot twist is zero (J v = 0), and the feet drift by the integration's
    second-order term; with it the twist is the feedback ``gain e / dt`` and the drift stays below 1e-6 m."""
    robot, q0 = talos()
    rng = np.random.default_rng(7)
    reach = arms_moved(robot, q0, rng, 0.4)
    targets = [robot.fk(reach, h) for h in HANDS]
    qp, _ = talos_qp(robot, q0, targets, feedback)
    q = q0.copy()
    feet0 = [robot.fk(q, f) for f in FEET]
    start = sum(np.linalg.norm(robot.fk(q, h)[:3, 3] - t[:3, 3]) for h, t in zip(HANDS, targets, strict=True))
    for step in range(200):
        v = qp.step(q, dt=DT)
        assert v.shape == (robot.nv,) and np.all(np.isfinite(v)), step
        for f, p0 in zip(FEET, feet0, strict=True):
            want = feedback * pose_error(p0, robot.fk(q, f)) / DT
            assert np.abs(robot.jacobian(q, f) @ v - want).max() <= 1e-9, (step, f)
        q = robot.integrate(q, v * DT)
        assert within_limits(robot, q), step
        assert abs(np.linalg.norm(q[3:7]) - 1.0) < 1e-12, step
    drift = max(np.linalg.norm(robot.fk(q, f)[:3, 3] - p[:3, 3]) for f, p in zip(FEET, feet0, strict=True))
    end = sum(np.linalg.norm(robot.fk(q, h)[:3, 3] - t[:3, 3]) for h, t in zip(HANDS, targets, strict=True))
    print(f"feedback {feedback}: foot drift {drift:.2e} m, hands {start:.4f} -> {end:.4f} m")
    if feedback > 0:
        assert drift < 1e-6, drift
    assert end < 0.2 * start, (start, end)


def log_rotation(r: np.ndarray) -> np.ndarray:
    angle = np.arccos(np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0))
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    return axis / 2.0 if angle < 1e-12 else axis * angle / (2.0 * np.sin(angle))


def test_one_step_equals_clarabel_on_the_same_qp():
    clarabel = pytest.importorskip("clarabel")
    sparse = pytest.importorskip("scipy.sparse")
    robot, q0 = talos()
    rng = np.random.default_rng(11)
    q = arms_moved(robot, q0, rng, 0.3)
    targets = [robot.fk(arms_moved(robot, q, rng, 0.3), h) for h in HANDS]
    c0 = robot.com(q) + np.array([0.01, -0.01, 0.0])
    gain, damping = 2.0, 1e-6
    tasks = [
        FrameTask(HANDS[0], gain=gain, target=targets[0]),
        FrameTask(HANDS[1], gain=gain, target=targets[1]),
        ComTask(cost=10.0, gain=2.0, target=c0),
        PostureTask(q0, cost=1e-3, gain=1.0),
    ]
    limits = [PositionLimit(0.5), VelocityLimit(), FixedFrame(FEET[0]), FixedFrame(FEET[1])]
    v_dk = QP(robot, tasks=tasks, limits=limits, damping=damping).step(q, dt=DT)
    # the same QP from diffik's Jacobians, built here
    rows, values = [], []
    for h, t in zip(HANDS, targets, strict=True):
        pose = robot.fk(q, h)
        e = np.concatenate([t[:3, 3] - pose[:3, 3], log_rotation(t[:3, :3] @ pose[:3, :3].T)])
        rows.append(robot.jacobian(q, h))
        values.append(gain * e)
    com, jc = robot.com_jacobian(q, with_com=True)
    rows.append(np.sqrt(10.0) * jc)
    values.append(np.sqrt(10.0) * 2.0 * (c0 - com))
    rows.append(np.sqrt(1e-3) * np.eye(robot.nv))
    values.append(np.sqrt(1e-3) * robot.difference(q, q0))
    a, b = np.vstack(rows), np.concatenate(values)
    lo, hi = -robot.velocity_limit, robot.velocity_limit.copy()
    for name in one_value_joints(robot):
        iq, iv = robot.idx_q(name), robot.idx_v(name)
        lo[iv] = max(lo[iv], 0.5 * (robot.lower[iq] - q[iq]) / DT)
        hi[iv] = min(hi[iv], 0.5 * (robot.upper[iq] - q[iq]) / DT)
    fixed = np.vstack([robot.jacobian(q, f) for f in FEET])
    n = robot.nv
    finite = np.isfinite(hi)
    box = np.vstack([np.eye(n)[finite], -np.eye(n)[np.isfinite(lo)]])
    rhs = np.concatenate([hi[finite], -lo[np.isfinite(lo)]])
    p = sparse.csc_matrix(2.0 * (a.T @ a + damping * np.eye(n)))
    big = sparse.csc_matrix(np.vstack([fixed, box]))
    cones = [clarabel.ZeroConeT(fixed.shape[0]), clarabel.NonnegativeConeT(box.shape[0])]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-12
    solution = clarabel.DefaultSolver(
        p, -2.0 * a.T @ b, big, np.concatenate([np.zeros(12), rhs]), cones, settings
    ).solve()
    v_ref = np.array(solution.x)
    assert np.abs(v_dk - v_ref).max() <= 1e-6 * (1.0 + np.abs(v_ref).max()), np.abs(v_dk - v_ref).max()


def test_the_com_jacobian_is_pinocchios():
    pin = pytest.importorskip("pinocchio")
    robot, q0 = talos()
    pm = pin.buildModelFromUrdf(urdf("talos"), pin.JointModelFreeFlyer())
    pd = pm.createData()
    q = arms_moved(robot, q0, np.random.default_rng(3), 0.5)
    # same joint order on Talos (no continuous joints): q carries over
    j_pin = pin.jacobianCenterOfMass(pm, pd, q)
    assert np.abs(robot.com_jacobian(q) - j_pin).max() <= 1e-10


def test_new_tasks_move_as_their_rows_say():
    robot, q0 = talos()
    rng = np.random.default_rng(5)
    q = arms_moved(robot, q0, rng, 0.5)
    q = robot.integrate(q, np.concatenate([rng.uniform(-0.3, 0.3, 6), np.zeros(robot.nv - 6)]))
    target = robot.com(q) + np.array([0.03, -0.02, 0.01])
    v = QP(robot, tasks=[ComTask(cost=1.0, gain=3.0, target=target)], limits=[], damping=1e-12).step(q, dt=DT)
    h = 1e-6
    fd = (robot.com(robot.integrate(q, v * h)) - robot.com(robot.integrate(q, -v * h))) / (2 * h)
    assert np.allclose(fd, 3.0 * (target - robot.com(q)), atol=1e-6)
    # the hand in the other hand's frame
    rel = lambda q: np.linalg.inv(robot.fk(q, HANDS[1])) @ robot.fk(q, HANDS[0])  # noqa: E731
    goal = rel(arms_moved(robot, q, rng, 0.2))
    task = RelativeFrameTask(HANDS[0], HANDS[1], gain=2.0, target=goal)
    v = QP(robot, tasks=[task], limits=[], damping=1e-12).step(q, dt=DT)
    plus, minus = rel(robot.integrate(q, v * h)), rel(robot.integrate(q, -v * h))
    now = rel(q)
    want = 2.0 * np.concatenate([goal[:3, 3] - now[:3, 3], log_rotation(goal[:3, :3] @ now[:3, :3].T)])
    got = np.concatenate(
        [(plus[:3, 3] - minus[:3, 3]) / (2 * h), log_rotation(plus[:3, :3] @ minus[:3, :3].T) / (2 * h)]
    )
    assert np.allclose(got, want, atol=1e-5)


def test_a_task_handle_retargets_every_qp_built_from_it():
    robot, q0 = talos()
    hand = FrameTask(HANDS[0], gain=2.0, target=robot.fk(q0, HANDS[0]))
    limits = [FixedFrame(FEET[0]), FixedFrame(FEET[1])]
    a, b = QP(robot, tasks=[hand], limits=limits), QP(robot, tasks=[hand], limits=limits)
    assert np.abs(a.step(q0, dt=DT)).max() < 1e-9  # at its target: still
    goal = robot.fk(q0, HANDS[0])
    goal[2, 3] += 0.05
    hand.set_target(goal)
    for qp in (a, b):
        v = qp.step(q0, dt=DT)
        assert robot.jacobian(q0, HANDS[0])[2] @ v > 0.05, "the hand rises toward the new target"
    # set_task_target by name, on one controller only
    com = ComTask(cost=1.0, gain=1.0)
    qp = QP(robot, tasks=[com, PostureTask(q0, cost=1e-6)], limits=limits)
    qp.step(q0, dt=DT)
    qp.set_task_target("com", robot.com(q0)[:2] + [0.02, 0.0])
    assert (robot.com_jacobian(q0) @ qp.step(q0, dt=DT))[0] > 0.01
    with pytest.raises(dk.InvalidParameterError, match="com, posture"):
        qp.set_task_target("nothing", np.eye(4))


def test_the_support_polygon_keeps_the_com_over_the_feet():
    robot, q0 = talos()
    far = robot.com(q0) + np.array([0.5, 0.0, 0.0])
    limits = [PositionLimit(), VelocityLimit(), FixedFrame(FEET[0]), FixedFrame(FEET[1])]
    limits.append(SupportPolygonLimit(list(FEET), margin=0.02))
    qp = QP(robot, tasks=[ComTask(cost=10.0, gain=5.0, target=far), PostureTask(q0)], limits=limits)
    front = max((robot.fk(q0, f) @ [0.05, 0.0, 0.0, 1.0])[0] for f in FEET)
    q, held = q0.copy(), False
    for _ in range(150):
        r = qp.solve(q, dt=DT)
        held |= any(kind == "support_polygon" for kind, _ in r.active)
        q = robot.integrate(q, r.q_dot * DT)
        assert robot.com(q)[0] <= front - 0.02 + 1e-4
    assert held


def test_baxter_two_hands():
    robot = dk.Model.from_urdf(urdf("baxter"))
    hands = ("left_gripper", "right_gripper")
    rng = np.random.default_rng(2)
    q0 = robot.neutral()
    goal = np.clip(q0 + rng.uniform(-0.4, 0.4, robot.nq), robot.lower, robot.upper)
    tasks = [FrameTask(h, gain=5.0, target=robot.fk(goal, h)) for h in hands] + [PostureTask(q0, cost=1e-4)]
    qp, q = QP(robot, tasks=tasks), q0.copy()
    for _ in range(300):
        q = robot.integrate(q, qp.step(q, dt=DT) * DT)
    for h in hands:
        assert np.linalg.norm(robot.fk(q, h)[:3, 3] - robot.fk(goal, h)[:3, 3]) < 1e-3


def test_solo12_body_over_four_point_contacts():
    robot = dk.Model.from_urdf(urdf("solo12"), floating_base="free")
    q0 = robot.neutral()
    q0[2] = 0.24
    for leg, s in (("FL", 1), ("FR", 1), ("HL", -1), ("HR", -1)):
        q0[robot.idx_q(f"{leg}_HFE")], q0[robot.idx_q(f"{leg}_KFE")] = 0.8 * s, -1.6 * s
    feet = ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"]
    target = robot.fk(q0, "base_link")
    target[:3, 3] += [0.03, -0.02, -0.03]
    tasks = [FrameTask("base_link", gain=2.0, target=target), PostureTask(q0, cost=1e-4)]
    limits = [PositionLimit(), VelocityLimit()] + [FixedFrame(f, mask="position", gain=0.5) for f in feet]
    qp, q = QP(robot, tasks=tasks, limits=limits), q0.copy()
    feet0 = [robot.fk(q0, f)[:3, 3] for f in feet]
    for _ in range(300):
        q = robot.integrate(q, qp.step(q, dt=DT) * DT)
    assert np.linalg.norm(robot.fk(q, "base_link")[:3, 3] - target[:3, 3]) < 1e-3
    assert max(np.linalg.norm(robot.fk(q, f)[:3, 3] - p) for f, p in zip(feet, feet0, strict=True)) < 1e-8


def test_errors_name_what_to_do():
    robot, q0 = talos()
    with pytest.raises(dk.UnknownNameError, match="left_sole_link"):
        QP(robot, tasks=[FrameTask(HANDS[0])], limits=[FixedFrame("left_sole")])
    with pytest.raises(dk.UnknownNameError, match="arm_left_1_joint"):
        QP(robot, tasks=[PostureTask(q0, joints=["arm_left_one"])])
    # a fixed frame that touches nothing is legal: it is held in the air
    qp = QP(
        robot,
        tasks=[FrameTask(HANDS[1], target=robot.fk(q0, HANDS[1]) @ np.diag([1, 1, 1, 1]))],
        limits=[FixedFrame(HANDS[0]), FixedFrame(FEET[0]), FixedFrame(FEET[1])],
    )
    assert qp.solve(q0, dt=DT).status == "ok"
    # the simple controllers and the MPC still refuse a floating base, pointing at the QP
    with pytest.raises(dk.InvalidParameterError, match="QP"):
        dk.control.CLIK(robot, HANDS[0])
    with pytest.raises(dk.InvalidParameterError, match="QP"):
        dk.control.MPC(robot, tasks=[FrameTask(HANDS[0])])
    # a posture subset of the legs only: the arms are free of it
    subset = QP(robot, tasks=[PostureTask(q0, cost=1.0, gain=1.0, joints=["leg_left_1_joint"])], limits=[])
    assert subset.step(q0, dt=DT).shape == (robot.nv,)


def test_a_batch_of_floating_base_robots_equals_single_controllers_stepped_alike():
    """q rows of nq (a quaternion each), rates of nv: N Talos robots stepped as a batch equal N single
    controllers stepped alike, to the bit, also after they have stepped (each keeps its own state)."""
    robot, q0 = talos()
    rng = np.random.default_rng(7)
    n = 5
    qs = np.array([arms_moved(robot, q0, rng, 0.2) for _ in range(n)])
    goal = robot.fk(q0, HANDS[0])
    goal[:3, 3] += [0.05, 0.0, 0.05]
    others = robot.fk(q0, HANDS[1])
    batch, _ = talos_qp(robot, q0, [goal, others])
    singles = [talos_qp(robot, q0, [goal, others])[0] for _ in range(n)]
    for _ in range(3):
        v = batch.step(qs, goal, dt=0.01)
        assert v.shape == (n, robot.nv) and np.isfinite(v).all()
        for r in range(n):
            np.testing.assert_array_equal(v[r], singles[r].step(qs[r], goal, dt=0.01))
        qs = np.array([robot.integrate(q, dq * 0.01) for q, dq in zip(qs, v, strict=True)])
    with pytest.raises(dk.ShapeError):
        batch.step(qs[:, :-1], goal, dt=0.01)
