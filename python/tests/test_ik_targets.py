"""Several targets at once on whole robots: ``dk.ik(robot, targets={...}, masks=, weights=, fixed=)``.

Targets come from forward kinematics of configurations that keep the fixed frames where they are (drawn
joints, then a random walk on the constraints), so every case is reachable. Each converged answer is
checked by Pinocchio's forward kinematics of the same URDF (diffik's own FK when Pinocchio is absent):
every target within the tolerances, every fixed frame within 1e-9 of its start, the joint limits, the
base quaternion unit. Success rates over CASES cases are asserted at the level measured.
"""

from __future__ import annotations

import numpy as np
import pytest
from _robots import WHOLE, find_data_file
from conftest import CASES, SEED

import diffik as dk

TOL = 1e-6


def _urdf(name: str) -> str:
    path = find_data_file(*WHOLE[name])
    if path is None:
        pytest.skip(f"{'/'.join(WHOLE[name])} is not installed (pip install example-robot-data)")
    return str(path)


class _Reference:
    """Frame poses by Pinocchio (same q layout as diffik's), or by diffik when Pinocchio is absent."""

    def __init__(self, robot: dk.Model, path: str, free: bool):
        self.robot = robot
        try:
            import pinocchio as pin
        except ImportError:
            self.pin = None
            return
        self.pin = pin
        self.model = (
            pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer(), mimic=True)
            if free
            else pin.buildModelFromUrdf(path, mimic=True)
        )
        self.data = self.model.createData()

    def pose(self, q: np.ndarray, frame: str) -> np.ndarray:
        if self.pin is None:
            return self.robot.fk(q, frame)
        pin = self.pin
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.model.getFrameId(frame)].homogeneous


def _pose_error(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """[p_d - p; log(R_d R^T)], m and rad."""
    return np.concatenate([target[:3, 3] - current[:3, 3], _log(target[:3, :3] @ current[:3, :3].T)])


def _log(r: np.ndarray) -> np.ndarray:
    w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]]) / 2
    s = np.linalg.norm(w)
    angle = np.arctan2(s, (np.trace(r) - 1) / 2)  # accurate at small angles, unlike arccos
    return w if s < 1e-12 else w * angle / s


_MASKS = {"pose": [True] * 6, "position": [True] * 3 + [False] * 3}


def _check(robot, ref, res, targets, masks, fixed, q0) -> None:
    q = res.q
    assert q.shape == (robot.nq,)
    lo, hi = robot.lower, robot.upper
    finite = np.isfinite(lo) | np.isfinite(hi)
    assert np.all(q[finite] >= lo[finite] - 1e-12) and np.all(q[finite] <= hi[finite] + 1e-12), "limits"
    if robot.nq != robot.nv:  # free-flyer first: x, y, z, qx, qy, qz, qw
        assert abs(np.linalg.norm(q[3:7]) - 1) < 1e-12
    for f in fixed:
        sel = _MASKS[masks.get(f, "pose")]
        e = _pose_error(ref.pose(q, f), ref.pose(q0, f))[sel]
        assert np.abs(e).max() <= 1e-9, f"fixed frame {f} moved by {np.abs(e).max():.3e}"
    if res.success:
        for f, t in targets.items():
            sel = np.array(_MASKS[masks.get(f, "pose")])
            e = _pose_error(ref.pose(q, f), t)
            assert np.linalg.norm(e[:3][sel[:3]]) <= TOL * (1 + 1e-6), f"{f} position"
            assert np.linalg.norm(e[3:][sel[3:]]) <= TOL * (1 + 1e-6), f"{f} rotation"
            assert res.met[f]


