"""Peers of benchmarks/control.py: the same one-step QP (frame task, light posture task, joint position
and velocity limits) set up in pink, mink and placo as their users would, each behind
``step(sample) -> rates (n,)`` and ``prepare(sample)`` (the per-step state and target updates alone).
A missing package raises ImportError; the caller prints it and goes on.

Costs are converted to each package's convention so the QPs are the same: pink and mink weight a
task by ``|diag(cost) (J dq + alpha e)|^2`` on the displacement ``dq = v dt`` with a gain ``alpha`` per
step, diffik by ``cost |J v - K e|^2`` on the rates; hence cost ``sqrt(c)`` and gain ``K dt`` there.
placo weights squared residuals like diffik but its tasks have no gain (each step goes all the way to
the target): the child script hands it targets moved ``K dt`` of the way, computed before timing, and
sets its QP regularization (1e-8 by default) to diffik's damping.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import tempfile
import xml.etree.ElementTree as ET

import numpy as np

TIP = "panda_link8"
DT = 0.01
GAIN = 10.0  # frame task, 1/s
POSTURE_COST = 1e-3
POSTURE_GAIN = 1.0  # 1/s
LIMIT_GAIN = 0.5  # fraction of the distance to a position limit allowed per step
DAMPING = 1e-6
PLACO_PYTHON = "/work/placo-venv/bin/python"


def arm_urdf(path: str) -> str:
    """The URDF as 7 arm joints: visuals and collisions dropped, the finger joints made fixed (so every
    package has the same 7 variables). Returns the XML text."""
    root = ET.parse(path).getroot()
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for e in link.findall(tag):
                link.remove(e)
    for joint in root.findall("joint"):
        if "finger" in joint.get("name", ""):
            joint.set("type", "fixed")
    return ET.tostring(root, encoding="unicode")


def write_temp(text: str) -> str:
    fd, out = tempfile.mkstemp(suffix=".urdf", prefix="diffik_control_")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    return out


def _check_names(names, joint_names, who):
    if list(names) != list(joint_names):
        raise ValueError(f"{who} joint order {list(names)} differs from diffik's {list(joint_names)}")


def pink_peer(urdf_path: str, robot, q_ref: np.ndarray, Q: np.ndarray, targets: np.ndarray):
    """pink with daqp; limits from the model (pink's default: configuration + velocity limits)."""
    import pink
    import pinocchio as pin
    from pink.tasks import FrameTask, PostureTask

    model = pin.buildModelFromUrdf(urdf_path)
    _check_names(model.names[1:], robot.joint_names, "pink")
    configuration = pink.Configuration(model, model.createData(), q_ref)
    frame = FrameTask(TIP, position_cost=1.0, orientation_cost=1.0, gain=GAIN * DT)
    posture = PostureTask(cost=math.sqrt(POSTURE_COST), gain=POSTURE_GAIN * DT)
    posture.set_target(q_ref)
    tasks = [frame, posture]
    samples = [(q, pin.SE3(T)) for q, T in zip(Q, targets, strict=True)]

    def prepare(a):
        configuration.update(a[0])
        frame.set_target(a[1])

    def step(a):
        configuration.update(a[0])
        frame.set_target(a[1])
        return pink.solve_ik(configuration, tasks, DT, solver="daqp", damping=DAMPING)

    label = f"pink {_version('pin-pink')} (Pinocchio {pin.__version__}, daqp)"
    return label, step, prepare, samples


def mink_peer(urdf_path: str, robot, q_ref: np.ndarray, Q: np.ndarray, targets: np.ndarray):
    """mink with daqp on MuJoCo's compile of the same URDF; velocity limits from the URDF's values."""
    import mink
    import mujoco

    with open(urdf_path) as f:
        model = mujoco.MjModel.from_xml_string(for_mujoco(f.read()))
    _check_names([model.joint(i).name for i in range(model.njnt)], robot.joint_names, "mink")
    configuration = mink.Configuration(model, q_ref)
    frame = mink.FrameTask(TIP, "body", position_cost=1.0, orientation_cost=1.0, gain=GAIN * DT)
    posture = mink.PostureTask(model, cost=math.sqrt(POSTURE_COST), gain=POSTURE_GAIN * DT)
    posture.set_target(q_ref)
    tasks = [frame, posture]
    limits = [
        mink.ConfigurationLimit(model, gain=LIMIT_GAIN),
        mink.VelocityLimit(model, dict(zip(robot.joint_names, robot.velocity_limit, strict=True))),
    ]
    samples = [(q, mink.SE3.from_matrix(T)) for q, T in zip(Q, targets, strict=True)]

    def prepare(a):
        configuration.update(a[0])
        frame.set_target(a[1])

    def step(a):
        configuration.update(a[0])
        frame.set_target(a[1])
        return mink.solve_ik(configuration, tasks, DT, solver="daqp", damping=DAMPING, limits=limits)

    label = f"mink {_version('mink')} (MuJoCo {mujoco.__version__}, daqp)"
    return label, step, prepare, samples


def for_mujoco(urdf_text: str) -> str:
    """The URDF with a MuJoCo compiler tag that keeps fixed links as bodies (MuJoCo would otherwise
    merge ``panda_link8`` into ``panda_link7``, and the frame task needs it)."""
    root = ET.fromstring(urdf_text)
    ET.SubElement(ET.SubElement(root, "mujoco"), "compiler", fusestatic="false", discardvisual="true")
    return ET.tostring(root, encoding="unicode")


def placo_run(urdf_path: str, robot, q_ref, Q, targets, repeat: int, python: str = PLACO_PYTHON) -> dict:
    """placo in its own interpreter (benchmarks/_placo_step.py): its medians and rates, as a dict."""
    if not os.path.exists(python):
        raise ImportError(f"{python} not found (placo lives in its own venv)")
    fd, npz = tempfile.mkstemp(suffix=".npz", prefix="diffik_control_")
    os.close(fd)
    try:
        np.savez(npz, Q=Q, targets=targets, q_ref=q_ref, names=np.array(robot.joint_names))
        script = os.path.join(os.path.dirname(__file__), "_placo_step.py")
        settings = {"urdf": urdf_path, "tip": TIP, "dt": DT, "gain": GAIN, "posture_cost": POSTURE_COST}
        settings |= {"posture_gain": POSTURE_GAIN, "damping": DAMPING, "repeat": repeat}
        child = subprocess.run([python, script, npz, json.dumps(settings)], capture_output=True, text=True, timeout=900)
    finally:
        os.remove(npz)
    if child.returncode != 0:
        raise RuntimeError(f"placo child failed: {child.stderr.strip().splitlines()[-1:]}")
    return json.loads(child.stdout)


def _version(dist: str) -> str:
    from importlib.metadata import version

    return version(dist)
