"""FK and Jacobian speed: diffik against Pinocchio, in one process, on the Panda URDF.

Run:  python benchmarks/kinematics.py [--repeat 15] [--batch 100000]

Prints per-call medians (over repeats of a timed loop) and the ratios peer / diffik
(> 1 means diffik is faster).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys

import diffik as dk

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "python", "tests"))
from conftest import find_data_file  # noqa: E402

sys.path.insert(0, os.path.dirname(__file__))
from _timing import cpu_name, once, per_call  # noqa: E402

PANDA = ("cmeel.prefix", "share", "example-robot-data", "robots", "panda_description", "urdf", "panda.urdf")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--calls", type=int, default=5000)
    ap.add_argument("--batch", type=int, default=100_000)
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

        model = pin.buildModelFromUrdf(str(path))
        data = model.createData()
        fid = model.getFrameId("panda_link8")
        idx = [model.joints[model.getJointId(n)].idx_q for n in robot.joint_names]
        pq = []
        for q in qs:
            full = pin.neutral(model)
            full[idx] = q
            pq.append(full)
        lwa = pin.LOCAL_WORLD_ALIGNED
        peers["fk (tip pose)"] = per_call(lambda q: pin.framesForwardKinematics(model, data, q), pq, args.repeat)
        peers["jacobian (world)"] = per_call(
            lambda q: pin.computeFrameJacobian(model, data, q, fid, lwa), pq, args.repeat
        )

        def pin_fk_jac(q):
            pin.framesForwardKinematics(model, data, q)
            return data.oMf[fid].homogeneous, pin.computeFrameJacobian(model, data, q, fid, lwa)

        peers["fk + jacobian"] = per_call(pin_fk_jac, pq, args.repeat)
        pin_version = pin.__version__
    except ImportError:
        pin_version = None

    QB = robot.random_configurations(args.batch, seed=1)
    t_batch = once(lambda: robot.fk_jacobian(QB), max(3, args.repeat // 3))

    print(f"machine: {cpu_name()}, {os.cpu_count()} cores; python {platform.python_version()}")
    print(f"diffik {dk.__version__}; pinocchio {pin_version or 'not installed'}; Panda URDF of example-robot-data")
    print(f"{'single call':<20} {'diffik':>10} {'pinocchio':>10} {'ratio':>7}")
    for name, t in rows:
        p = peers.get(name)
        ratio = f"{p / t:6.2f}x" if p else "    -"
        ptxt = f"{p * 1e6:8.2f}us" if p else "       -"
        print(f"{name:<20} {t * 1e6:8.2f}us {ptxt} {ratio}")
    rate = args.batch / t_batch
    print(f"batched fk + jacobian, {args.batch} configurations: {t_batch * 1e3:.1f} ms = {rate / 1e6:.2f} M/s")
    if pin_version:
        sample = qs[: min(len(qs), 20000)]
        t_pin = per_call(pin_fk_jac, pq[: len(sample)], 1)
        print(f"  pinocchio python loop: {1 / t_pin / 1e6:.3f} M/s; ratio {rate * t_pin:.1f}x")


if __name__ == "__main__":
    main()
