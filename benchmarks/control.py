"""Cartesian control step times: diffik's controllers from Python, and its QP controller against pink,
mink and placo on the same QP, in one invocation.

Run:  python benchmarks/control.py [--quick] [--n 500] [--repeat 15] [--batch 10000] [--json out.json]

Robot: the Panda of example-robot-data as 7 arm joints (tip ``panda_link8``; the finger joints made fixed
for every package), loaded by diffik with ``Model.from_urdf``; without example-robot-data, diffik's
built-in Panda and no peers. Samples: N configurations uniform within the limits, targets from FK of
each moved by N(0, 0.01 rad) per joint (a few mm and about 0.02 rad away), so every call solves a new
problem. A step is one Python call returning the rates (n,), result array included; times are
``_timing.per_call`` medians over ``repeat`` passes through the samples. ResolvedRate is given a target
twist too (without one its rates are zero); the other laws get ``target_twist=None``.

The QP (``dk.control.QP(robot)``'s default, built here explicitly): a frame task on ``panda_link8``
(position and orientation cost 1, gain 10/s), a posture task toward the neutral pose (cost 1e-3, gain
1/s), joint position limits (at most half the distance to a limit per step) and velocity limits (the
URDF's), damping 1e-6, dt = 0.01 s. Each peer solves it with prebuilt objects and its recommended
solver (costs and gains converted, see ``_control_peers.py``); its step includes what its user must do
every step:

- pink, mink: ``configuration.update(q)``, ``frame_task.set_target(SE3)`` (the SE3 prebuilt) and
  ``solve_ik(configuration, tasks, dt, solver="daqp", ...)``; pink takes its limits from the model,
  mink gets ``[ConfigurationLimit(model, gain=0.5), VelocityLimit(model, URDF speeds)]``;
- placo (in its own venv, a child process: ``_placo_step.py``): ``robot.state.q = q``,
  ``robot.update_kinematics()``, both targets set, ``solver.solve(True)``.

The "of which" rows time the state and target updates alone. The peers' rates are checked against
diffik's on every sample (see ``agreement``).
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
import _control_peers as cp  # noqa: E402
from _robots import reference_robots  # noqa: E402
from _timing import cpu_name, once, per_call  # noqa: E402

NOISE = 0.01  # rad per joint between a sample's configuration and the one its target comes from
COLLISION = "QP + self-collision + 3 obstacles (collision limit)"
TARGETS = {"clik_us": 2.0, "qp_us": 3.0, "collision_us": 20.0, "pink_ratio": 25.0, "batch_per_s": 1e6}


def samples(robot, n: int, seed: int, noise: float = NOISE):
    """(Q (n, 7), targets (n, 4, 4), twists (n, 6)): configurations within the limits, targets near them."""
    rng = np.random.default_rng(seed)
    Q = robot.random_configurations(n, seed=seed)
    near = np.clip(Q + noise * rng.standard_normal(Q.shape), robot.lower, robot.upper)
    return Q, robot.fk(near), rng.normal(scale=0.1, size=(n, 6))


def qp_controller(robot):
    """The benchmark's QP, spelled out (the same as ``dk.control.QP(robot)``)."""
    c = dk.control
    tasks = [
        c.FrameTask(frame=cp.TIP, position_cost=1.0, orientation_cost=1.0, gain=cp.GAIN),
        c.PostureTask(cost=cp.POSTURE_COST, gain=cp.POSTURE_GAIN),
    ]
    limits = [c.PositionLimit(gain=cp.LIMIT_GAIN), c.VelocityLimit()]
    return c.QP(robot, tasks=tasks, limits=limits, damping=cp.DAMPING)


