"""TRAC-IK (pytracik's bindings of the C++ library) as a peer of benchmarks/ik.py, behind the same
``solve(target (4, 4), q0 (n,)) -> q (n,) or None`` callable as the peers of _peers.py.

TRAC-IK runs KDL's NR_JL with random restarts and an SQP (NLopt) in two threads at once and returns the
first answer (Speed) or, having spent the whole timeout, the answer nearest the seed (Distance). Its
defaults are used: timeout 5 ms, eps 1e-5 (a bound on each twist component). The joint limits are set
explicitly from the model's (the bindings read the Panda URDF's limits as zero), and its FK is checked
against the independent FK before any timing. Its eps bounds each component of the twist error, not its
norm: some answers it counts as solved miss the protocol's 1e-5 m by a little (1.0e-5 to 1.5e-5 m), so
its own verdict is recorded beside the protocol's.
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _peers import chain_joints, uniform  # noqa: E402
from _robots import Reference  # noqa: E402


def quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix, the largest of the four computed from the diagonal first
    (no square root of a small number), in plain floats: a few microseconds per call."""
    m = R.tolist()
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        return (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s, 0.25 * s
    if m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        s = 2.0 * math.sqrt(1.0 + m[0][0] - m[1][1] - m[2][2])
        return 0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s, (m[2][1] - m[1][2]) / s
    if m[1][1] > m[2][2]:
        s = 2.0 * math.sqrt(1.0 + m[1][1] - m[0][0] - m[2][2])
        return (m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s, (m[0][2] - m[2][0]) / s
    s = 2.0 * math.sqrt(1.0 + m[2][2] - m[0][0] - m[1][1])
    return (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s, (m[1][0] - m[0][1]) / s


def tracik_solvers(
    ref: Reference,
    joint_names: list[str],
    fk_check,
    lower: np.ndarray,
    upper: np.ndarray,
    timeout: float = 0.005,
    eps: float = 1e-5,
    modes: tuple[str, ...] = ("Speed", "Distance"),
) -> list:
    """TRAC-IK in each of `modes` on the chain base -> tip of `ref`, limits set to [lower, upper].
    Returns a list of (solve, label, reported) where ``reported`` is a list that each call appends its
    own success flag to (TRAC-IK's verdict, beside the protocol's re-check); [] if pytracik is missing
    or its chain or FK disagree."""
    try:
        import pytracik
    except ImportError as e:
        print(f"# pytracik not available ({e}; pip install pytracik); TRAC-IK skipped")
        return []
    base = ref.base or chain_joints(ref.path, None, ref.tip)[0].find("parent").get("link")
    with open(ref.path) as f:
        urdf = f.read()
    out = []
    for mode in modes:
        solver = pytracik.TRAC_IK(base, ref.tip, urdf, timeout, eps, getattr(pytracik.SolveType, mode))
        n = pytracik.get_num_joints(solver)
        if n != len(joint_names):
            print(f"# TRAC-IK: {n} joints on {base} -> {ref.tip}, diffik has {len(joint_names)}; skipped")
            return []
        read = np.array(pytracik.get_joint_lower_bounds(solver)), np.array(pytracik.get_joint_upper_bounds(solver))
        fixed = not (np.allclose(read[0], lower) and np.allclose(read[1], upper))
        pytracik.set_joint_limits(solver, [float(v) for v in lower], [float(v) for v in upper])
        rng = np.random.default_rng(99)
        worst = max(float(np.abs(pytracik.fk(solver, q) - fk_check(q)).max()) for q in uniform(lower, upper, 20, rng))
        if worst > 1e-9:
            print(f"# TRAC-IK FK differs from Pinocchio's by {worst:.2e} on {ref.name}; skipped")
            return []
        reported: list[bool] = []

        def solve(target: np.ndarray, q0: np.ndarray, solver=solver, reported=reported):
            x, y, z, w = quaternion(target[:3, :3])
            p = target[:3, 3]
            r = pytracik.ik(solver, q0, p[0], p[1], p[2], x, y, z, w)
            ok = r[0] >= 0
            reported.append(bool(ok))
            return r[1:] if ok else None

        note = " (its limits as read were wrong; set from the URDF)" if fixed else ""
        label = f"TRAC-IK {mode} (pytracik, {timeout * 1e3:g} ms, eps {eps:g}){note}, FK agrees to {worst:.0e}"
        out.append((solve, label, reported))
    return out
