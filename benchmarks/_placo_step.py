"""Child of benchmarks/control.py, run by placo's own interpreter (placo pins its own Pinocchio and numpy):
times ``placo.KinematicsSolver.solve(True)`` on the configurations and targets of the parent and prints
one JSON object (medians in us, and the rates of every sample).

Run:  /work/placo-venv/bin/python benchmarks/_placo_step.py samples.npz '{"urdf": ..., "dt": ...}'

Setup as placo's users write it for a fixed-base arm: ``RobotWrapper(urdf)`` (placo always adds a
floating base; ``mask_fbase(True)`` fixes it), a frame task and a joints task, both soft, joint and
velocity limits on, ``solver.dt`` set; the QP's regularization (1e-8 by default) is set to the parent's
damping. placo's tasks have no gain: a step aims at the whole error. For the parent's problem (frame
gain K, posture gain Kp) its targets are moved ``K dt`` (``Kp dt``) of the way from the current pose
(posture), in world axes like diffik's error, before timing. A timed step is ``robot.state.q = q``,
``robot.update_kinematics()``, setting both targets and ``solver.solve(True)``; ``raw`` is the same step
with the parent's targets as given and the posture target fixed: the dead-beat QP of most placo code,
another problem (its velocity limits bind more often).
"""

from __future__ import annotations

import json
import os
import sys
from importlib.metadata import version

import numpy as np
import pinocchio as pin
import placo

sys.path.insert(0, os.path.dirname(__file__))
from _timing import per_call  # noqa: E402


def main() -> None:
    data = np.load(sys.argv[1])
    cfg = json.loads(sys.argv[2])
    Q, targets, q_ref, names = data["Q"], data["targets"], data["q_ref"], [str(n) for n in data["names"]]
    dt, tip = cfg["dt"], cfg["tip"]

    robot = placo.RobotWrapper(cfg["urdf"], placo.Flags.ignore_collisions)
    if list(robot.joint_names()) != names:
        raise SystemExit(f"placo joint order {list(robot.joint_names())} differs from {names}")
    solver = placo.KinematicsSolver(robot)
    solver.mask_fbase(True)
    solver.enable_joint_limits(True)
    solver.enable_velocity_limits(True)
    solver.dt = dt
    solver.problem.regularization = cfg["damping"]
    frame = solver.add_frame_task(tip, np.eye(4))
    frame.configure("frame", "soft", 1.0, 1.0)
    posture = solver.add_joints_task()
    posture.set_joints(dict(zip(names, q_ref, strict=True)))
    posture.configure("posture", "soft", cfg["posture_cost"])

    base = robot.state.q.copy()  # floating base at the identity, then the 7 joints
    fulls = []
    for q in Q:
        full = base.copy()
        full[7:] = q
        fulls.append(full)

    # Targets moved K dt of the way (precomputed: not timed).
    stepped = []
    for full, T, q in zip(fulls, targets, Q, strict=True):
        robot.state.q = full
        robot.update_kinematics()
        C = robot.get_T_world_frame(tip)
        S = np.eye(4)
        S[:3, 3] = C[:3, 3] + cfg["gain"] * dt * (T[:3, 3] - C[:3, 3])
        S[:3, :3] = pin.exp3(cfg["gain"] * dt * pin.log3(T[:3, :3] @ C[:3, :3].T)) @ C[:3, :3]
        joints = dict(zip(names, q + cfg["posture_gain"] * dt * (q_ref - q), strict=True))
        stepped.append((full, S, joints))

    def prepare(a):
        robot.state.q = a[0]
        robot.update_kinematics()
        frame.T_world_frame = a[1]
        posture.set_joints(a[2])

    def step(a):
        robot.state.q = a[0]
        robot.update_kinematics()
        frame.T_world_frame = a[1]
        posture.set_joints(a[2])
        return solver.solve(True)

    rates = np.array([step(a)[6:] / dt for a in stepped])
    out = {"placo": version("placo"), "pinocchio": pin.__version__, "numpy": np.__version__}
    out["step_us"] = per_call(step, stepped, cfg["repeat"]) * 1e6
    out["prepare_us"] = per_call(prepare, stepped, cfg["repeat"]) * 1e6

    posture.set_joints(dict(zip(names, q_ref, strict=True)))
    raw = list(zip(fulls, targets, strict=True))

    def raw_step(a):
        robot.state.q = a[0]
        robot.update_kinematics()
        frame.T_world_frame = a[1]
        return solver.solve(True)

    out["raw_step_us"] = per_call(raw_step, raw, cfg["repeat"]) * 1e6
    out["rates"] = rates.tolist()
    print(json.dumps(out))


if __name__ == "__main__":
    main()