def collision_qp(robot):
    """The same QP with a collision limit: the Panda's built-in capsules (self-collision pairs) and three
    obstacles about the workspace the samples reach (a ball, a box, a capsule), influence 0.1 m."""
    c, col = dk.control, dk.collision
    cm = col.CollisionModel.builtin(robot)
    for name, shape, xyz in [
        ("ball", col.Sphere(0.06), [0.45, 0.25, 0.35]),
        ("box", col.Box([0.05, 0.05, 0.05]), [0.3, -0.35, 0.5]),
        ("post", col.Capsule(0.04, 0.4), [-0.35, 0.2, 0.4]),
    ]:
        pose = np.eye(4)
        pose[:3, 3] = xyz
        cm.add_obstacle(name, shape, pose)
    tasks = [
        c.FrameTask(frame=cp.TIP, position_cost=1.0, orientation_cost=1.0, gain=cp.GAIN),
        c.PostureTask(cost=cp.POSTURE_COST, gain=cp.POSTURE_GAIN),
    ]
    limits = [c.PositionLimit(gain=cp.LIMIT_GAIN), c.VelocityLimit(), c.CollisionLimit(cm, 0.1, 0.02, 0.5)]
    return c.QP(robot, tasks=tasks, limits=limits, damping=cp.DAMPING)


def controllers(robot) -> dict:
    c = dk.control
    return {
        "ResolvedRate (pinv), target twist given": c.ResolvedRate(robot),
        "CLIK (dls)": c.CLIK(robot, inverse="dls"),
        "CLIK (pinv)": c.CLIK(robot, inverse="pinv"),
        "CLIK (adaptive)": c.CLIK(robot, inverse="adaptive"),
        "JacobianTranspose": c.JacobianTranspose(robot),
        "QP (frame + posture, position + velocity limits)": qp_controller(robot),
        COLLISION: collision_qp(robot),
    }