def _walk(robot, q, fixed, masks, rng, steps=3):
    """Random motion keeping `fixed` where they are at q (null-space steps, then Newton corrections);
    None if it leaves the limits or does not close."""
    goals = {f: robot.fk(q, f) for f in fixed}
    rows = np.concatenate([np.array(_MASKS[masks.get(f, "pose")]) for f in fixed])

    def system(q):
        j = robot.jacobians(q, fixed).reshape(-1, robot.nv)[rows]
        e = np.concatenate([_pose_error(robot.fk(q, f), goals[f]) for f in fixed])[rows]
        return j, e

    for _ in range(steps):
        j, _ = system(q)
        n = np.eye(robot.nv) - np.linalg.pinv(j) @ j
        q = robot.integrate(q, n @ rng.uniform(-1, 1, robot.nv) * 0.05)
        for _ in range(20):
            j, e = system(q)
            if np.abs(e).max() < 1e-13:
                break
            q = robot.integrate(q, np.linalg.pinv(j, rcond=1e-12) @ e)
        if np.abs(system(q)[1]).max() > 1e-12 or not robot.within_limits(q):
            return None
    return q


def _random_joints(robot, q, rng, which=lambda name: True):
    q = q.copy()
    lo, hi = robot.lower, robot.upper
    for name in robot.joint_names:
        i = robot.idx_q(name)
        if not which(name) or not (np.isfinite(lo[i]) and np.isfinite(hi[i])):
            continue
        q[i] = rng.uniform(lo[i], hi[i])
    return q


def _rate(run, floor: float) -> float:
    rng = np.random.default_rng(SEED)
    ok = n = 0
    while n < CASES:
        s = run(rng)
        if s is None:
            continue
        ok += s
        n += 1
    assert ok / n >= floor, f"{ok}/{n} converged"
    return ok / n


def _talos():
    path = _urdf("talos")
    robot = dk.Model.from_urdf(path, floating_base="free")
    q0 = robot.neutral()
    q0[2] = 1.02
    for side in ("left", "right"):
        for k, v in (("3", -0.411354), ("4", 0.859395), ("5", -0.448041)):
            q0[robot.idx_q(f"leg_{side}_{k}_joint")] = v
    return robot, _Reference(robot, path, True), q0


def test_talos_both_hands_feet_fixed():
    robot, ref, q0 = _talos()
    feet = ["left_sole_link", "right_sole_link"]
    hands = ["gripper_left_base_link", "gripper_right_base_link"]

    def run(rng):
        q = _random_joints(robot, q0, rng, lambda n: n.startswith(("arm_", "torso_")))
        q = _walk(robot, q, feet, {}, rng)
        if q is None:
            return None
        targets = {h: robot.fk(q, h) for h in hands}
        res = dk.ik(robot, targets=targets, q0=q0, fixed=feet)
        _check(robot, ref, res, targets, {}, feet, q0)
        return res.success

    _rate(run, 0.95)


def test_solo12_body_moved_four_feet_fixed():
    path = _urdf("solo12")
    robot = dk.Model.from_urdf(path, floating_base="free")
    ref = _Reference(robot, path, True)
    q0 = robot.neutral()
    q0[2] = 0.24
    for leg, s in (("FL", 1), ("FR", 1), ("HL", -1), ("HR", -1)):
        q0[robot.idx_q(f"{leg}_HFE")] = 0.8 * s
        q0[robot.idx_q(f"{leg}_KFE")] = -1.6 * s
    feet = ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"]
    masks = dict.fromkeys(feet, "position")

    def run(rng):
        q = _walk(robot, q0, feet, masks, rng, steps=4)
        if q is None:
            return None
        targets = {"base_link": robot.fk(q, "base_link")}
        res = dk.ik(robot, targets=targets, q0=q0, fixed=feet, masks=masks)
        _check(robot, ref, res, targets, masks, feet, q0)
        return res.success

    _rate(run, 0.95)


def test_baxter_two_hands():
    path = _urdf("baxter")
    robot = dk.Model.from_urdf(path)
    ref = _Reference(robot, path, False)
    hands = ["left_gripper", "right_gripper"]

    def run(rng):
        q = _random_joints(robot, robot.neutral(), rng)
        targets = {h: robot.fk(q, h) for h in hands}
        res = dk.ik(robot, targets=targets, weights={"left_gripper": 2.0})
        _check(robot, ref, res, targets, {}, [], robot.neutral())
        return res.success

    _rate(run, 0.95)


