"""Whole-body QP step times: diffik's QP controller on Talos (free-flyer) from Python, against pink and mink
on the same problem, in one process.

Run:  python benchmarks/wholebody.py [--steps 300] [--repeat 5] [--json out.json]

Robot: example-robot-data's talos_reduced.urdf on a free-flyer (nq = 39, nv = 38) in the ``half_sitting``
stance of its SRDF (knees and elbows bent, no joint at a limit). The problem: both hands (``gripper_{left,right}_base_link``) follow targets moving along small
circles (3 cm radius in the sagittal plane, centred 5 cm ahead of and 3 cm above where each hand
starts, one turn in ``steps * dt``; orientations kept), frame tasks of cost 1 and gain 5/s; both soles
held (diffik: ``FixedFrame(gain=0.5)``, twelve equality rows; pink and mink: frame tasks of cost 1e4
in diffik's units, as their users hold feet); the centre of mass held where it starts (cost 10, gain
2/s); a light posture task on the actuated joints (cost 1e-3, gain 1/s); joint position limits (half
the distance per step) and velocity limits (the URDF's); damping 1e-6; dt = 0.01 s.

Samples: the configurations of a closed loop run by diffik along the path (``robot.integrate``), with
each step's hand targets. Every package is stepped through the same samples in order (so diffik's
controller sees the configurations it produced). A step is what the user does each cycle: diffik
``left.set_target(T); right.set_target(T); qp.step(q, dt=dt)`` (the returned (nv,) array included);
pink and mink ``configuration.update(q)``, both ``set_target(SE3)`` (SE3 prebuilt) and
``solve_ik(..., solver="daqp")``. Each call is timed on its own (``perf_counter_ns``); the figures are
the median and 90th percentile over ``repeat`` passes through the samples, after one warm-up pass.

Agreement: the hands' world twists ``J_hand v`` (6,) at the first sample, of each peer against
diffik's (formulations differ: soft feet there, equality rows here).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

import numpy as np

import diffik as dk
from diffik.control import QP, ComTask, FixedFrame, FrameTask, PositionLimit, PostureTask, VelocityLimit

sys.path.insert(0, os.path.dirname(__file__))
import _wholebody_peers as wp  # noqa: E402
from _robots import WHOLE, find_data_file  # noqa: E402
from _timing import cpu_name  # noqa: E402

TARGETS = {"step_us": 8.0, "pink_ratio": 20.0}


def stance(robot, urdf_path) -> np.ndarray:
    """Talos's ``half_sitting`` of its SRDF (talos_data/srdf/talos.srdf): knees bent, elbows bent."""
    srdf = pathlib.Path(urdf_path).parents[1] / "srdf" / "talos.srdf"
    q = robot.neutral()
    state = ET.parse(srdf).getroot().find("group_state[@name='half_sitting']")
    for joint in state.findall("joint"):
        values = [float(v) for v in joint.get("value").split()]
        a = robot.idx_q(joint.get("name"))
        q[a : a + len(values)] = values  # the free-flyer's (x y z qx qy qz qw), as diffik's
    return q


def build(robot, q0):
    """diffik's QP of the problem and its two hand task handles."""
    hands = [FrameTask(h, gain=wp.HAND_GAIN, target=robot.fk(q0, h)) for h in wp.HANDS]
    actuated = [n for n in robot.joint_names if n != "root_joint"]
    tasks = [
        *hands,
        ComTask(cost=wp.COM_COST, gain=wp.COM_GAIN),
        PostureTask(q0, cost=wp.POSTURE_COST, gain=wp.POSTURE_GAIN, joints=actuated),
    ]
    limits = [
        PositionLimit(wp.LIMIT_GAIN),
        VelocityLimit(),
        FixedFrame(wp.FEET[0], gain=wp.FOOT_GAIN),
        FixedFrame(wp.FEET[1], gain=wp.FOOT_GAIN),
    ]
    return QP(robot, tasks=tasks, limits=limits, damping=wp.DAMPING), hands


def path_targets(robot, q0, steps: int) -> np.ndarray:
    """(steps, 2, 4, 4): each hand's target along its circle."""
    out = np.empty((steps, 2, 4, 4))
    for h, hand in enumerate(wp.HANDS):
        T0 = robot.fk(q0, hand)
        centre = T0[:3, 3] + [0.05, 0.0, 0.03]
        for k in range(steps):
            a = 2 * np.pi * k / steps
            T = T0.copy()
            T[:3, 3] = centre + 0.03 * np.array([np.cos(a), 0.0, np.sin(a)]) - [0.03, 0.0, 0.0]
            out[k, h] = T
    return out


def closed_loop(robot, q0, targets):
    """The configurations diffik's QP moves through along the path: [(q, (T_left, T_right))]."""
    qp, hands = build(robot, q0)
    q, out, statuses = q0.copy(), [], set()
    for Ts in targets:
        out.append((q.copy(), (Ts[0], Ts[1])))
        hands[0].set_target(Ts[0])
        hands[1].set_target(Ts[1])
        r = qp.solve(q, dt=wp.DT)
        statuses.add(r.status)
        q = robot.integrate(q, r.q_dot * wp.DT)
    return out, statuses


