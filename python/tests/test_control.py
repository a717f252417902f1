"""dk.control from Python: the controllers' formulas against numpy, batches against single steps, the
tracking loop, and the errors a user meets."""

from __future__ import annotations

import numpy as np
import pytest

import diffik as dk

Q = np.array([0.1, -0.3, 0.2, -2.0, 0.1, 1.8, 0.6])


@pytest.fixture(scope="module")
def panda() -> dk.Model:
    return dk.robots.panda()


def target_near(robot: dk.Model, q: np.ndarray, dx: float = 0.02) -> np.ndarray:
    T = robot.fk(q)
    T[:3, 3] += [dx, -dx, 0.5 * dx]
    return T


def test_clik_with_pinv_is_the_pseudo_inverse_of_the_commanded_velocity(panda):
    ctrl = dk.control.CLIK(panda, gain=4.0, inverse="pinv", velocity_limits=np.full(7, np.inf))
    T = target_near(panda, Q)
    twist = np.array([0.01, 0.0, -0.02, 0.0, 0.05, 0.0])
    q_dot = ctrl.step(Q, T, twist, dt=0.01)
    e = np.r_[T[:3, 3] - panda.fk(Q)[:3, 3], dk.orientation_error(panda.fk(Q)[:3, :3], T[:3, :3])]
    expected = np.linalg.pinv(panda.jacobian(Q)) @ (twist + 4.0 * e)
    np.testing.assert_allclose(q_dot, expected, atol=1e-10)
    r = ctrl.solve(Q, T, twist, dt=0.01)
    np.testing.assert_allclose(r.q_dot, q_dot, atol=0)
    np.testing.assert_allclose(r.error, e, atol=1e-12)
    s = np.linalg.svd(panda.jacobian(Q), compute_uv=False)
    assert r.sigma_min == pytest.approx(s.min(), rel=1e-9)
    assert r.manipulability == pytest.approx(np.prod(s), rel=1e-9)
    assert r.status == "ok" and r.scale == 1.0


def test_dls_matches_dk_linalg(panda):
    ctrl = dk.control.CLIK(panda, inverse="dls", damping=0.1, gain=2.0, velocity_limits=np.full(7, np.inf))
    T = target_near(panda, Q)
    q_dot = ctrl.step(Q, T, dt=0.01)
    e = np.r_[T[:3, 3] - panda.fk(Q)[:3, 3], np.zeros(3)]
    np.testing.assert_allclose(q_dot, dk.linalg.dls(panda.jacobian(Q), 0.1) @ (2.0 * e), atol=1e-10)


def test_resolved_rate_ignores_the_error_and_position_tasks_use_three_rows(panda):
    rr = dk.control.ResolvedRate(panda, velocity_limits=np.full(7, np.inf))
    T = target_near(panda, Q)
    assert np.all(rr.step(Q, T, dt=0.01) == 0.0)
    pos = dk.control.CLIK(panda, task="position", inverse="pinv", gain=1.0, velocity_limits=np.full(7, np.inf))
    q_dot = pos.step(Q, T, dt=0.01)
    np.testing.assert_allclose(panda.jacobian(Q)[:3] @ q_dot, T[:3, 3] - panda.fk(Q)[:3, 3], atol=1e-10)


def test_batched_steps_equal_single_steps(panda):
    rng = np.random.default_rng(3)
    qs = Q + 0.2 * rng.standard_normal((300, 7))
    targets = np.stack([target_near(panda, q, 0.03) for q in qs])
    twists = 0.05 * rng.standard_normal((300, 6))
    for ctrl in [
        dk.control.CLIK(panda),
        dk.control.JacobianTranspose(panda),
        dk.control.CLIK(panda, inverse="adaptive"),
    ]:
        many = ctrl.step(qs, targets, twists, dt=0.01)
        single = np.stack([ctrl.step(q, T, w, dt=0.01) for q, T, w in zip(qs, targets, twists, strict=True)])
        np.testing.assert_array_equal(many, single)
    shared = dk.control.CLIK(panda).step(qs[:5], targets[0], dt=0.01)
    np.testing.assert_array_equal(shared[2], dk.control.CLIK(panda).step(qs[2], targets[0], dt=0.01))