def test_allegro_four_fingertips_positions():
    path = _urdf("allegro")
    robot = dk.Model.from_urdf(path)
    ref = _Reference(robot, path, False)
    tips = ["link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip"]
    masks = dict.fromkeys(tips, "position")

    def run(rng):
        q = _random_joints(robot, robot.neutral(), rng)
        targets = {t: robot.fk(q, t) for t in tips}
        res = dk.ik(robot, targets=targets, masks=masks)
        _check(robot, ref, res, targets, masks, [], robot.neutral())
        return res.success

    _rate(run, 0.95)


def test_the_jacobians_used_match_finite_differences_through_integrate():
    robot, _, q0 = _talos()
    frames = ["gripper_left_base_link", "left_sole_link"]
    rng = np.random.default_rng(SEED)
    q = robot.integrate(q0, rng.uniform(-0.3, 0.3, robot.nv))
    j = robot.jacobians(q, frames)
    h = 1e-6
    for k, f in enumerate(frames):
        fd = np.zeros((6, robot.nv))
        for i in range(robot.nv):
            d = np.zeros(robot.nv)
            d[i] = h
            plus, minus = robot.fk(robot.integrate(q, d), f), robot.fk(robot.integrate(q, -d), f)
            fd[:3, i] = (plus[:3, 3] - minus[:3, 3]) / (2 * h)
            fd[3:, i] = _log(plus[:3, :3] @ minus[:3, :3].T) / (2 * h)
        assert np.abs(j[k] - fd).max() < 1e-7


def test_result_and_single_target_path():
    path = _urdf("baxter")
    robot = dk.Model.from_urdf(path)
    q = robot.random_configurations(1, seed=SEED)[0]
    t = robot.fk(q, "left_gripper")
    res = dk.ik(robot, targets={"left_gripper": t}, masks={"left_gripper": [1, 1, 1, 0, 0, 0]})
    assert res.success and res.status == "converged" and res.met == {"left_gripper": True}
    assert set(res.errors) == {"left_gripper"} and res.iterations >= 1
    assert "MultiIkResult(success=True" in repr(res)
    with pytest.raises(TypeError):
        bool(res)
    # The one-target path is unchanged, its weights override included.
    one = dk.ik(dk.robots.panda(), dk.robots.panda().fk(np.zeros(7) + 0.1), weights=[1, 1, 1, 0, 0, 0])
    assert isinstance(one, dk.IkResult) and one.success


def test_bad_input_raises_clear_errors():
    robot = dk.Model.from_urdf(_urdf("baxter"))
    t = robot.fk(robot.neutral(), "left_gripper")
    with pytest.raises(dk.UnknownNameError, match="left_gripper"):
        dk.ik(robot, targets={"no_such_frame": t})
    with pytest.raises(dk.InvalidParameterError, match="both a target and fixed"):
        dk.ik(robot, targets={"left_gripper": t}, fixed=["left_gripper"])
    with pytest.raises(dk.InvalidParameterError, match="at least one target"):
        dk.ik(robot, targets={})
    skew = t.copy()
    skew[0, 1] += 0.1
    with pytest.raises(dk.InvalidParameterError, match="orthonormal"):
        dk.ik(robot, targets={"left_gripper": skew})
    with pytest.raises(dk.ShapeError):
        dk.ik(robot, targets={"left_gripper": np.eye(3)})
    with pytest.raises(dk.UnknownNameError, match="position"):
        dk.ik(robot, targets={"left_gripper": t}, masks={"left_gripper": "elbow"})
    with pytest.raises(dk.InvalidParameterError, match="not one of the target"):
        dk.ik(robot, targets={"left_gripper": t}, masks={"right_gripper": "position"})
    with pytest.raises(dk.InvalidParameterError, match="weight"):
        dk.ik(robot, targets={"left_gripper": t}, weights={"left_gripper": -1.0})
    with pytest.raises(dk.InvalidParameterError, match="task"):
        dk.ik(robot, targets={"left_gripper": t}, task="position")
    with pytest.raises(TypeError, match="not both"):
        dk.ik(robot, t, targets={"left_gripper": t})
    with pytest.raises(TypeError):
        dk.ik(robot)


