"""The QP controller's answers on a whole robot against clarabel, step after step along a path: Talos on a
free flyer in its SRDF's ``half_sitting``, both feet fixed (equality rows), the centre of mass held, both
hands on targets moving along circles, a posture on the actuated joints, position and velocity limits.
Along the way some steps have joints at their limits and others none, so both the direct solve (the
equalities eliminated, the minimiser within every bound) and the QP over the free entries are taken;
each step's rates must equal clarabel's on the same QP built here from diffik's Jacobians."""

from __future__ import annotations

import pathlib
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from _pin_pairs import urdf

import diffik as dk
from diffik.control import QP, ComTask, FixedFrame, FrameTask, PositionLimit, PostureTask, VelocityLimit

DT = 0.01
FEET = ("left_sole_link", "right_sole_link")
HANDS = ("gripper_left_base_link", "gripper_right_base_link")
GAIN, COM_COST, COM_GAIN, POSTURE_COST, DAMPING = 5.0, 10.0, 2.0, 1e-3, 1e-6


def half_sitting(robot: dk.Model, path: str) -> np.ndarray:
    srdf = pathlib.Path(path).parents[1] / "srdf" / "talos.srdf"
    if not srdf.is_file():
        pytest.skip(f"{srdf} is not installed")
    q = robot.neutral()
    for joint in ET.parse(srdf).getroot().find("group_state[@name='half_sitting']").findall("joint"):
        values = [float(v) for v in joint.get("value").split()]
        a = robot.idx_q(joint.get("name"))
        q[a : a + len(values)] = values
    return q


def log_rotation(r: np.ndarray) -> np.ndarray:
    angle = np.arccos(np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0))
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    return axis / 2.0 if angle < 1e-12 else axis * angle / (2.0 * np.sin(angle))


def reference(clarabel, sparse, robot, q, q0, targets, com_target, actuated):
    """The step's QP built from diffik's kinematics, solved by clarabel: (v, joints at a bound)."""
    rows, values = [], []
    for h, t in zip(HANDS, targets, strict=True):
        pose = robot.fk(q, h)
        rows.append(robot.jacobian(q, h))
        values.append(GAIN * np.concatenate([t[:3, 3] - pose[:3, 3], log_rotation(t[:3, :3] @ pose[:3, :3].T)]))
    com, jc = robot.com_jacobian(q, with_com=True)
    rows.append(np.sqrt(COM_COST) * jc)
    values.append(np.sqrt(COM_COST) * COM_GAIN * (com_target - com))
    dofs = [robot.idx_v(n) for n in actuated]
    rows.append(np.sqrt(POSTURE_COST) * np.eye(robot.nv)[dofs])
    values.append(np.sqrt(POSTURE_COST) * robot.difference(q, q0)[dofs])
    a, b = np.vstack(rows), np.concatenate(values)
    n = robot.nv
    lo, hi = -robot.velocity_limit, robot.velocity_limit.copy()
    for name in actuated:
        iq, iv = robot.idx_q(name), robot.idx_v(name)
        lo[iv] = max(lo[iv], 0.5 * (robot.lower[iq] - q[iq]) / DT)
        hi[iv] = min(hi[iv], 0.5 * (robot.upper[iq] - q[iq]) / DT)
    fixed = np.vstack([robot.jacobian(q, f) for f in FEET])
    up, down = np.isfinite(hi), np.isfinite(lo)
    box = np.vstack([np.eye(n)[up], -np.eye(n)[down]])
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-12
    solution = clarabel.DefaultSolver(
        sparse.csc_matrix(a.T @ a + DAMPING * np.eye(n)),
        -a.T @ b,
        sparse.csc_matrix(np.vstack([fixed, box])),
        np.concatenate([np.zeros(fixed.shape[0]), hi[up], -lo[down]]),
        [clarabel.ZeroConeT(fixed.shape[0]), clarabel.NonnegativeConeT(box.shape[0])],
        settings,
    ).solve()
    v = np.array(solution.x)
    at_bound = int(np.sum(np.isclose(v, hi, rtol=0, atol=1e-7) | np.isclose(v, lo, rtol=0, atol=1e-7)))
    return v, at_bound


def test_every_step_along_a_path_equals_clarabel():
    clarabel = pytest.importorskip("clarabel")
    sparse = pytest.importorskip("scipy.sparse")
    path = urdf("talos")
    robot = dk.Model.from_urdf(path, floating_base="free")
    q0 = half_sitting(robot, path)
    actuated = [n for n in robot.joint_names if n != robot.joint_names[0]]
    start = [robot.fk(q0, h) for h in HANDS]
    com_target = robot.com(q0)
    hands = [FrameTask(h, gain=GAIN, target=T) for h, T in zip(HANDS, start, strict=True)]
    tasks = [
        *hands,
        ComTask(cost=COM_COST, gain=COM_GAIN, target=com_target),
        PostureTask(q0, cost=POSTURE_COST, gain=1.0, joints=actuated),
    ]
    limits = [PositionLimit(0.5), VelocityLimit(), FixedFrame(FEET[0]), FixedFrame(FEET[1])]
    qp = QP(robot, tasks=tasks, limits=limits, damping=DAMPING)
    steps, q, worst, constrained, free = 150, q0.copy(), 0.0, 0, 0
    for k in range(steps):
        a = 2 * np.pi * k / steps
        targets = []
        for T0 in start:
            T = T0.copy()
            T[:3, 3] += [0.05 + 0.08 * (np.cos(a) - 1.0), 0.0, 0.03 + 0.08 * np.sin(a)]
            targets.append(T)
        for task, T in zip(hands, targets, strict=True):
            task.set_target(T)
        r = qp.solve(q, dt=DT)
        assert r.status == "ok", (k, r.status)
        v_ref, at_bound = reference(clarabel, sparse, robot, q, q0, targets, com_target, actuated)
        worst = max(worst, np.abs(r.q_dot - v_ref).max() / (1.0 + np.abs(v_ref).max()))
        assert np.abs(r.q_dot - v_ref).max() <= 1e-6 * (1.0 + np.abs(v_ref).max()), (k, at_bound)
        constrained += at_bound > 0
        free += at_bound == 0
        q = robot.integrate(q, r.q_dot * DT)
    print(f"largest difference {worst:.1e}; {constrained} steps with a joint at a bound, {free} without")
    assert constrained >= 10 and free >= 10, (constrained, free)