def test_velocity_limits_scale_uniformly(panda):
    T = target_near(panda, Q, 0.3)
    free = dk.control.CLIK(panda, velocity_limits=np.full(7, np.inf)).solve(Q, T, dt=0.01)
    limited = dk.control.CLIK(panda, velocity_limits=np.full(7, 0.2)).solve(Q, T, dt=0.01)
    assert limited.status == "scaled" and 0 < limited.scale < 1
    np.testing.assert_allclose(limited.q_dot, free.q_dot * limited.scale, atol=1e-12)
    assert np.abs(limited.q_dot).max() <= 0.2


def test_nullspace_posture_does_not_move_the_tip(panda):
    rest = np.array([0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.7])
    plain = dk.control.CLIK(panda, inverse="pinv", velocity_limits=np.full(7, np.inf))
    with_posture = dk.control.CLIK(
        panda,
        inverse="pinv",
        velocity_limits=np.full(7, np.inf),
        nullspace=[dk.control.NullspaceTask.posture(rest, 2.0)],
    )
    T = target_near(panda, Q)
    a, b = plain.step(Q, T, dt=0.01), with_posture.step(Q, T, dt=0.01)
    assert np.abs(a - b).max() > 1e-3
    np.testing.assert_allclose(panda.jacobian(Q) @ (b - a), 0, atol=1e-10)


def test_track_shows_rmrc_drift_and_clik_correction(panda):
    start = panda.fk(Q)
    circle = dk.Trajectory.circle(start, start[:3, 3] + [0.0, 0.1, 0.0], [1.0, 0.0, 0.0], duration=2.0)
    kw = dict(inverse="pinv", velocity_limits=np.full(7, np.inf))
    rr = dk.control.track(panda, circle, dk.control.ResolvedRate(panda, **kw), 0.01, Q)
    cl = dk.control.track(panda, circle, dk.control.CLIK(panda, **kw), 0.01, Q, progress=True)
    assert len(rr) == len(cl) == 201
    assert rr.q.shape == (201, 7) and rr.pose.shape == (201, 4, 4) and rr.desired.shape == (201, 4, 4)
    assert rr.position_error[-1] > 10 * cl.position_error[-1]
    s = cl.summary()
    assert s["steps"] == 201 and s["max_position_error"] == pytest.approx(cl.position_error.max())
    np.testing.assert_allclose(np.diff(cl.q, axis=0), 0.01 * cl.q_dot[:-1], atol=1e-15)


def test_errors_name_the_valid_options(panda):
    with pytest.raises(TypeError, match="alpha"):
        dk.control.CLIK(panda, alpha=1.0)
    with pytest.raises(dk.UnknownNameError, match="pinv, dls, adaptive"):
        dk.control.CLIK(panda, inverse="magic")
    with pytest.raises(dk.UnknownNameError, match="panda_link"):
        dk.control.CLIK(panda, "no_such_frame")
    with pytest.raises(dk.InvalidParameterError, match="unknown option 'bogus'.*valid options: gain"):
        dk.control.Controller("clik", panda, None, {"bogus": 1})
    ctrl = dk.control.CLIK(panda)
    with pytest.raises(dk.ShapeError, match=r"\(7,\) or \(N, 7\)"):
        ctrl.step(np.zeros(6), np.eye(4), dt=0.01)
    with pytest.raises(dk.InvalidParameterError, match="dt"):
        ctrl.step(Q, np.eye(4), dt=0.0)
    with pytest.raises(dk.InvalidParameterError, match="gain"):
        dk.control.CLIK(panda, gain=-1.0)
    with pytest.raises(dk.ShapeError):
        dk.control.CLIK(panda, velocity_limits=np.ones(3))
    with pytest.raises(dk.InvalidParameterError):
        dk.control.CLIK(
            panda, nullspace=[dk.control.NullspaceTask.avoid_point("panda_link4", [0, 0, 0], influence=-1.0)]
        )


