"""Peers of benchmarks/ik.py: reference robots, an independent FK (Pinocchio), and the IK solvers of the
Robotics Toolbox for Python, KDL (Debian's python3-pykdl), ikpy and Pinocchio's tutorial DLS loop, each behind the same
``solve(target (4, 4), q0 (n,)) -> q (n,) or None`` callable. Every peer is optional: a missing package
gives ``None`` and a printed reason.
"""

from __future__ import annotations

import glob
import importlib.util
import math
import os
import sys
import sysconfig
import tempfile
import time
import xml.etree.ElementTree as ET

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _robots import Reference, held_out_robots, reference_robots  # noqa: E402, F401

# Where Debian and Ubuntu install python3-pykdl (for the system interpreter, which may not be this one).
DIST_PACKAGES = ["/usr/lib/python3/dist-packages", "/usr/local/lib/python3/dist-packages"]


def stripped_urdf(path: str) -> str:
    """A copy of the URDF without visual and collision elements (their meshes name ROS packages that the
    Robotics Toolbox's loader cannot resolve here; kinematics are untouched). Returns the copy's path."""
    root = ET.parse(path).getroot()
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for e in link.findall(tag):
                link.remove(e)
    fd, out = tempfile.mkstemp(suffix=".urdf", prefix="diffik_bench_")
    with os.fdopen(fd, "w") as f:
        f.write(ET.tostring(root, encoding="unicode"))
    return out


def chain_joints(path: str, base: str | None, tip: str) -> list[ET.Element]:
    """URDF joint elements from `base` (default: the root link) to `tip`, in order."""
    root = ET.parse(path).getroot()
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    chain = []
    link = tip
    while link in by_child and link != base:
        j = by_child[link]
        chain.append(j)
        link = j.find("parent").get("link")
    if base is not None and link != base:
        raise ValueError(f"{tip} does not descend from {base} in {path}")
    return chain[::-1]


def _origin(j: ET.Element) -> tuple[list[float], list[float]]:
    o = j.find("origin")
    xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
    rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
    return xyz, rpy


# --- independent FK: Pinocchio -----------------------------------------------------------------


class PinocchioFK:
    """Pinocchio's FK of the chain base -> tip, on a model reduced to the chain's joints in diffik's order."""

    def __init__(self, ref: Reference, joint_names: list[str]):
        import pinocchio as pin

        self.pin = pin
        full = pin.buildModelFromUrdf(ref.path)
        keep = set(joint_names)
        lock = [full.getJointId(n) for n in full.names[1:] if n not in keep]
        self.model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
        self.data = self.model.createData()
        names = list(self.model.names[1:])
        if names != list(joint_names):
            raise ValueError(f"joint order differs: pinocchio {names}, diffik {joint_names}")
        self.tip = self.model.getFrameId(ref.tip)
        self.base = self.model.getFrameId(ref.base) if ref.base else None
        self.lower = self.model.lowerPositionLimit.copy()
        self.upper = self.model.upperPositionLimit.copy()

    def fk(self, q: np.ndarray) -> np.ndarray:
        pin = self.pin
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        T = self.data.oMf[self.tip]
        if self.base is not None:
            T = self.data.oMf[self.base].actInv(T)
        return T.homogeneous

    def fk_many(self, Q: np.ndarray) -> np.ndarray:
        return np.array([self.fk(q) for q in Q])