def rel_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per row |a - b| / |b|."""
    return np.linalg.norm(a - b, axis=1) / np.maximum(np.linalg.norm(b, axis=1), 1e-12)


def agreement(rates: np.ndarray, ours: np.ndarray) -> dict:
    """Relative differences of a peer's rates from diffik's QP, and the share of samples above 1 %.

    The QPs are the same but for the frame task's error measure and placo's position limits. diffik's
    error is ``[p_d - p; axis-angle of R_d R^T]`` in world axes with the world Jacobian; pink's and mink's
    is the SE(3) log of ``T^-1 T_d`` in the frame with ``Jlog6`` times the body Jacobian (translation and
    rotation coupled). The two agree to first order in the error, so the rates differ by a relative
    O(|e|^2): tenths of a percent at this benchmark's few mm, 1e-5 at 1 mrad (the second check against
    pink), more
    near singular configurations, where the small damping lets the rates swing. placo's targets are
    moved along diffik's error, so it matches diffik to rounding, except where a position limit binds:
    placo's limits are hard (the whole distance to the limit per step, not half). Hence the loose
    tolerance: median <= 5 %.
    """
    d = rel_diff(rates, ours)
    out = {"median": float(np.median(d)), "p95": float(np.percentile(d, 95)), "max": float(np.max(d))}
    return out | {"above_1pct": float(np.mean(d > 0.01))}


def run_peers(robot, urdf_path, Q, targets, ours, repeat, placo_python) -> list[dict]:
    """Each peer's medians (us) and agreement with diffik's rates `ours`; a missing or failing peer is
    printed and skipped."""
    q_ref = robot.neutral()
    rows = []
    for name, build in (("pink", cp.pink_peer), ("mink", cp.mink_peer)):
        try:
            label, step, prepare, args = build(urdf_path, robot, q_ref, Q, targets)
            rates = np.array([step(a) for a in args])
            row = {"label": label, "step_us": per_call(step, args, repeat) * 1e6}
            row |= {"prepare_us": per_call(prepare, args, repeat) * 1e6, "agreement": agreement(rates, ours)}
            if name == "pink":
                row["agreement_1mrad"] = small_error_check(robot, urdf_path)
            rows.append(row)
        except Exception as e:  # any failure of a peer is reported, not fatal
            print(f"# {name}: skipped ({type(e).__name__}: {e})")
    try:
        out = cp.placo_run(urdf_path, robot, q_ref, Q, targets, repeat, placo_python)
        label = f"placo {out['placo']} (Pinocchio {out['pinocchio']}, eiquadprog; own venv)"
        row = {"label": label, "step_us": out["step_us"], "prepare_us": out["prepare_us"]}
        row |= {"raw_step_us": out["raw_step_us"], "agreement": agreement(np.array(out["rates"]), ours)}
        rows.append(row)
    except Exception as e:
        print(f"# placo: skipped ({type(e).__name__}: {e})")
    return rows


def small_error_check(robot, urdf_path) -> dict:
    """pink against diffik at targets 1 mrad per joint away: the difference shrinks like |e|^2."""
    Q, targets, _ = samples(robot, 200, 7, noise=1e-3)
    _, step, _, args = cp.pink_peer(urdf_path, robot, robot.neutral(), Q, targets)
    qp = qp_controller(robot)
    ours = np.array([qp.step(q, T, dt=cp.DT) for q, T in zip(Q, targets, strict=True)])
    return agreement(np.array([step(a) for a in args]), ours)


def load_robot():
    """(diffik model, path of the 7-joint arm URDF or None)."""
    refs = [r for r in reference_robots(quiet=True) if r.name == "panda"]
    if not refs:
        print("# example-robot-data is not installed: diffik's built-in Panda, no peers")
        return dk.robots.panda(), None
    path = cp.write_temp(cp.arm_urdf(refs[0].path))
    return dk.Model.from_urdf(path, tip=cp.TIP), path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=500, help="configurations and targets (default 500)")
    ap.add_argument("--repeat", type=int, default=15, help="timed passes through them (default 15)")
    ap.add_argument("--batch", type=int, default=10_000, help="robots in one batched step (default 10000)")
    ap.add_argument("--quick", action="store_true", help="100 samples, 5 passes")
    ap.add_argument("--no-peers", action="store_true", help="diffik only")
    ap.add_argument("--placo-python", default=cp.PLACO_PYTHON, help=f"placo's interpreter (default {cp.PLACO_PYTHON})")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="also write the results to this JSON file")
    args = ap.parse_args()
    if args.quick:
        args.n, args.repeat = min(args.n, 100), min(args.repeat, 5)

    load = os.getloadavg()[0]
    print(f"machine: {cpu_name()}, {os.cpu_count()} cores; python {platform.python_version()}; diffik {dk.__version__}")
    print(
        f"date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average {load:.2f}; command: python {' '.join(sys.argv)}"
    )
    robot, urdf_path = load_robot()
    print(
        f"robot: {robot.name} ({robot.nq} joints, tip {robot.tip}); {args.n} samples, {args.repeat} passes, dt {cp.DT}"
    )
    Q, targets, twists = samples(robot, args.n, args.seed)
    items = list(zip(Q, targets, twists, strict=True))

    us = {}
    for name, ctrl in controllers(robot).items():
        if name.startswith("ResolvedRate"):
            fn = lambda a, s=ctrl.step: s(a[0], a[1], a[2], dt=cp.DT)  # noqa: E731
        else:
            fn = lambda a, s=ctrl.step: s(a[0], a[1], None, dt=cp.DT)  # noqa: E731
        us[name] = per_call(fn, items, args.repeat) * 1e6
    qp_name = "QP (frame + posture, position + velocity limits)"
    qp = qp_controller(robot)
    ours = np.array([qp.step(q, T, dt=cp.DT) for q, T in zip(Q, targets, strict=True)])
    default = dk.control.QP(robot).step(Q, targets, dt=cp.DT)
    if not np.allclose(default, ours, rtol=1e-9, atol=1e-12):
        print("# note: dk.control.QP(robot) differs from the QP spelled out here")

    Qb, Tb, _ = samples(robot, args.batch, args.seed + 1)
    batch = {}
    for name, ctrl in (("CLIK (dls)", dk.control.CLIK(robot)), ("QP", qp)):
        seconds = once(lambda c=ctrl: c.step(Qb, Tb, None, dt=cp.DT), max(3, args.repeat // 3))
        batch[name] = {"n": args.batch, "seconds": seconds, "per_s": args.batch / seconds}

    peers = (
        []
        if args.no_peers or urdf_path is None
        else run_peers(robot, urdf_path, Q, targets, ours, args.repeat, args.placo_python)
    )
    report(us, qp_name, batch, peers)
    if urdf_path is not None:
        os.remove(urdf_path)

    if args.json:
        meta = {"machine": cpu_name(), "cores": os.cpu_count(), "python": platform.python_version(), "load": load}
        meta |= {"diffik": dk.__version__, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}
        results = {"robot": robot.name, "n": args.n, "repeat": args.repeat, "dt": cp.DT, "diffik_us": us}
        results |= {"batch": batch, "peers": peers, "targets": TARGETS}
        with open(args.json, "w") as f:
            json.dump(meta | {"argv": sys.argv, "results": results}, f, indent=1)


def report(us: dict, qp_name: str, batch: dict, peers: list[dict]) -> None:
    """The table: medians, ratios to diffik's QP, agreement, then the targets."""
    qp = us[qp_name]
    print(f"\n  {'method':<62} {'median us':>10} {'/ diffik QP':>12}")
    for name, t in us.items():
        print(f"  {'diffik ' + name:<62} {t:10.2f} {t / qp:11.2f}x")
    for p in peers:
        print(f"  {p['label'] + ', step':<62} {p['step_us']:10.2f} {p['step_us'] / qp:11.1f}x")
        print(f"  {'  of which state and target updates':<62} {p['prepare_us']:10.2f}")
        if "raw_step_us" in p:
            label = "  step with targets as given (dead-beat, another QP)"
            print(f"  {label:<62} {p['raw_step_us']:10.2f} {p['raw_step_us'] / qp:11.1f}x")
    for name, b in batch.items():
        print(f"  diffik {name}, batch of {b['n']:,}: {b['seconds'] * 1e3:.2f} ms = {b['per_s'] / 1e6:.2f} M steps/s")

    print("\n  rates against diffik's QP, |peer - diffik| / |diffik| per sample:")
    for p in peers:
        for key in ("agreement", "agreement_1mrad"):
            if key in p:
                a = p[key]
                ok = "agree" if a["median"] <= 0.05 else "DIFFER"
                where = "targets 1 mrad per joint away" if key.endswith("mrad") else "benchmark targets"
                print(
                    f"  {p['label'].split()[0]:<6} {where:<30} median {a['median']:.1e}, p95 {a['p95']:.1e}, "
                    f"max {a['max']:.1e}, {100 * a['above_1pct']:.1f} % above 1 %: {ok}"
                )

    clik = us["CLIK (dls)"]
    by = {p["label"].split()[0]: p["step_us"] for p in peers}
    nan = float("nan")
    checks = [
        (f"CLIK (dls) step <= {TARGETS['clik_us']} us", clik <= TARGETS["clik_us"], f"{clik:.2f} us"),
        (f"QP step <= {TARGETS['qp_us']} us", qp <= TARGETS["qp_us"], f"{qp:.2f} us"),
        (
            f"QP with collisions <= {TARGETS['collision_us']} us",
            us[COLLISION] <= TARGETS["collision_us"],
            f"{us[COLLISION]:.2f} us",
        ),
        ("QP step <= placo's", by["placo"] >= qp if "placo" in by else None, f"placo {by.get('placo', nan):.2f} us"),
        (
            f"QP >= {TARGETS['pink_ratio']:.0f}x faster than pink",
            by["pink"] / qp >= TARGETS["pink_ratio"] if "pink" in by else None,
            f"{by.get('pink', nan) / qp:.1f}x",
        ),
        (
            "batched CLIK >= 1 M steps/s",
            batch["CLIK (dls)"]["per_s"] >= TARGETS["batch_per_s"],
            f"{batch['CLIK (dls)']['per_s'] / 1e6:.2f} M/s",
        ),
    ]
    print("\n  targets:")
    for what, ok, value in checks:
        state = "not measured" if ok is None else ("met" if ok else "NOT met")
        print(f"  {what:<40} {value:>14}  {state}")


if __name__ == "__main__":
    main()