def test_task_priority_keeps_the_first_task_and_serves_the_second(panda):
    tip = dk.control.FrameTask(position_cost=1.0, orientation_cost=0.0, gain=5.0)
    elbow = dk.control.FrameTask("panda_link4", position_cost=1.0, orientation_cost=0.0, gain=5.0)
    one = dk.control.TaskPriority(panda, [tip], inverse="pinv", velocity_limits=np.full(7, np.inf))
    two = dk.control.TaskPriority(panda, [tip, elbow], inverse="pinv", velocity_limits=np.full(7, np.inf))
    T = target_near(panda, Q)
    knee = panda.fk(Q, frame="panda_link4")
    knee[2, 3] += 0.05
    two.set_task_target(1, knee)
    a, b = one.step(Q, T, dt=0.01), two.step(Q, T, dt=0.01)
    Jp = panda.jacobian(Q)[:3]
    np.testing.assert_allclose(Jp @ b, Jp @ a, atol=1e-10)
    Je = panda.jacobian(Q, frame="panda_link4")[:3]
    want = 5.0 * (knee[:3, 3] - panda.fk(Q, frame="panda_link4")[:3, 3])
    assert np.linalg.norm(Je @ b - want) < np.linalg.norm(Je @ a - want)
    with pytest.raises(dk.InvalidParameterError, match="task 2 does not exist"):
        two.set_task_target(2, knee)
    with pytest.raises(dk.InvalidParameterError, match="has one frame task"):
        dk.control.CLIK(panda).set_task_target(1, knee)


def test_control_result_arrays_are_read_only(panda: dk.Model) -> None:
    q = panda.neutral()
    target = panda.fk(q)
    target[0, 3] += 0.01
    C = dk.control
    controllers = [C.CLIK(panda), C.QP(panda), C.MPC(panda, dt=0.01)]
    for ctl in controllers:
        r = ctl.solve(q, target, dt=0.01)
        for name in ("q_dot", "error", "pose"):
            a = getattr(r, name)
            assert a.flags.writeable is False, f"{type(ctl).__name__}.{name}"
            assert getattr(r, name) is a, "each read returns the same array"
            with pytest.raises(ValueError, match="read-only"):
                a[0] = 1.0
        assert np.all(np.isfinite(r.q_dot)) and np.linalg.norm(r.q_dot) > 0


def test_the_posture_reference_is_q_ref_everywhere(panda: dk.Model) -> None:
    # NullspaceTask.posture takes q_ref, as PostureTask does; its old name q_rest still works, with a warning
    rest = panda.neutral() + 0.1
    q, target = Q, panda.fk(Q)

    def rates(task: dk.control.NullspaceTask) -> np.ndarray:
        return dk.control.CLIK(panda, nullspace=[task]).step(q, target, dt=0.01)

    new = rates(dk.control.NullspaceTask.posture(q_ref=rest, gain=2.0))
    assert np.linalg.norm(new) > 0
    with pytest.warns(DeprecationWarning, match="q_ref"):
        old = dk.control.NullspaceTask.posture(q_rest=rest, gain=2.0)
    np.testing.assert_array_equal(rates(old), new)
    np.testing.assert_array_equal(rates(dk.control.NullspaceTask.posture(rest, 2.0)), new)
    with pytest.raises(dk.InvalidParameterError, match="once"):
        dk.control.NullspaceTask.posture(q_ref=rest, q_rest=rest)
    with pytest.raises(dk.InvalidParameterError, match="needs q_ref"):
        dk.control.NullspaceTask.posture()
    assert dk.control.PostureTask(q_ref=rest) is not None
