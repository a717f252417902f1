"""The ``diffik`` command: built-in robots and their kinematics from the shell.

Errors print one line on stderr. Exit status: 0 done; 1 not converged (``ik``); 2 bad input;
3 the output could not be written (a full disk); 130 interrupted (Ctrl-C); 141 the reader of
the output went away (``diffik fk panda --json | head -c 10``), as for tools killed by SIGPIPE.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import pathlib
import sys
from typing import Any

import numpy as np

from . import __version__, robots
from . import _cli_input as cli_input
from ._errors import DiffikError, InvalidParameterError


def _load(name: str):
    return robots.load(name)


def _robot(args: argparse.Namespace):
    """The robot of a subcommand: a built-in name or a URDF path, with --base/--tip for a URDF."""
    return cli_input.load(
        args.robot, getattr(args, "base", None), getattr(args, "tip", None), getattr(args, "floating_base", None)
    )


def _label(source: str) -> str:
    """How the output names the robot: the built-in's name, or the URDF file's name."""
    return source if cli_input.is_builtin(source) else pathlib.Path(source).name


def _cmd_robots(args: argparse.Namespace) -> int:
    rows = []
    for name in robots.names():
        r = _load(name)
        rows.append({"name": name, "nq": r.nq, "base": r.base, "tip": r.tip, "joints": r.joint_names})
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    width = max(len(r["name"]) for r in rows)
    print(f"{'robot':<{width}}  nq  base -> tip")
    for r in rows:
        print(f"{r['name']:<{width}}  {r['nq']:>2}  {r['base']} -> {r['tip']}")
    return 0


def _pose_fields(T: np.ndarray) -> dict:
    from_matrix = _rpy_from_matrix(T[:3, :3])
    return {
        "position": T[:3, 3].tolist(),
        "rpy": from_matrix,
        "matrix": T.tolist(),
    }


def _rpy_from_matrix(R: np.ndarray) -> list[float]:
    """Roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)), radians."""
    pitch = float(np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0])))
    roll = float(np.arctan2(R[2, 1], R[2, 2]))
    yaw = float(np.arctan2(R[1, 0], R[0, 0]))
    return [roll, pitch, yaw]


def _cmd_fk(args: argparse.Namespace) -> int:
    robot = _robot(args)
    cli_input.finite("q", args.q)
    q = np.array(args.q, dtype=float) if args.q else robot.neutral()
    if q.shape != (robot.nq,):
        raise InvalidParameterError(f"{cli_input.q_layout(robot)}; got {q.size} (or give none: the neutral pose)")
    angular = cli_input.angular(robot)
    if args.degrees and args.q:
        q = np.where(angular, np.deg2rad(q), q) if q.shape == angular.shape else np.deg2rad(q)
    T = robot.fk(q, frame=args.frame) + 0.0  # + 0.0 turns -0.0 into 0.0
    cli_input.warn_outside_limits(robot, q, degrees=args.degrees)
    frame = args.frame or robot.tip
    q_out = np.where(angular, np.rad2deg(q), q) if args.degrees else q
    if args.json:
        out = {
            "robot": _label(args.robot),
            "frame": frame,
            "base": robot.base,
            "q": (q_out + 0.0).tolist(),
            "degrees": bool(args.degrees),
            **_pose_fields(T),
        }
        print(json.dumps(out, indent=2))
        return 0
    np.set_printoptions(precision=6, suppress=True)
    p = _no_negative_zeros(T[:3, 3])
    rpy = _no_negative_zeros(_angles(_rpy_from_matrix(T[:3, :3]), args.degrees))
    unit = "deg" if args.degrees else "rad or m"
    print(
        f"{_label(args.robot)}: pose of '{frame}' in '{robot.base}' at q ({unit}) = {np.array2string(_no_negative_zeros(q_out), separator=', ')}"
    )
    print(f"position (m):   x={p[0]:.6f}  y={p[1]:.6f}  z={p[2]:.6f}")
    print(f"rpy ({_angle_unit(args.degrees)}):      roll={rpy[0]:.6f}  pitch={rpy[1]:.6f}  yaw={rpy[2]:.6f}")
    print("homogeneous transform:")
    print(_no_negative_zeros(T))
    return 0


def _angles(rpy: list[float], degrees: bool) -> np.ndarray:
    return np.rad2deg(rpy) if degrees else np.array(rpy)


def _angle_unit(degrees: bool) -> str:
    return "deg" if degrees else "rad"


def _no_negative_zeros(a: np.ndarray) -> np.ndarray:
    """``a`` for printing to six decimals: values that would print as -0.000000 (or -0.) shown as 0."""
    a = np.asarray(a, dtype=float)
    return np.where(np.abs(a) < 5e-7, 0.0, a) + 0.0


def _self_collision(robot, name: str):
    """The built-in capsules of a built-in robot (its self-collision pairs)."""
    from .collision import CollisionModel

    try:
        return CollisionModel.builtin(robot)
    except Exception as e:  # the robot has no built-in capsules: say which do
        raise SystemExit(f"diffik ik: --avoid-self-collision needs built-in capsules, which {name!r} lacks: {e}") from e


def _cmd_ik(args: argparse.Namespace) -> int:
    from .ik import ik, target_pose

    robot = _robot(args)
    for flag in ("xyz", "rpy", "quat", "q0"):
        cli_input.finite(f"--{flag}", getattr(args, flag))
    cli_input.warn_unit_quaternion(args.quat)
    rpy = args.rpy
    if rpy is not None and args.degrees:
        rpy = np.deg2rad(rpy).tolist()
    target = target_pose(args.xyz, rpy=rpy, quat=args.quat)
    task = args.task or ("full" if (args.rpy is not None or args.quat is not None) else "position")
    q0 = None
    if args.q0 is not None:
        q0 = np.array(args.q0, dtype=float)
        if args.degrees:
            q0 = np.deg2rad(q0)
    options = {
        "method": args.method,
        "frame": args.frame,
        "task": task,
        "tolerance": args.tolerance,
        "max_time": args.max_time or None,
        "seed": args.seed,
        "objective": args.objective,
        "collision": _self_collision(robot, args.robot) if args.avoid_self_collision else None,
        "min_distance": args.min_distance,
    }
    # First use builds the model's pose library for this frame (where searches without q0 start): timed
    # apart, by a one-iteration search, so that the time printed is the solve's own.
    setup = ik(robot, target, None, **{**options, "objective": "first", "max_iterations": 1, "max_restarts": 0})
    res = ik(robot, target, q0, **options)
    frame = args.frame or robot.tip
    reached = robot.fk(res.q, frame=args.frame)
    q_out = np.rad2deg(res.q) if args.degrees else res.q
    if args.json:
        out = {
            "robot": _label(args.robot),
            "frame": frame,
            "base": robot.base,
            "task": task,
            "target": target.tolist(),
            "q": q_out.tolist(),
            "degrees": bool(args.degrees),
            "success": bool(res.success),
            "status": res.status,
            "position_error": res.position_error,
            "rotation_error": res.rotation_error,
            "iterations": res.iterations,
            "restarts": res.restarts,
            "elapsed": res.elapsed,
            "setup": setup.elapsed,
            "reached": _pose_fields(reached),
        }
        if not res.success:
            out["hint"] = _miss_hint(robot, args.frame, target, res)
        print(json.dumps(out, indent=2))
        return 0 if res.success else 1
    np.set_printoptions(precision=6, suppress=True)
    unit = "deg" if args.degrees else "rad or m"
    p = _no_negative_zeros(reached[:3, 3])
    rpy_r = _no_negative_zeros(_angles(_rpy_from_matrix(reached[:3, :3]), args.degrees))
    print(f"{_label(args.robot)}: IK of '{frame}' in '{robot.base}', task {task}: {res.status}")
    print(f"q ({unit}): {np.array2string(_no_negative_zeros(q_out), separator=', ')}")
    print(f"position error: {res.position_error:.3e} m   rotation error: {res.rotation_error:.3e} rad")
    print(
        f"iterations: {res.iterations}   restarts: {res.restarts}   time: {res.elapsed * 1e6:.1f} us "
        f"(first-use set-up apart: {setup.elapsed * 1e6:.1f} us)"
    )
    print(f"reached (m):    x={p[0]:.6f}  y={p[1]:.6f}  z={p[2]:.6f}")
    print(f"reached ({_angle_unit(args.degrees)}):  roll={rpy_r[0]:.6f}  pitch={rpy_r[1]:.6f}  yaw={rpy_r[2]:.6f}")
    if not res.success:
        print(f"diffik: not converged ({res.status}); {_miss_hint(robot, args.frame, target, res)}", file=sys.stderr)
        return 1
    return 0


def _miss_hint(robot, frame, target: np.ndarray, res) -> str:
    """Why an IK call may have failed, in words: out of reach (with the distances), or how far the best
    configuration found is from the target."""
    best = (
        f"the best configuration found is {res.position_error:.3g} m and {res.rotation_error:.3g} rad from the target"
    )
    try:
        centre, radius = robot.reach(frame)
    except DiffikError:
        return best
    distance = float(np.linalg.norm(target[:3, 3] - centre))
    if distance > radius:
        return (
            f"the target is out of reach: {distance:.3f} m from the first joint, which the arm reaches to at most "
            f"{radius:.3f} m; {best}"
        )
    return f"{best} (the target is within the arm's reach sphere, {distance:.3f} of {radius:.3f} m)"


def _cmd_reach(args: argparse.Namespace) -> int:
    from . import reach

    if args.plot:
        return _reach_plot(args)
    if not args.robot:
        raise InvalidParameterError("give a ROBOT or --plot MAP (see 'diffik reach --help')")
    robot = _robot(args)
    region = None if args.region is None else (args.region[:3], args.region[3:])
    options: dict[str, Any] = {"task": "position"} if args.position else {}
    if args.max_restarts is not None:
        options["max_restarts"] = args.max_restarts
    m = reach.map(
        robot,
        region=region,
        resolution=args.resolution,
        orientations=args.orientations,
        frame=args.frame,
        executor="ray" if args.ray else "local",
        address=None if args.ray in (None, "local") else args.ray,
        chunk_size=args.chunk_size,
        checkpoint=args.checkpoint,
        progress=not args.no_progress,
        seed=args.seed,
        approach=args.approach,
        **options,
    )
    out = args.out or f"reach-{pathlib.Path(_label(args.robot)).stem}.npz"
    m.save(out)
    meta = m.meta
    nx, ny, nz = m.grid.shape
    rate = meta["queries"] / meta["elapsed"] if meta["elapsed"] > 0 else float("inf")
    print(
        f"{_label(args.robot)}: {nx} x {ny} x {nz} voxels of {m.resolution:g} m, {len(m.rotations)} orientations ({meta['orientation_set']})"
    )
    print(
        f"queries: {meta['queries']}  proved out of reach: {meta['filtered']}  solved: {meta['solved']}  "
        f"voxels reached: {int((m.reachability > 0).sum())}"
    )
    print(f"time: {meta['elapsed']:.2f} s ({rate:,.0f} queries/s, {meta['chunks_resumed']} chunks resumed)")
    print(f"map written to {out}")
    return 0


def _reach_plot(args: argparse.Namespace) -> int:
    from . import plots, reach

    m = reach.load(args.plot)
    robot = None  # the outline is drawn for a built-in robot whose model is the map's (same hash)
    name = m.meta.get("robot")
    if name in robots.names() and reach.model_hash(_load(name)) == m.meta.get("model_hash"):
        robot = _load(name)
    out = pathlib.Path(args.out or pathlib.Path(args.plot).with_suffix(""))
    out.mkdir(parents=True, exist_ok=True)
    centre = robot.reach()[0] if robot is not None else np.mean([m.grid.axis(i)[[0, -1]] for i in range(3)], axis=1)
    for axis, value in (("z", centre[2]), ("y", centre[1]), ("x", centre[0])):
        path = out / f"reach_{axis}.png"
        plots.plot_reach_slice(m, axis, float(value), robot=robot, path=str(path))
        print(path)
    path = out / "reach_manipulability_y.png"
    plots.plot_reach_slice(m, "y", float(centre[1]), robot=robot, path=str(path), quantity="manipulability")
    print(path)
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from . import demo

    return demo.command(args.out, robot=args.robot, quick=args.quick, plots=not args.no_plots)


def _demo_robots() -> list[str]:
    from . import demo

    return list(demo.ROBOTS)


def _extra_command(layer: str):
    """The ``_command`` module of an optional layer (sim, viewer), or None after saying what is missing."""
    try:
        return importlib.import_module(f".{layer}._command", __package__)
    except ImportError as e:
        print(f"diffik: error: {e}", file=sys.stderr)
        return None


def _cmd_sim(args: argparse.Namespace) -> int:
    if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"  # MuJoCo's offscreen renderer without a display
    _command = _extra_command("sim")
    if _command is None:
        return EXIT_BAD_INPUT
    return _command.command(
        args.robot,
        base=args.base,
        tip=args.tip,
        controller=args.controller,
        duration=args.duration,
        out=args.out,
        rate=args.rate,
        actuator=args.actuator,
        radius=args.radius,
        video=not args.no_video,
    )


def _cmd_view(args: argparse.Namespace) -> int:
    _command = _extra_command("viewer")
    if _command is None:
        return EXIT_BAD_INPUT
    return _command.command(
        args.robot,
        port=args.port,
        host=args.host,
        controller=args.controller,
        base=args.base,
        tip=args.tip,
        package_dirs=args.package_dir,
        floating_base=args.floating_base,
        frames=_frame_list(args.frames),
        fixed=_frame_list(args.fixed),
    )


def _frame_list(text: str | None) -> list[str] | None:
    """``a,b`` -> ["a", "b"]; None stays None."""
    return None if text is None else [n.strip() for n in text.split(",") if n.strip()]


ROBOT_HELP = "a built-in robot (see 'diffik robots') or the path of a URDF file"


def _robot_arguments(p: argparse.ArgumentParser, optional: bool = False, note: str = "") -> None:
    """ROBOT (a built-in name or a URDF path) and the URDF's --base and --tip."""
    if optional:
        p.add_argument("robot", nargs="?", help=ROBOT_HELP + note)
    else:
        p.add_argument("robot", help=ROBOT_HELP + note)
    p.add_argument("--base", help="URDF: the chain's base link (default: the root)")
    p.add_argument("--tip", help="URDF: the chain's tip link (needed when the tree has several leaves)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="diffik",
        description="Jacobian-based robot kinematics on the built-in robots (nothing to download).",
    )
    parser.add_argument("--version", action="version", version=f"diffik {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("robots", help="list the built-in robots and their joint counts")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=_cmd_robots)

    p = sub.add_parser("fk", help="forward kinematics: the pose of a frame at joint values q")
    _robot_arguments(p)
    p.add_argument(
        "--floating-base",
        choices=["free", "planar"],
        help="URDF: the whole tree on a moving base; q then starts with the base's values (free: x y z, m, and "
        "the quaternion qx qy qz qw; planar: x y, m, and yaw, rad), then the joints in the model's order",
    )
    p.add_argument("q", nargs="*", type=float, default=[], help="joint values, rad or m (default: the neutral pose)")
    p.add_argument("--frame", help="frame to report (default: the tip)")
    p.add_argument("--degrees", action="store_true", help="read and print q in degrees (angular joints)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=_cmd_fk)

    p = sub.add_parser(
        "ik",
        help="inverse kinematics: joint values that place the tip at a pose",
        description="Joint values that place a frame at a target pose (base frame, m and rad). Without --rpy or "
        "--quat only the position is solved. Exit status 0 when converged, 1 when not (the best q is printed), 2 "
        "for bad input.",
    )
    _robot_arguments(p)
    p.add_argument("--xyz", nargs=3, type=float, required=True, metavar=("X", "Y", "Z"), help="target position, m")
    orient = p.add_mutually_exclusive_group()
    orient.add_argument("--rpy", nargs=3, type=float, metavar=("R", "P", "Y"), help="roll, pitch, yaw (R = Rz Ry Rx)")
    orient.add_argument("--quat", nargs=4, type=float, metavar=("X", "Y", "Z", "W"), help="quaternion (x, y, z, w)")
    p.add_argument(
        "--q0",
        nargs="+",
        type=float,
        metavar="Q",
        help="initial guess (default: the neutral pose; with --objective first, the pose library's entry nearest "
        "the target)",
    )
    p.add_argument("--task", choices=["full", "position", "orientation"], help="components to solve")
    p.add_argument("--method", default="lm", help="lm (default), newton or transpose")
    p.add_argument("--frame", help="frame to place (default: the tip)")
    p.add_argument("--tolerance", type=float, help="position (m) and rotation (rad) tolerance (default 1e-6)")
    p.add_argument(
        "--max-time",
        type=float,
        help="time budget, s (default: none, so the answer does not depend on the machine's load; the iteration "
        "and restart budget bounds the work)",
    )
    p.add_argument(
        "--seed", type=int, default=0, help="seed of the restarts' random draws, after the pose library's (default 0)"
    )
    p.add_argument(
        "--objective",
        default="nearest",
        help="which solution: nearest (default: the one nearest --q0, or the neutral pose without it), first (the "
        "first found: the library's default, fastest), manipulability or limit_margin (all but first search every "
        "restart and keep the best)",
    )
    p.add_argument(
        "--avoid-self-collision",
        action="store_true",
        help="keep the robot's built-in capsules --min-distance apart in the answer",
    )
    p.add_argument("--min-distance", type=float, default=0.0, help="with --avoid-self-collision: m (default 0)")
    p.add_argument("--degrees", action="store_true", help="read --rpy and --q0 and print q in degrees")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=_cmd_ik)

    p = sub.add_parser(
        "reach",
        help="reachability map of a robot's workspace (or --plot a saved map)",
        description="Voxelises a box around the robot's reach, solves IK for a fixed set of tool orientations per "
        "voxel and writes the map (reachability index, manipulability) to --out. --plot MAP writes PNG slices "
        "of a saved map into the directory --out. See docs/reach.md.",
    )
    _robot_arguments(p, optional=True)
    p.add_argument("--resolution", type=float, default=0.05, help="voxel side, m (default 0.05)")
    p.add_argument("--orientations", type=int, default=32, help="tool orientations per voxel (default 32)")
    p.add_argument("--approach", action="store_true", help="orientations fix the tool's z axis only (roll free)")
    p.add_argument("--position", action="store_true", help="solve the position only (one orientation is enough)")
    p.add_argument(
        "--region",
        nargs=6,
        type=float,
        metavar=("XMIN", "YMIN", "ZMIN", "XMAX", "YMAX", "ZMAX"),
        help="the box to map, m, base frame (default: the cube around the reach sphere)",
    )
    p.add_argument("--frame", help="the tool frame (default: the tip)")
    p.add_argument("--chunk-size", type=int, default=20_000, help="IK queries per chunk (default 20000)")
    p.add_argument("--checkpoint", metavar="DIR", help="write finished chunks here; a rerun resumes from them")
    p.add_argument("--ray", metavar="ADDRESS", help="run on Ray: 'local' starts one here, or a cluster address")
    p.add_argument("--max-restarts", type=int, help="IK restarts per query (default 2)")
    p.add_argument("--seed", type=int, default=0, help="seed of the IK restarts (default 0)")
    p.add_argument("--out", help="the map file (default reach-ROBOT.npz); with --plot, the PNG directory")
    p.add_argument("--plot", metavar="MAP", help="write PNG slices of a saved map instead of computing one")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=_cmd_reach)

    p = sub.add_parser(
        "demo",
        help="the lecture notes' control scenarios: a table and figures",
        description="Runs the lecture notes' Cartesian-control scenarios on the built-in robots (nothing to "
        "download): a line through a wrist singularity (pseudo-inverse, DLS, adaptive damping, transpose, QP), "
        "resolved-rate drift against CLIK, a ball the QP avoids, the planar arm's velocity ellipses, and the "
        "singular values along the line. Prints a table and writes PNG figures (matplotlib: "
        'pip install "diffik[demo]").',
    )
    p.add_argument("--out", default="diffik-demo", metavar="DIR", help="where the figures go (default ./diffik-demo)")
    p.add_argument(
        "--robot",
        default="panda",
        choices=_demo_robots(),
        help="the arm of scenarios 1-3 and 5 (default panda; the only one so far: the singular pose, the line's start, "
        "the circle and the ball on the forearm's path are placed for its geometry)",
    )
    p.add_argument("--quick", action="store_true", help="coarser time steps and smaller figures (a few seconds)")
    p.add_argument("--no-plots", action="store_true", help="print the table only")
    p.set_defaults(run=_cmd_demo)

    p = sub.add_parser(
        "sim",
        help="a circle tracked in MuJoCo's physics: tracking error, a plot and a short video",
        description="Builds the robot for MuJoCo (dk.sim.mujoco_model), runs a controller at --rate against its "
        "physics along a circle through a ready pose, prints the tracking figures, and writes sim.png and sim.gif "
        '(MuJoCo\'s offscreen renderer; EGL when there is no display). Needs MuJoCo: pip install "diffik[sim]".',
    )
    _robot_arguments(p, note="; panda, ur5 and iiwa14 have capsules, drawn in the video")
    p.add_argument("--controller", default="qp", choices=["qp", "clik", "transpose", "rmrc"], help="default qp")
    p.add_argument("--duration", type=float, default=5.0, help="time to go round the circle, s (default 5)")
    p.add_argument("--radius", type=float, default=0.1, help="circle radius, m (default 0.1)")
    p.add_argument("--rate", type=float, default=1000.0, help="control rate, Hz (default 1000; MuJoCo steps 1 ms)")
    p.add_argument("--actuator", default="velocity", choices=["velocity", "position"], help="default velocity")
    p.add_argument("--out", default="diffik-sim", metavar="DIR", help="where sim.png and sim.gif go (./diffik-sim)")
    p.add_argument("--no-video", action="store_true", help="skip the video")
    p.set_defaults(run=_cmd_sim)

    p = sub.add_parser(
        "view",
        help="an interactive viewer in the browser: drag a target, the robot follows",
        description="Serves a page on http://HOST:PORT (viser): the robot drawn from its collision model, a "
        "draggable target the tip follows through IK or a controller, joint sliders, and live sigma_min, "
        'manipulability, condition number and the singularity analysis. Needs viser: pip install "diffik[viewer]".',
    )
    p.add_argument("robot", help=ROBOT_HELP)
    p.add_argument("--port", type=int, default=8080, help="default 8080")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1: this machine only)")
    p.add_argument("--controller", default="ik", choices=["ik", "qp", "clik"], help="how the robot follows (ik)")
    p.add_argument("--base", help="URDF: the chain's base link (default: the root)")
    p.add_argument("--tip", help="URDF: the chain's tip link (needed when the tree has several leaves)")
    p.add_argument(
        "--floating-base",
        choices=["free", "planar"],
        help="URDF: the whole tree on a moving base (its position and yaw get sliders; targets with --frames)",
    )
    p.add_argument(
        "--frames",
        metavar="A,B",
        help="several frames following targets at once (a gizmo each, multi-target IK; any tree or base)",
    )
    p.add_argument("--fixed", metavar="C,D", help="with --frames: frames held where they are (the feet)")
    p.add_argument(
        "--package-dir",
        action="append",
        metavar="DIR",
        help="URDF: where package:// meshes are found (repeatable; default: the URDF's parent directories)",
    )
    p.set_defaults(run=_cmd_view)
    return parser


EXIT_BAD_INPUT = 2
EXIT_WRITE_FAILED = 3
EXIT_INTERRUPTED = 130
EXIT_PIPE_CLOSED = 141


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "run", None):
        parser.print_help()
        return 0
    try:
        status = args.run(args)
        sys.stdout.flush()  # report a failed write here, not at exit
        return status
    except DiffikError as e:
        print(f"diffik: error: {cli_input.cli_words(str(e))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MemoryError as e:
        print(f"diffik: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        # Python would report the closed pipe again when flushing at exit.
        _silence_stdout()
        return EXIT_PIPE_CLOSED
    except OSError as e:
        _silence_stdout()
        print(f"diffik: error: cannot write the output: {e.strerror or e}", file=sys.stderr)
        return EXIT_WRITE_FAILED
    except KeyboardInterrupt:
        print("diffik: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def _silence_stdout() -> None:
    """Points stdout at /dev/null, so that the interpreter's final flush has nowhere to fail."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass


if __name__ == "__main__":
    sys.exit(main())
