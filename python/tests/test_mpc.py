"""dk.control.MPC from Python: it drives the tip to a target, its plan keeps the limits at every step,
it previews a trajectory through ``track``, refining converges, batches equal single steps, and bad
options are refused by name."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ball_scene

import diffik as dk

DT = 0.01
Q0 = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.78])


@pytest.fixture(scope="module")
def panda() -> dk.Model:
    return dk.robots.panda()


def test_reaches_a_target_within_the_limits(panda: dk.Model) -> None:
    amax = 20.0
    limits = [dk.control.PositionLimit(), dk.control.VelocityLimit(), dk.control.AccelerationLimit([amax] * 7)]
    mpc = dk.control.MPC(panda, limits=limits, horizon=10)
    target = panda.fk(Q0)
    target[:3, 3] += [0.05, 0.03, -0.02]
    q, prev = Q0.copy(), np.zeros(7)
    for _ in range(60):
        r = mpc.solve(q, target, dt=DT)
        assert r.status == "ok"
        plan = mpc.plan
        assert plan.q.shape == (11, 7) and plan.u.shape == (10, 7) and plan.tip.shape == (11, 3)
        np.testing.assert_allclose(plan.q[0], q)
        u = np.vstack([prev, plan.u])
        assert np.all(np.abs(np.diff(u, axis=0)) <= amax * DT * (1 + 1e-9) + 1e-12)
        assert np.all(np.abs(plan.u) <= panda.velocity_limit * (1 + 1e-9))
        assert np.all(plan.q >= panda.lower - 1e-9) and np.all(plan.q <= panda.upper + 1e-9)
        np.testing.assert_allclose(plan.tip[0], panda.fk(q)[:3, 3], atol=1e-12)
        prev = r.q_dot
        q = q + DT * r.q_dot
    assert np.linalg.norm(panda.fk(q)[:3, 3] - target[:3, 3]) < 1e-4


def test_the_band_and_dense_solvers_agree(panda: dk.Model) -> None:
    # the same QP in two formulations: predicted configurations on the band interior point, condensed
    # rates on the dense active set; stepped together along a loop, their plans agree
    limits = [dk.control.PositionLimit(), dk.control.VelocityLimit(), dk.control.AccelerationLimit([20.0] * 7)]
    band = dk.control.MPC(panda, limits=limits, horizon=15)
    dense = dk.control.MPC(panda, limits=limits, horizon=15, solver="dense")
    target = panda.fk(Q0)
    target[:3, 3] += [0.1, -0.05, 0.05]
    q = Q0.copy()
    for _ in range(30):
        rb, rd = band.solve(q, target, dt=DT), dense.solve(q, target, dt=DT)
        assert rb.status == rd.status == "ok"
        ub, ud = band.plan.u, dense.plan.u
        np.testing.assert_allclose(ub, ud, rtol=0, atol=1e-6 * max(1e-3, np.abs(ud).max()))
        q = q + DT * rb.q_dot


def test_a_clearance_cost_keeps_the_tool_farther_from_a_ball(panda: dk.Model) -> None:
    # a ball 6 cm above the middle of a 0.3 m move: with the clearance cost the tool keeps farther from
    # it on average (an independent distance query at every reached q; both keep the safety distance),
    # and the band and dense forms still pose the same problem
    start = panda.fk(Q0)
    target = start.copy()
    target[:3, 3] += [0.0, 0.3, 0.0]
    cm, clearance = ball_scene(panda, start[:3, 3] + [0.0, 0.15, 0.06], 0.04)
    limits = [dk.control.PositionLimit(), dk.control.VelocityLimit(), dk.control.CollisionLimit(cm, 0.1, 0.02, 0.5)]
    closest = {}
    for cost in [0.0, 0.3]:
        band = dk.control.MPC(panda, limits=limits, horizon=15, clearance_cost=cost, solver="banded")
        # the first step, from the same (resting) linearisation point: the same QP in both forms
        dense = dk.control.MPC(panda, limits=limits, horizon=15, clearance_cost=cost, solver="dense")
        rd = dense.solve(Q0, target, dt=DT)
        q, d = Q0.copy(), []
        for step in range(60):
            rb = band.solve(q, target, dt=DT)
            assert rb.status == "ok"
            if step == 0:
                # the dense plan is feasible for the band QP and as good by its objective: the same problem
                # (the far steps' rates are weakly determined, so the plans are compared by the objective)
                assert rd.status == "ok"
                qp = band.last_qp()
                assert qp is not None
                zd, zb = dense.plan.q[1:].ravel(), qp["z"]
                assert np.all(qp["A"] @ zd <= qp["u"] + 1e-9) and np.all(qp["A"] @ zd >= qp["l"] - 1e-9)

                def f(x: np.ndarray, qp: dict = qp) -> float:
                    return 0.5 * x @ qp["P"] @ x + qp["q"] @ x

                assert abs(f(zd) - f(zb)) <= 1e-9 * (1 + abs(f(zb))), (cost, f(zd), f(zb))
            q = q + DT * rb.q_dot
            d.append(clearance(q))
        closest[cost] = (min(d), float(np.mean(d)))
    assert min(closest[0.0][0], closest[0.3][0]) >= 0.02 - 1e-3, closest
    assert closest[0.3][1] > closest[0.0][1] + 0.01, closest


def test_the_horizon_qp_matches_clarabel(panda: dk.Model) -> None:
    # the band solver's answer against an independent interior-point solve of the exported QP
    import clarabel
    from scipy import sparse

    limits = [dk.control.PositionLimit(), dk.control.VelocityLimit(), dk.control.AccelerationLimit([20.0] * 7)]
    mpc = dk.control.MPC(panda, limits=limits, horizon=12)
    assert dk.control.MPC(panda, solver="dense").last_qp() is None
    target = panda.fk(Q0)
    target[:3, 3] += [0.1, 0.05, -0.05]
    q = Q0.copy()
    for step in range(20):
        r = mpc.solve(q, target, dt=DT)
        qp = mpc.last_qp()
        assert qp is not None and qp["P"].shape == (84, 84) and qp["A"].shape[1] == 84
        A, lower, upper = qp["A"], qp["l"], qp["u"]
        up, lo = np.isfinite(upper), np.isfinite(lower)
        G = sparse.csc_matrix(np.vstack([A[up], -A[lo]]))
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-12
        P = sparse.triu(sparse.csc_matrix(qp["P"])).tocsc()
        cones = [clarabel.NonnegativeConeT(G.shape[0])]
        solution = clarabel.DefaultSolver(P, qp["q"], G, np.r_[upper[up], -lower[lo]], cones, settings).solve()
        assert str(solution.status) == "Solved"
        z = np.array(solution.x)
        # the plan's configurations are the QP's variables
        np.testing.assert_allclose(qp["z"], mpc.plan.q[1:].ravel(), atol=1e-12)
        assert np.all(A @ qp["z"] <= upper + 1e-12) and np.all(A @ qp["z"] >= lower - 1e-12)

        def f(x: np.ndarray, qp: dict = qp) -> float:
            return 0.5 * x @ qp["P"] @ x + qp["q"] @ x

        # no worse than clarabel's objective, and as close to its point as strong convexity
        # (|z - z*|^2 <= 2 (f(z) - f(z*)) / lambda_min(P)) allows at clarabel's own gap
        gap = f(z) - f(qp["z"])
        assert gap >= -1e-10 * (1 + abs(f(z))), f"step {step}: objective above clarabel's by {-gap}"
        allowed = np.sqrt(2 * max(gap, 1e-12 * abs(f(z))) / np.linalg.eigvalsh(qp["P"])[0])
        assert np.abs(z - qp["z"]).max() <= 1.5 * allowed, f"step {step}"
        q = q + DT * r.q_dot


def test_previews_a_trajectory_better_than_the_qp(panda: dk.Model) -> None:
    start = panda.fk(Q0)
    via, end = start.copy(), start.copy()
    via[0, 3] += 0.15
    end[:3, 3] = via[:3, 3] + [0.0, 0.15, 0.05]
    path = dk.Trajectory.waypoints(np.array([start, via, end]), duration=0.3)
    mpc = dk.control.MPC(panda)
    mpc.set_reference(path)
    with_preview = dk.control.track(panda, path, mpc, DT, Q0).summary()
    qp = dk.control.track(panda, path, dk.control.QP(panda), DT, Q0).summary()
    assert with_preview["failed_steps"] == 0
    assert with_preview["rms_position_error"] < qp["rms_position_error"]


def test_refine_converges_and_batches_equal_single_steps(panda: dk.Model) -> None:
    target = panda.fk(Q0)
    target[:3, 3] += [0.08, -0.05, 0.03]
    sqp = dk.control.MPC(panda, horizon=8, iterations=30)
    sqp.step(Q0, target, dt=0.01)
    rti = dk.control.MPC(panda, horizon=8)
    rti.step(Q0, target, dt=0.01)
    for _ in range(30):
        rti.refine()
    np.testing.assert_allclose(rti.plan.u, sqp.plan.u, atol=1e-9)
    qs = np.vstack([Q0, Q0 + 0.01])
    batch = dk.control.MPC(panda, horizon=8).step(qs, target, dt=0.01)
    one = dk.control.MPC(panda, horizon=8).step(qs[1], target, dt=0.01)
    np.testing.assert_allclose(batch[1], one, atol=1e-12)


def test_bad_options_are_refused(panda: dk.Model) -> None:
    with pytest.raises(dk.InvalidParameterError, match="horizon"):
        dk.control.MPC(panda, horizon=0)
    with pytest.raises(dk.InvalidParameterError, match="input cost"):
        dk.control.MPC(panda, input_cost=0.0)
    with pytest.raises(dk.InvalidParameterError, match="one list of tasks"):
        dk.control.MPC(panda, tasks=[[dk.control.FrameTask()], [dk.control.PostureTask()]])
    with pytest.raises(dk.InvalidParameterError, match="valid: auto, banded, dense"):
        dk.control.MPC(panda, solver="osqp")
    with pytest.raises(dk.InvalidParameterError, match="clearance cost must be finite and >= 0"):
        dk.control.MPC(panda, clearance_cost=-1.0)
    with pytest.raises(dk.InvalidParameterError, match="needs a collision limit"):
        dk.control.MPC(panda, clearance_cost=0.2)
    with pytest.raises(dk.InvalidParameterError, match="no collision limit"):
        dk.control.MPC(panda).set_obstacle_velocity("ball", [0.0, 0.1, 0.0])
    with pytest.raises(dk.InvalidParameterError, match="only an MPC"):
        dk.control.QP(panda).set_reference(dk.Trajectory.line(np.eye(4), np.eye(4), duration=1.0))
