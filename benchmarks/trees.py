"""Whole robots (kinematic trees): diffik against Pinocchio, in one process, on example-robot-data.

Run:  python benchmarks/trees.py [--repeat 15] [--calls 2000] [--batch 100000] [--json out.json]

Robots: Talos (humanoid, free-flyer), Solo12 (quadruped, free-flyer), the Allegro right hand (fixed
base), each loaded from the same URDF by both libraries (Pinocchio with ``JointModelFreeFlyer()`` for
a floating base). Before timing, the script checks that both give the same joint order, the same
frame poses and the same Jacobian. Per robot it times, per call (median over repeats of a timed loop
of ``--calls`` random configurations):

- every frame: diffik ``fk_all(q)`` (one (n_frames, 4, 4) array) against Pinocchio's
  ``framesForwardKinematics`` alone, and with every ``oMf[i].homogeneous`` read into numpy;
- one end frame's Jacobian: diffik ``jacobian(q, frame=..., reference="world")`` against
  ``computeFrameJacobian(..., LOCAL_WORLD_ALIGNED)``;
- the four end frames' Jacobians: diffik ``jacobians(q, ends)`` ((4, 6, nv), one pass) against
  ``computeJointJacobians`` + ``updateFramePlacements`` + four ``getFrameJacobian``;
- the centre of mass and its Jacobian (when this diffik has ``Model.com_jacobian``): one
  ``com_jacobian(q, with_com=True)`` call, which gives both, against ``jacobianCenterOfMass`` (which
  computes both);

and, in configurations per second, the batched FK of the four end frames (feet and hands of Talos,
feet of Solo12, fingertips of the hand): four ``fk(Q, frame=f)`` calls over ``--batch``
configurations (Rust threads, all cores) against a Python loop over Pinocchio's ``forwardKinematics``
+ four ``updateFramePlacement``. Ratios are Pinocchio / diffik: > 1 means diffik is faster.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import numpy as np

import diffik as dk

sys.path.insert(0, os.path.dirname(__file__))
from _robots import WHOLE, find_data_file  # noqa: E402
from _timing import cpu_name, once, per_call  # noqa: E402

# name: (floating base, the frame whose Jacobian is timed, the four end frames)
ROBOTS = {
    "talos": (
        "free",
        "left_sole_link",
        ("left_sole_link", "right_sole_link", "gripper_left_base_link", "gripper_right_base_link"),
    ),
    "solo12": ("free", "FL_FOOT", ("FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT")),
    "allegro": (None, "link_3.0_tip", ("link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip")),
}


def to_pinocchio(robot: dk.Model, q: np.ndarray) -> np.ndarray:
    """diffik's q in Pinocchio's layout: a continuous joint's angle as (cos, sin), the planar base's yaw too."""
    out = []
    for name, kind in zip(robot.joint_names, robot.joint_kinds, strict=True):
        a = robot.idx_q(name)
        if kind == "continuous":
            out += [np.cos(q[a]), np.sin(q[a])]
        elif kind == "planar":
            out += [q[a], q[a + 1], np.cos(q[a + 2]), np.sin(q[a + 2])]
        else:
            width = {"free-flyer": 7, "spherical": 4}.get(kind, 1)
            out += list(q[a : a + width])
    return np.ascontiguousarray(out, dtype=float)


def bench_robot(name: str, args, pin) -> dict | None:
    floating, jac_frame, ends = ROBOTS[name]
    path = find_data_file(*WHOLE[name])
    if path is None:
        print(f"# {name}: {'/'.join(WHOLE[name])} is not installed (pip install example-robot-data); skipped")
        return None
    robot = dk.Model.from_urdf(str(path), floating_base=floating)
    Q = robot.random_configurations(args.calls, seed=0)
    qs = list(Q)
    row: dict = {"nq": robot.nq, "nv": robot.nv, "joints": len(robot.joint_names), "frames": len(robot.frame_names)}
    diffik_t = {
        "fk_all": per_call(robot.fk_all, qs, args.repeat),
        "jacobian": per_call(lambda q: robot.jacobian(q, frame=jac_frame), qs, args.repeat),
        "4 end frames' jacobians": per_call(lambda q: robot.jacobians(q, list(ends)), qs, args.repeat),
    }
    has_com = hasattr(robot, "com_jacobian")
    if has_com:
        diffik_t["com + com_jacobian"] = per_call(lambda q: robot.com_jacobian(q, with_com=True), qs, args.repeat)
    QB = robot.random_configurations(args.batch, seed=1)
    t_batch = once(lambda: [robot.fk(QB, frame=f) for f in ends], max(3, args.repeat // 3))
    row["diffik_s"] = diffik_t
    row["batch"] = {"n": args.batch, "seconds": t_batch, "per_s": args.batch / t_batch}

    if pin is None:
        return row
    model = (
        pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer()) if floating else pin.buildModelFromUrdf(str(path))
    )
    if list(model.names[1:]) != robot.joint_names or (model.nq, model.nv) != (robot.nq, robot.nv):
        sys.exit(f"{name}: joint order or sizes differ: pinocchio {list(model.names[1:])}, diffik {robot.joint_names}")
    data = model.createData()
    pq = [to_pinocchio(robot, q) for q in qs]
    fid = model.getFrameId(jac_frame)
    end_ids = [model.getFrameId(f) for f in ends]
    lwa = pin.LOCAL_WORLD_ALIGNED
    shared = [f for f in robot.frame_names if model.existFrame(f)]

    def pin_all_read(p):
        pin.framesForwardKinematics(model, data, p)
        return [f.homogeneous for f in data.oMf]

    def pin_ends(p):
        pin.forwardKinematics(model, data, p)
        return [pin.updateFramePlacement(model, data, i).homogeneous for i in end_ids]

    def pin_jacobians(p):
        pin.computeJointJacobians(model, data, p)
        pin.updateFramePlacements(model, data)
        return [pin.getFrameJacobian(model, data, i, lwa) for i in end_ids]

    # Same answers (checked on a few configurations before timing).
    for q, p in zip(qs[:20], pq[:20], strict=False):
        pin.framesForwardKinematics(model, data, p)
        poses = dict(zip(robot.frame_names, robot.fk_all(q), strict=True))
        for f in shared:
            if not np.allclose(poses[f], data.oMf[model.getFrameId(f)].homogeneous, atol=1e-12):
                sys.exit(f"{name}: frame {f}: Pinocchio's pose differs from diffik's")
        J = pin.computeFrameJacobian(model, data, p, fid, lwa)
        if not np.allclose(J, robot.jacobian(q, frame=jac_frame), atol=1e-12):
            sys.exit(f"{name}: the Jacobian of {jac_frame} differs from Pinocchio's")
        if not np.allclose(pin_jacobians(p), robot.jacobians(q, list(ends)), atol=1e-12):
            sys.exit(f"{name}: the end frames' Jacobians differ from Pinocchio's")
        if has_com:
            Jc = pin.jacobianCenterOfMass(model, data, p)
            c, Jd = robot.com_jacobian(q, with_com=True)
            same = np.allclose(c, data.com[0], atol=1e-10) and np.allclose(Jd, Jc) and np.allclose(c, robot.com(q))
            if not (same and np.array_equal(Jd, robot.com_jacobian(q))):
                sys.exit(f"{name}: the centre of mass or its Jacobian differs from Pinocchio's")

    pin_t = {
        "fk_all": per_call(lambda p: pin.framesForwardKinematics(model, data, p), pq, args.repeat),
        "fk_all + read oMf": per_call(pin_all_read, pq, args.repeat),
        "jacobian": per_call(lambda p: pin.computeFrameJacobian(model, data, p, fid, lwa), pq, args.repeat),
        "4 end frames' jacobians": per_call(pin_jacobians, pq, args.repeat),
    }
    if has_com:
        pin_t["com + com_jacobian"] = per_call(lambda p: pin.jacobianCenterOfMass(model, data, p), pq, args.repeat)
    row["pinocchio_s"] = pin_t
    row["pinocchio_frames"] = model.nframes
    row["pinocchio_loop_per_s"] = 1.0 / per_call(pin_ends, pq, 1)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--calls", type=int, default=2000)
    ap.add_argument("--batch", type=int, default=100_000)
    ap.add_argument("--robots", default=",".join(ROBOTS), help="comma-separated, of " + ", ".join(ROBOTS))
    ap.add_argument("--json", help="also write the results to this JSON file")
    args = ap.parse_args()
    try:
        import pinocchio as pin

        pin_version = pin.__version__
    except ImportError:
        pin, pin_version = None, None

    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    load0 = os.getloadavg()
    results = {}
    for name in args.robots.split(","):
        r = bench_robot(name, args, pin)
        if r is not None:
            results[name] = r
    load1 = os.getloadavg()

    def us(t):
        return f"{t * 1e6:8.2f}us" if t is not None else f"{'-':>10}"

    print(f"machine: {cpu_name()}, {os.cpu_count()} cores; python {platform.python_version()}")
    print(f"diffik {dk.__version__}; pinocchio {pin_version or 'not installed'}; example-robot-data URDFs")
    print(f"date: {started}; load average {load0[0]:.2f} -> {load1[0]:.2f}; command: python {' '.join(sys.argv)}")
    for name, r in results.items():
        floating = ROBOTS[name][0] or "fixed"
        frames = f"{r['frames']} frames (pinocchio {r.get('pinocchio_frames', '-')})"
        print(f"\n{name}: nq {r['nq']}, nv {r['nv']}, {r['joints']} joints ({floating} base), {frames}")
        print(f"{'single call':<24} {'diffik':>10} {'pinocchio':>10} {'pin/diffik':>10}")
        pin_t = r.get("pinocchio_s", {})
        for call, t in r["diffik_s"].items():
            p = pin_t.get(call)
            ratio = f"{p / t:9.2f}x" if p else f"{'-':>10}"
            print(f"{call:<24} {us(t)} {us(p)} {ratio}")
            if call == "fk_all" and "fk_all + read oMf" in pin_t:
                p = pin_t["fk_all + read oMf"]
                print(f"{'  (pin + read oMf)':<24} {us(t)} {us(p)} {p / t:9.2f}x")
        b = r["batch"]
        line = f"batched fk of 4 end frames, {b['n']} configurations: {b['seconds'] * 1e3:.1f} ms = {b['per_s'] / 1e6:.2f} M/s"
        if "pinocchio_loop_per_s" in r:
            line += f" (pinocchio python loop {r['pinocchio_loop_per_s'] / 1e6:.3f} M/s)"
        print(line)
    if args.json:
        out = {
            "machine": cpu_name(),
            "cores": os.cpu_count(),
            "python": platform.python_version(),
            "diffik": dk.__version__,
            "pinocchio": pin_version,
            "date": started,
            "load_average": [load0[0], load1[0]],
            "argv": sys.argv,
            "robots": results,
        }
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
