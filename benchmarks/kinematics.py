"""FK and Jacobian speed: diffik against Pinocchio, in one process, on the Panda URDF.

Run:  python benchmarks/kinematics.py [--repeat 15] [--batch 100000] [--json out.json]

Prints per-call medians (over repeats of a timed loop) and the ratios peer / diffik
(> 1 means diffik is faster). Pinocchio is called as its users call it for one frame: on the model
reduced to the arm's 7 joints (``buildReducedModel``, the fingers locked at neutral), FK as
``forwardKinematics`` + ``updateFramePlacement`` of the one tip frame, the Jacobian as
``computeFrameJacobian(..., LOCAL_WORLD_ALIGNED)`` (which runs its own joint-Jacobian pass).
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
from _robots import find_data_file  # noqa: E402
from _timing import cpu_name, once, per_call  # noqa: E402

PANDA = ("cmeel.prefix", "share", "example-robot-data", "robots", "panda_description", "urdf", "panda.urdf")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--calls", type=int, default=5000)
    ap.add_argument("--batch", type=int, default=100_000)
    ap.add_argument("--json", help="also write the results to this JSON file")
    args = ap.parse_args()

    path = find_data_file(*PANDA)
    if path is None:
        sys.exit("example-robot-data is not installed: pip install example-robot-data")
    robot = dk.Model.from_urdf(str(path), tip="panda_link8")
    Q = robot.random_configurations(args.calls, seed=0)
    qs = list(Q)

    rows = []
    rows.append(("fk (tip pose)", per_call(robot.fk, qs, args.repeat)))
    rows.append(("jacobian (world)", per_call(robot.jacobian, qs, args.repeat)))
    rows.append(("fk + jacobian", per_call(robot.fk_jacobian, qs, args.repeat)))

    peers = {}
    try:
        import pinocchio as pin

        full = pin.buildModelFromUrdf(str(path))
        keep = set(robot.joint_names)
        lock = [full.getJointId(n) for n in full.names[1:] if n not in keep]
        model = pin.buildReducedModel(full, lock, pin.neutral(full))
        if list(model.names[1:]) != list(robot.joint_names):
            sys.exit(f"joint order differs: pinocchio {list(model.names[1:])}, diffik {robot.joint_names}")
        data = model.createData()
        fid = model.getFrameId("panda_link8")
        pq = [np.ascontiguousarray(q) for q in qs]
        lwa = pin.LOCAL_WORLD_ALIGNED
        # Same answers as diffik's (checked on a few configurations before timing).
        for q in pq[:20]:
            pin.forwardKinematics(model, data, q)
            T = pin.updateFramePlacement(model, data, fid).homogeneous
            J = pin.computeFrameJacobian(model, data, q, fid, lwa)
            if not (np.allclose(T, robot.fk(q), atol=1e-12) and np.allclose(J, robot.jacobian(q), atol=1e-12)):
                sys.exit("Pinocchio's FK or Jacobian differs from diffik's")

        def pin_fk(q):
            pin.forwardKinematics(model, data, q)
            return pin.updateFramePlacement(model, data, fid).homogeneous

        def pin_fk_jac(q):
            pin.forwardKinematics(model, data, q)
            T = pin.updateFramePlacement(model, data, fid).homogeneous
            return T, pin.computeFrameJacobian(model, data, q, fid, lwa)

        peers["fk (tip pose)"] = per_call(pin_fk, pq, args.repeat)
        peers["jacobian (world)"] = per_call(
            lambda q: pin.computeFrameJacobian(model, data, q, fid, lwa), pq, args.repeat
        )
        peers["fk + jacobian"] = per_call(pin_fk_jac, pq, args.repeat)
        pin_version = pin.__version__
    except ImportError:
        pin_version = None

    QB = robot.random_configurations(args.batch, seed=1)
    t_batch = once(lambda: robot.fk_jacobian(QB), max(3, args.repeat // 3))

    print(f"machine: {cpu_name()}, {os.cpu_count()} cores; python {platform.python_version()}")
    print(f"diffik {dk.__version__}; pinocchio {pin_version or 'not installed'}; Panda URDF of example-robot-data")
    if pin_version:
        print("pinocchio: reduced 7-joint model, forwardKinematics + updateFramePlacement, computeFrameJacobian")
    print(f"{'single call':<20} {'diffik':>10} {'pinocchio':>10} {'ratio':>7}")
    for name, t in rows:
        p = peers.get(name)
        ratio = f"{p / t:6.2f}x" if p else "    -"
        ptxt = f"{p * 1e6:8.2f}us" if p else "       -"
        print(f"{name:<20} {t * 1e6:8.2f}us {ptxt} {ratio}")
    rate = args.batch / t_batch
    print(f"batched fk + jacobian, {args.batch} configurations: {t_batch * 1e3:.1f} ms = {rate / 1e6:.2f} M/s")
    t_pin = None
    if pin_version:
        sample = pq[: min(len(pq), 20000)]
        t_pin = per_call(pin_fk_jac, sample, 1)
        print(f"  pinocchio python loop: {1 / t_pin / 1e6:.3f} M/s; ratio {rate * t_pin:.1f}x")
    if args.json:
        out = {
            "machine": cpu_name(),
            "cores": os.cpu_count(),
            "python": platform.python_version(),
            "diffik": dk.__version__,
            "pinocchio": pin_version,
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "argv": sys.argv,
            "single_call_us": {
                name: {"diffik": t * 1e6, "pinocchio": peers[name] * 1e6 if name in peers else None} for name, t in rows
            },
            "batch": {"n": args.batch, "seconds": t_batch, "per_s": rate},
            "pinocchio_loop_per_s": 1 / t_pin if t_pin else None,
        }
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