def timed(step, count: int, repeat: int) -> np.ndarray:
    """Seconds of each call of step(k), k over the samples, `repeat` passes after one warm-up pass."""
    for k in range(count):
        step(k)
    times = np.empty(repeat * count)
    clock = time.perf_counter_ns
    i = 0
    for _ in range(repeat):
        for k in range(count):
            t0 = clock()
            step(k)
            times[i] = clock() - t0
            i += 1
    return times * 1e-9


def summary(times: np.ndarray) -> dict:
    return {"median_us": 1e6 * float(np.median(times)), "p90_us": 1e6 * float(np.percentile(times, 90))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300, help="samples along the path")
    ap.add_argument("--repeat", type=int, default=5, help="timed passes through the samples")
    ap.add_argument("--json", help="write the figures here")
    args = ap.parse_args()

    path = find_data_file(*WHOLE["talos"])
    if path is None:
        print("example-robot-data is not installed (pip install example-robot-data): no Talos; skipped")
        return
    robot = dk.Model.from_urdf(str(path), floating_base="free")
    q0 = stance(robot, path)
    samples, statuses = closed_loop(robot, q0, path_targets(robot, q0, args.steps))
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    print(f"# {time.strftime('%Y-%m-%d')}  commit {commit}  CPU {cpu_name()}  load {os.getloadavg()[0]:.2f}")
    print(f"# Talos nq={robot.nq} nv={robot.nv}, {len(samples)} samples, statuses {sorted(statuses)}")

    qp, hands = build(robot, q0)

    def dk_step(k):
        q, (tl, tr) = samples[k]
        hands[0].set_target(tl)
        hands[1].set_target(tr)
        return qp.step(q, dt=wp.DT)

    def dk_hands(k, v):
        q = samples[k][0]
        return np.array([robot.jacobian(q, h) @ v for h in wp.HANDS])

    rows = {"diffik": (f"diffik {dk.__version__}", dk_step, dk_hands)}
    for name, make in (("pink", wp.pink_peer), ("mink", wp.mink_peer)):
        try:
            rows[name] = make(str(path), robot, q0, samples)
        except ImportError as e:
            print(f"# {name}: not installed ({e}); skipped")

    # first-step agreement, each from a fresh start at sample 0
    first = {}
    for name, (_, step, hand_v) in rows.items():
        if name == "diffik":
            fresh, fresh_hands = build(robot, q0)
            fresh_hands[0].set_target(samples[0][1][0])
            fresh_hands[1].set_target(samples[0][1][1])
            v = fresh.step(samples[0][0], dt=wp.DT)
        else:
            v = step(0)
        first[name] = hand_v(0, np.asarray(v))

    figures = {"date": time.strftime("%Y-%m-%d"), "commit": commit, "load": os.getloadavg()[0], "rows": {}}
    base = None
    print(f"\n{'package':<46} {'median us':>10} {'p90 us':>9} {'x diffik':>9}")
    for name, (label, step, _) in rows.items():
        if name == "diffik":
            qp, hands = build(robot, q0)  # a fresh controller for the timed passes
        s = summary(timed(step, len(samples), args.repeat))
        base = base or s["median_us"]
        s["ratio"] = s["median_us"] / base
        figures["rows"][name] = {"label": label, **s}
        print(f"{label:<46} {s['median_us']:>10.1f} {s['p90_us']:>9.1f} {s['ratio']:>9.1f}")

    print("\nfirst step: hand twists J_hand v (world, [m/s; rad/s]) against diffik's")
    for name, tw in first.items():
        if name == "diffik":
            print(f"  diffik  left {np.round(tw[0], 4)}  right {np.round(tw[1], 4)}")
            continue
        d = np.abs(tw - first["diffik"]).max(axis=1)
        rel = d / np.abs(first["diffik"]).max(axis=1)
        figures["rows"][name]["first_step_hand_diff"] = d.tolist()
        print(f"  {name:<6}  max |difference| left {d[0]:.2e}, right {d[1]:.2e} ({100 * rel.max():.1f} % of diffik's)")

    dk_us = figures["rows"]["diffik"]["median_us"]
    met = [
        f"step {dk_us:.1f} us (target <= {TARGETS['step_us']:.0f}): {'met' if dk_us <= TARGETS['step_us'] else 'NOT met'}"
    ]
    if "pink" in figures["rows"]:
        ratio = figures["rows"]["pink"]["ratio"]
        ok = ratio >= TARGETS["pink_ratio"]
        met.append(f"pink / diffik {ratio:.1f}x (target >= {TARGETS['pink_ratio']:.0f}x): {'met' if ok else 'NOT met'}")
    print("\n" + "\n".join(met))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(figures, f, indent=1)


if __name__ == "__main__":
    main()
