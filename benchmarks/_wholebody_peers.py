"""Peers of benchmarks/wholebody.py: the Talos whole-body QP (two hand frame tasks, both feet held, the
centre of mass, a light posture task, joint position and velocity limits) set up in pink and mink as
their users would, each behind ``step(sample) -> v`` and ``hand_velocities(sample, v) -> (2, 6)``.
A missing package raises ImportError; the caller prints it and goes on.

Costs are converted to each package's convention so that the QPs agree: pink and mink weight a task
by ``|diag(cost) (J dq + alpha e)|^2`` on the displacement ``dq = v dt`` with a gain ``alpha`` per
step, diffik by ``cost |J v - K e|^2`` on the rates; hence cost ``sqrt(c)`` and gain ``K dt`` there.
Neither has equality constraints in its task API: its users hold the feet by frame tasks of high cost
(``FOOT_COST``) toward the feet's first poses, where diffik has ``FixedFrame`` (equality rows). Their
posture tasks leave the floating base free; diffik's is given the actuated joints alone to match.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

DT = 0.01
HAND_GAIN = 5.0  # 1/s
COM_COST, COM_GAIN = 10.0, 2.0
POSTURE_COST, POSTURE_GAIN = 1e-3, 1.0
FOOT_GAIN = 0.5  # fraction of a foot's drift fed back per step
FOOT_COST = 100.0  # pink/mink units (cost 1e4 in diffik's squared weights): the feet as soft tasks
LIMIT_GAIN = 0.5
DAMPING = 1e-6
FEET = ("left_sole_link", "right_sole_link")
HANDS = ("gripper_left_base_link", "gripper_right_base_link")


def _version(dist: str) -> str:
    from importlib.metadata import version

    return version(dist)


def pink_peer(urdf_path: str, robot, q0: np.ndarray, samples):
    """pink with daqp on Pinocchio's free-flyer model of the URDF; limits from the model."""
    import pink
    import pinocchio as pin
    from pink.tasks import ComTask, FrameTask, PostureTask

    model = pin.buildModelFromUrdf(urdf_path, pin.JointModelFreeFlyer())
    data = model.createData()
    q_perm = _pin_order(model, robot)
    to_pin = [(np.asarray(q)[q_perm], [pin.SE3(T) for T in Ts]) for q, Ts in samples]
    configuration = pink.Configuration(model, data, to_pin[0][0])
    hands = [FrameTask(h, position_cost=1.0, orientation_cost=1.0, gain=HAND_GAIN * DT) for h in HANDS]
    feet = [FrameTask(f, position_cost=FOOT_COST, orientation_cost=FOOT_COST, gain=FOOT_GAIN) for f in FEET]
    for task, f in zip(feet, FEET, strict=True):
        task.set_target(configuration.get_transform_frame_to_world(f))
    com = ComTask(cost=math.sqrt(COM_COST), gain=COM_GAIN * DT)
    com.set_target_from_configuration(configuration)
    posture = PostureTask(cost=math.sqrt(POSTURE_COST), gain=POSTURE_GAIN * DT)
    posture.set_target(to_pin[0][0])
    tasks = [*hands, *feet, com, posture]

    def step(k):
        q, targets = to_pin[k]
        configuration.update(q)
        hands[0].set_target(targets[0])
        hands[1].set_target(targets[1])
        return pink.solve_ik(configuration, tasks, DT, solver="daqp", damping=DAMPING)

    def hand_velocities(k, v):
        configuration.update(to_pin[k][0])
        out = []
        for h in HANDS:
            fid = model.getFrameId(h)
            J = pin.getFrameJacobian(model, configuration.data, fid, pin.LOCAL_WORLD_ALIGNED)
            out.append(J @ v)
        return np.array(out)

    label = f"pink {_version('pin-pink')} (Pinocchio {pin.__version__}, daqp)"
    return label, step, hand_velocities


def _pin_order(model, robot) -> np.ndarray:
    """Indices into diffik's q giving Pinocchio's q (the free-flyer first in both, same quaternion)."""
    out = []
    for i in range(1, model.njoints):
        a = robot.idx_q(model.names[i])
        out += list(range(a, a + model.joints[i].nq))
    return np.array(out)


def mujoco_model(urdf_path: str):
    """MuJoCo's compile of the URDF (visuals and collision geometry dropped, fixed links kept as
    bodies, so the soles and grippers exist) with a free joint on the root body."""
    import mujoco

    root = ET.parse(urdf_path).getroot()
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for e in link.findall(tag):
                link.remove(e)
    ET.SubElement(ET.SubElement(root, "mujoco"), "compiler", fusestatic="false", discardvisual="true")
    spec = mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    spec.worldbody.first_body().add_freejoint(name="root_joint")
    return spec.compile()


def mink_peer(urdf_path: str, robot, q0: np.ndarray, samples):
    """mink with daqp on MuJoCo's compile of the same URDF; velocity limits from the URDF's values."""
    import mink
    import mujoco

    model = mujoco_model(urdf_path)
    names = [model.joint(i).name for i in range(model.njnt)]
    q_idx = np.zeros(model.nq, dtype=int)
    for i, name in enumerate(names):
        qa, a = model.jnt_qposadr[i], robot.idx_q(name)
        if model.jnt_type[i] == mujoco.mjtJoint.mjJNT_FREE:
            q_idx[qa : qa + 7] = [a, a + 1, a + 2, a + 6, a + 3, a + 4, a + 5]  # xyzw -> wxyz
        else:
            q_idx[qa] = a
    to_mj = [(np.asarray(q)[q_idx], [mink.SE3.from_matrix(T) for T in Ts]) for q, Ts in samples]
    configuration = mink.Configuration(model, to_mj[0][0])
    hands = [mink.FrameTask(h, "body", position_cost=1.0, orientation_cost=1.0, gain=HAND_GAIN * DT) for h in HANDS]
    feet = [
        mink.FrameTask(f, "body", position_cost=FOOT_COST, orientation_cost=FOOT_COST, gain=FOOT_GAIN) for f in FEET
    ]
    for task in feet:
        task.set_target_from_configuration(configuration)
    com = mink.ComTask(cost=math.sqrt(COM_COST), gain=COM_GAIN * DT)
    com.set_target(configuration.data.subtree_com[1].copy())
    posture = mink.PostureTask(model, cost=math.sqrt(POSTURE_COST), gain=POSTURE_GAIN * DT)
    posture.set_target(to_mj[0][0])
    tasks = [*hands, *feet, com, posture]
    speeds = {n: robot.velocity_limit[robot.idx_v(n)] for n in names if n != "root_joint"}
    limits = [mink.ConfigurationLimit(model, gain=LIMIT_GAIN), mink.VelocityLimit(model, speeds)]

    def step(k):
        q, targets = to_mj[k]
        configuration.update(q)
        hands[0].set_target(targets[0])
        hands[1].set_target(targets[1])
        return mink.solve_ik(configuration, tasks, DT, solver="daqp", damping=DAMPING, limits=limits)

    def hand_velocities(k, v):
        configuration.update(to_mj[k][0])
        out = []
        for h in HANDS:
            jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
            mujoco.mj_jacBody(model, configuration.data, jp, jr, model.body(h).id)
            out.append(np.concatenate([jp @ v, jr @ v]))
        return np.array(out)

    label = f"mink {_version('mink')} (MuJoCo {mujoco.__version__}, daqp)"
    return label, step, hand_velocities