def test_a_solver_of_several_frames_equals_ik_and_solves_batches():
    robot, ref, q0 = _talos()
    feet = ["left_sole_link", "right_sole_link"]
    hands = ["gripper_left_base_link", "gripper_right_base_link"]
    solver = dk.IkSolver(robot, frames=hands, fixed=feet, masks={hands[1]: "position"}, max_restarts=5)
    assert "frames=" in repr(solver) and solver.options.max_restarts == 5
    rng = np.random.default_rng(SEED)
    sets = []
    while len(sets) < max(CASES // 20, 4):
        q = _walk(robot, _random_joints(robot, q0, rng, lambda n: n.startswith(("arm_", "torso_"))), feet, {}, rng)
        if q is not None:
            sets.append({h: robot.fk(q, h) for h in hands})
    singles = [solver.solve(t, q0) for t in sets]
    for t, res in zip(sets, singles, strict=True):
        direct = dk.ik(robot, targets=t, q0=q0, fixed=feet, masks={hands[1]: "position"}, max_restarts=5)
        np.testing.assert_array_equal(res.q, direct.q)
        assert res.status == direct.status
        _check(robot, ref, res, t, {hands[1]: "position"}, feet, q0)
    # a list of target sets is solved over the cores, each as alone
    batch = solver.solve(sets, q0)
    assert isinstance(batch, list) and len(batch) == len(sets)
    for one, many in zip(singles, batch, strict=True):
        np.testing.assert_array_equal(one.q, many.q)
    assert sum(r.success for r in batch) == sum(r.success for r in singles) >= len(sets) - 1
    # errors name what is wrong
    with pytest.raises(dk.InvalidParameterError, match="no pose for"):
        solver.solve({hands[0]: sets[0][hands[0]]})
    with pytest.raises(dk.InvalidParameterError, match="not one of the target"):
        solver.solve({**sets[0], "head_2_link": np.eye(4)})
    with pytest.raises(dk.UnknownNameError):
        dk.IkSolver(robot, frames=["no_such_frame"])
    with pytest.raises(dk.InvalidParameterError, match="does not apply"):
        dk.IkSolver(robot, frames=hands, task="position")
    with pytest.raises(TypeError, match="frames="):
        dk.IkSolver(dk.robots.panda(), fixed=["panda_link8"])


def test_collision_free_solutions_of_several_frames():
    """Talos reaching with both hands, feet fixed, a collision model from its URDF: about half the plain
    solutions put a hand into the torso or a leg; with collision= every success is clear by min_distance,
    and a failure says "collision" where the targets were met only in collision."""
    import pathlib

    robot, ref, q0 = _talos()
    path = _urdf("talos")
    cm = dk.collision.CollisionModel(robot, urdf=path, package_dirs=[str(pathlib.Path(path).parents[4])])
    feet = ["left_sole_link", "right_sole_link"]
    hands = ["gripper_left_base_link", "gripper_right_base_link"]
    rng = np.random.default_rng(SEED)
    plain_in_collision = clear = 0
    n = max(CASES // 5, 20)
    for _ in range(n):
        q = _random_joints(robot, q0, rng, lambda name: name.startswith(("arm_", "torso_")))
        targets = {h: robot.fk(q, h) for h in hands}
        plain = dk.ik(robot, targets=targets, q0=q0, fixed=feet)
        plain_in_collision += plain.success and cm.min_distance(plain.q) < 0.005
        res = dk.ik(robot, targets=targets, q0=q0, fixed=feet, collision=cm, min_distance=0.005)
        _check(robot, ref, res, targets, {}, feet, q0)
        if res.success:
            assert cm.min_distance(res.q) >= 0.005
            clear += 1
        else:
            assert res.status in ("collision", "stalled", "max_iterations"), res.status
    assert plain_in_collision >= n // 5, "the check is not vacuous: plain solutions collide"
    assert clear >= 0.9 * n, f"{clear}/{n} clear solutions"


def test_the_centre_of_mass_held_over_its_ground_point():
    """fixed=[..., "com"] holds the centre of mass's x, y where they are at q0 (masks={"com": "xyz"} all
    three) as equality rows: every converged answer has it there to 1e-10 (Pinocchio's centerOfMass when
    installed), the feet held too; without it the same reaches move it by centimetres."""
    robot, ref, q0 = _talos()
    feet = ["left_sole_link", "right_sole_link"]
    hands = ["gripper_left_base_link", "gripper_right_base_link"]
    c0 = robot.com(q0)
    try:
        import pinocchio as pin

        def com(q):
            return pin.centerOfMass(ref.model, ref.data, q)
    except ImportError:
        com = robot.com
    rng = np.random.default_rng(SEED + 3)
    moved = solved = 0
    n = max(CASES // 10, 10)
    for _ in range(n):
        q = _random_joints(robot, q0, rng, lambda name: name.startswith("arm_"))
        targets = {h: robot.fk(q, h) for h in hands}
        plain = dk.ik(robot, targets=targets, q0=q0, fixed=feet)
        moved = max(moved, np.abs(robot.com(plain.q)[:2] - c0[:2]).max()) if plain.success else moved
        res = dk.ik(robot, targets=targets, q0=q0, fixed=[*feet, "com"])
        _check(robot, ref, res, targets, {}, feet, q0)
        assert res.com_drift is not None and plain.com_drift is None
        if res.success:
            solved += 1
            assert np.abs(com(res.q)[:2] - c0[:2]).max() <= 1e-10
            assert res.com_drift <= 1e-10
    assert moved > 0.005, "the check is not vacuous: the plain reaches move the centre of mass"
    assert solved >= 0.8 * n, f"{solved}/{n}"
    # all three axes, and the errors
    res = dk.ik(robot, targets=targets, q0=q0, fixed=[*feet, "com"], masks={"com": "xyz"})
    if res.success:
        assert np.abs(robot.com(res.q) - c0).max() <= 1e-10
    with pytest.raises(dk.InvalidParameterError, match="masks\\['com'\\]"):
        dk.ik(robot, targets=targets, q0=q0, fixed=["com"], masks={"com": "z_only"})
    hand = dk.Model.from_urdf(_urdf("allegro"))
    if hand.mass == 0:
        with pytest.raises(dk.DiffikError):
            dk.ik(hand, targets={"link_3.0_tip": hand.fk(hand.neutral(), "link_3.0_tip")}, fixed=["com"])


def test_matches_pink_residuals_when_installed():
    """Pink (differential IK on Pinocchio, QP solver daqp) on the same two-hand Baxter problem: pink's
    iterations reach the targets (so the problem is fair), diffik's answer meets them within the tolerance,
    and pink's configuration put through diffik's FK meets them too (both libraries mean the same frames)."""
    pink = pytest.importorskip("pink")
    pin = pytest.importorskip("pinocchio")
    path = _urdf("baxter")
    robot = dk.Model.from_urdf(path)
    hands = ["left_gripper", "right_gripper"]
    q_goal = robot.random_configurations(1, seed=SEED + 1)[0]
    targets = {h: robot.fk(q_goal, h) for h in hands}
    res = dk.ik(robot, targets=targets)
    assert res.success
    model = pin.buildModelFromUrdf(path, mimic=True)
    data = model.createData()
    config = pink.Configuration(model, data, robot.neutral())
    tasks = []
    for h in hands:
        task = pink.tasks.FrameTask(h, position_cost=1.0, orientation_cost=1.0)
        task.set_target(pin.SE3(targets[h][:3, :3], targets[h][:3, 3]))
        tasks.append(task)
    for _ in range(2000):
        v = pink.solve_ik(config, tasks, 0.05, solver="daqp")
        config.integrate_inplace(v, 0.05)
    pink_err = max(np.linalg.norm(t.compute_error(config)) for t in tasks)
    ours = max(np.linalg.norm(_pose_error(robot.fk(res.q, h), targets[h])) for h in hands)
    theirs = max(np.linalg.norm(_pose_error(robot.fk(config.q, h), targets[h])) for h in hands)
    assert pink_err < TOL and theirs < TOL
    assert ours <= np.sqrt(2) * TOL