def rotation_angle(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Angle of Ra^T Rb, (N, 3, 3) -> (N,), accurate near 0 (atan2 of the vee and the trace)."""
    R = np.swapaxes(Ra, -1, -2) @ Rb
    s = 0.5 * np.sqrt(
        (R[..., 2, 1] - R[..., 1, 2]) ** 2 + (R[..., 0, 2] - R[..., 2, 0]) ** 2 + (R[..., 1, 0] - R[..., 0, 1]) ** 2
    )
    c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    return np.arctan2(s, c)


# A joint value past its limit by at most this (rad or m) is within it: rounding at a limit (TRAC-IK
# returns values 4e-16 past the xArm7's), not a configuration outside the range.
LIMIT_ROUNDING = 1e-12


def check(fk_many, lower, upper, Q, targets, pos_tol=1e-5, rot_tol=1e-4) -> np.ndarray:
    """The protocol's success: position error < pos_tol (m), rotation angle < rot_tol (rad), every joint
    within [lower, upper] (up to LIMIT_ROUNDING); rows of Q that are NaN (no answer) fail."""
    Q = np.asarray(Q, dtype=float)
    ok = np.all(np.isfinite(Q), axis=1)
    Qs = np.where(ok[:, None], Q, 0.5 * (np.nan_to_num(lower) + np.nan_to_num(upper)))
    T = fk_many(Qs)
    dp = np.linalg.norm(T[:, :3, 3] - targets[:, :3, 3], axis=1)
    da = rotation_angle(T[:, :3, :3], targets[:, :3, :3])
    inside = np.all((Qs >= lower - LIMIT_ROUNDING) & (Qs <= upper + LIMIT_ROUNDING), axis=1)
    return ok & (dp < pos_tol) & (da < rot_tol) & inside


def uniform(lower: np.ndarray, upper: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, nq) uniform within the limits (unlimited angles in [-pi, pi])."""
    lo = np.where(np.isfinite(lower), lower, -np.pi)
    hi = np.where(np.isfinite(upper), upper, np.pi)
    return lo + (hi - lo) * rng.random((n, len(lo)))


def mid_limits(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    finite = np.isfinite(lower) & np.isfinite(upper)
    return np.where(finite, 0.5 * (np.where(finite, lower, 0.0) + np.where(finite, upper, 0.0)), 0.0)


def _into_limits(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Revolute angles shifted by multiples of 2 pi into the limits where that is possible."""
    q = q.copy()
    for i in range(len(q)):
        for k in (-2, -1, 1, 2):
            if not (lower[i] <= q[i] <= upper[i]) and lower[i] <= q[i] + 2 * k * math.pi <= upper[i]:
                q[i] += 2 * k * math.pi
                break
    return q


# --- Robotics Toolbox for Python: ik_LM (C++) --------------------------------------------------


def rtb_solver(ref: Reference, joint_names: list[str], fk_check):
    """``ETS.ik_LM`` of roboticstoolbox-python (C++ backend) on the chain's ETS, built once from the URDF
    as an rtb user does (``robot.ets(start, end)``) rather than per call; tol 1e-12 and its defaults
    otherwise (ilimit 30, slimit 100 searches, joint_limits=True, method "chan"). Returns (solve, label)
    or None."""
    try:
        import warnings

        import roboticstoolbox as rtb
    except ImportError as e:
        print(f"# roboticstoolbox-python not available ({e}); skipped")
        return None
    path = stripped_urdf(ref.path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = rtb.Robot.URDF(path)
    os.unlink(path)
    start = ref.base
    end = ref.tip
    ets = robot.ets(start=start, end=end)
    if ets.n != len(joint_names):
        print(f"# rtb: {ets.n} joints on {start} -> {end}, diffik has {len(joint_names)}; skipped")
        return None
    # Same kinematics: rtb's FK on this chain equals Pinocchio's at random configurations.
    rng = np.random.default_rng(99)
    worst = 0.0
    for q in uniform(np.full(ets.n, -np.pi), np.full(ets.n, np.pi), 20, rng):
        worst = max(worst, float(np.abs(ets.fkine(q).A - fk_check(q)).max()))
    if worst > 1e-9:
        print(f"# rtb: FK differs from Pinocchio's by {worst:.2e} on {ref.name}; skipped")
        return None

    def solve(target: np.ndarray, q0: np.ndarray):
        # The answer is judged by the protocol's check, whatever rtb's own success flag says.
        return np.asarray(ets.ik_LM(target, q0=q0, tol=1e-12)[0], dtype=float)

    return (
        solve,
        f"rtb ik_LM (roboticstoolbox {rtb.__version__}, C++, prebuilt ETS, tol 1e-12), FK agrees to {worst:.0e}",
    )


# --- KDL ---------------------------------------------------------------------------------------


def load_pykdl():
    """PyKDL: a normal import first, else the extension of python3-pykdl found in the dist-packages
    directories, preferring one built for this interpreter's ABI (an extension for another CPython
    minor version usually fails to load, which is then said). None, with a printed reason, if absent."""
    try:
        import PyKDL

        return PyKDL
    except ImportError:
        pass
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    found = []
    for d in DIST_PACKAGES:
        found += sorted(glob.glob(os.path.join(d, "PyKDL*.so")))
    if not found:
        print(
            f"# PyKDL not found (no import, no PyKDL*.so in {', '.join(DIST_PACKAGES)}): apt-get install python3-pykdl"
        )
        return None
    found.sort(key=lambda f: not f.endswith(suffix))
    errors = []
    for path in found:
        spec = importlib.util.spec_from_file_location("PyKDL", path)
        if spec is None or spec.loader is None:
            continue
        mod = importlib.util.module_from_spec(spec)
        try:
            spec.loader.exec_module(mod)
        except ImportError as e:
            errors.append(f"{path}: {e}")
            continue
        return mod
    print(f"# PyKDL found but not loadable by this interpreter ({'; '.join(errors)})")
    return None


def kdl_chain(K, ref: Reference):
    """A KDL chain built from the URDF's joints base -> tip, as kdl_parser builds it: each segment's
    joint sits at the joint origin with its axis rotated into the parent frame, and the segment's tip
    frame is the joint origin (ROS kdl_parser, kdl_parser.cpp: toKdl(joint), createSegment)."""
    chain = K.Chain()
    lower, upper, names = [], [], []
    for j in chain_joints(ref.path, ref.base, ref.tip):
        xyz, rpy = _origin(j)
        F = K.Frame(K.Rotation.RPY(*rpy), K.Vector(*xyz))
        kind = j.get("type")
        name = j.get("name")
        if kind == "fixed":
            joint = K.Joint(name, K.Joint.Fixed)
        else:
            a = j.find("axis")
            axis = [float(v) for v in (a.get("xyz") if a is not None else "1 0 0").split()]
            ax = F.M * K.Vector(*axis)
            jt = K.Joint.TransAxis if kind == "prismatic" else K.Joint.RotAxis
            joint = K.Joint(name, F.p, ax, jt)
            lim = j.find("limit")
            if kind == "continuous" or lim is None:
                lower.append(-1e9)
                upper.append(1e9)
            else:
                lower.append(float(lim.get("lower", "-1e9")))
                upper.append(float(lim.get("upper", "1e9")))
            names.append(name)
        chain.addSegment(K.Segment(j.find("child").get("link"), joint, F))
    return chain, np.array(lower), np.array(upper), names


def kdl_solvers(ref: Reference, joint_names: list[str], fk_check, budget: float, rng_seed: int = 7):
    """KDL's ChainIkSolverPos_NR_JL (pinv velocity solver, 100 iterations, eps 1e-6) and
    ChainIkSolverPos_LMA (eps 1e-9, 500 iterations), each restarted from uniform random seeds within the
    limits until an answer passes the protocol's check or `budget` seconds run out (TRAC-IK's way of
    running KDL). LMA ignores limits: its angles are shifted by 2 pi into them where possible, else it
    restarts. Returns a list of (solve, label)."""
    K = load_pykdl()
    if K is None:
        print("# KDL skipped")
        return []
    chain, lower, upper, names = kdl_chain(K, ref)
    if names != list(joint_names):
        print(f"# KDL chain joints {names} differ from diffik's {joint_names}; skipped")
        return []
    n = chain.getNrOfJoints()
    fk = K.ChainFkSolverPos_recursive(chain)

    def kdl_fk(q) -> np.ndarray:
        qa = K.JntArray(n)
        for i, v in enumerate(q):
            qa[i] = float(v)
        F = K.Frame()
        fk.JntToCart(qa, F)
        T = np.eye(4)
        for r in range(3):
            for c in range(3):
                T[r, c] = F.M[r, c]
            T[r, 3] = F.p[r]
        return T

    rng = np.random.default_rng(99)
    worst = max(float(np.abs(kdl_fk(q) - fk_check(q)).max()) for q in uniform(lower, upper, 20, rng))
    if worst > 1e-9:
        print(f"# KDL FK differs from Pinocchio's by {worst:.2e} on {ref.name}; skipped")
        return []
    qmin, qmax = K.JntArray(n), K.JntArray(n)
    for i in range(n):
        qmin[i], qmax[i] = lower[i], upper[i]
    vik = K.ChainIkSolverVel_pinv(chain)
    nrjl = K.ChainIkSolverPos_NR_JL(chain, qmin, qmax, fk, vik, 100, 1e-6)
    lma = K.ChainIkSolverPos_LMA(chain, 1e-9, 500, 1e-15)

    def passes(q, target) -> bool:
        T = kdl_fk(q)
        ok = np.linalg.norm(T[:3, 3] - target[:3, 3]) < 1e-5
        ok = ok and rotation_angle(T[None, :3, :3], target[None, :3, :3])[0] < 1e-4
        return bool(ok and np.all(q >= lower) and np.all(q <= upper))

    # The KDL solvers hold references (not copies) to the chain and to the FK and velocity solvers:
    # keep the Python objects alive for as long as the closures below.
    keep_alive = (chain, fk, vik, qmin, qmax, nrjl, lma)

    def make(solver, shift: bool):
        restart_rng = np.random.default_rng(rng_seed)

        def solve(target: np.ndarray, q0: np.ndarray, _keep=keep_alive):
            F = K.Frame(
                K.Rotation(*[float(target[r, c]) for r in range(3) for c in range(3)]),
                K.Vector(*[float(v) for v in target[:3, 3]]),
            )
            qin, qout = K.JntArray(n), K.JntArray(n)
            start = q0
            deadline = time.perf_counter() + budget
            best = None
            while True:
                for i in range(n):
                    qin[i] = float(start[i])
                solver.CartToJnt(qin, F, qout)
                q = np.array([qout[i] for i in range(n)])
                if shift:
                    q = _into_limits(q, lower, upper)
                if best is None:
                    best = q
                if passes(q, target):
                    return q
                if time.perf_counter() >= deadline:
                    return best
                start = uniform(lower, upper, 1, restart_rng)[0]

        return solve

    return [
        (make(nrjl, False), f"KDL NR_JL + restarts ({budget * 1e3:g} ms), FK agrees to {worst:.0e}"),
        (make(lma, True), f"KDL LMA + restarts ({budget * 1e3:g} ms)"),
    ]


# --- ikpy ----------------------------------------------------------------------------------------


def chain_urdf(ref: Reference) -> tuple[str, str]:
    """A URDF holding only the chain base -> tip (its links without geometry and its joints), so that a
    loader that follows the first child at each link (ikpy) builds exactly this chain. Returns
    (path of the temporary file, root link)."""
    joints = chain_joints(ref.path, ref.base, ref.tip)
    root = ET.Element("robot", name="chain")
    links = [joints[0].find("parent").get("link")] + [j.find("child").get("link") for j in joints]
    for name in links:
        ET.SubElement(root, "link", name=name)
    for j in joints:
        root.append(j)
    fd, out = tempfile.mkstemp(suffix=".urdf", prefix="diffik_bench_chain_")
    with os.fdopen(fd, "w") as f:
        f.write(ET.tostring(root, encoding="unicode"))
    return out, links[0]


def ikpy_solver(ref: Reference, joint_names: list[str], fk_check):
    """ikpy's ``Chain.inverse_kinematics_frame`` (scipy least squares within the joint bounds, its
    defaults, full orientation), one attempt per call. Returns (solve, label) or None."""
    try:
        import warnings

        import ikpy
        import ikpy.chain
    except ImportError:
        print("# ikpy is not installed (pip install ikpy); skipped")
        return None
    path, root = chain_urdf(ref)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        probe = ikpy.chain.Chain.from_urdf_file(path, base_elements=[root])
        mask = [link.joint_type in ("revolute", "prismatic", "continuous") for link in probe.links]
        chain = ikpy.chain.Chain.from_urdf_file(path, base_elements=[root], active_links_mask=mask)
    os.unlink(path)
    names = [link.name for link, m in zip(chain.links, mask, strict=True) if m]
    if names != list(joint_names):
        print(f"# ikpy chain joints {names} differ from diffik's {joint_names}; skipped")
        return None
    idx = np.flatnonzero(mask)
    full = np.zeros(len(chain.links))

    def expand(q):
        f = full.copy()
        f[idx] = q
        return f

    rng = np.random.default_rng(99)
    worst = max(
        float(np.abs(chain.forward_kinematics(expand(q)) - fk_check(q)).max())
        for q in uniform(np.full(len(idx), -np.pi), np.full(len(idx), np.pi), 20, rng)
    )
    if worst > 1e-9:
        print(f"# ikpy FK differs from Pinocchio's by {worst:.2e} on {ref.name}; skipped")
        return None

    def solve(target: np.ndarray, q0: np.ndarray):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sol = chain.inverse_kinematics_frame(target, initial_position=expand(q0), orientation_mode="all")
        return np.asarray(sol, dtype=float)[idx]

    return solve, f"ikpy {ikpy.__version__} (scipy least squares, one attempt), FK agrees to {worst:.0e}"


# --- Pinocchio: the tutorial's CLIK/DLS loop (an example, not a solver) ---------------------------------------------------


def pinocchio_dls(pfk: PinocchioFK, eps: float = 1e-6, it_max: int = 1000, dt: float = 1e-1, damp: float = 1e-12):
    """Pinocchio's tutorial inverse-kinematics loop, a teaching example rather than a solver (doc "Inverse kinematics (clik)",
    examples/inverse-kinematics.py): err = log6(oMdes^-1 oMtip) in the tip frame, J = -Jlog6(.) J_local,
    v = -J^T (J J^T + damp I)^-1 err, q = integrate(q, v dt), at most 1000 iterations. Written here for
    a frame; eps tightened from the example's 1e-4 to 1e-6 so that a converged answer can meet the
    protocol; joint limits are not enforced, as in the example."""
    pin = pfk.pin
    model, data, fid = pfk.model, pfk.data, pfk.tip
    base = pfk.base
    eye6 = np.eye(6)

    def solve(target: np.ndarray, q0: np.ndarray):
        oMdes = pin.SE3(target[:3, :3].copy(), target[:3, 3].copy())
        if base is not None:
            pin.framesForwardKinematics(model, data, q0)
            oMdes = data.oMf[base] * oMdes
        q = np.array(q0, dtype=float)
        for _ in range(it_max):
            pin.framesForwardKinematics(model, data, q)
            iMd = data.oMf[fid].actInv(oMdes)
            err = pin.log(iMd).vector
            if np.linalg.norm(err) < eps:
                break
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)
            J = -np.dot(pin.Jlog6(iMd.inverse()), J)
            v = -J.T.dot(np.linalg.solve(J.dot(J.T) + damp * eye6, err))
            q = pin.integrate(model, q, v * dt)
        return q

    return solve, f"Pinocchio tutorial loop (Pinocchio {pin.__version__} CLIK example, eps 1e-6, no limits)"
