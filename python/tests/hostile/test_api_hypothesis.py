"""Property tests of the public Python API under hostile shapes, dtypes and values.

Every call either returns finite arrays of the documented shape or raises a DiffikError (or
MemoryError): never NaN, never another exception. Values mix NaN, +-inf, subnormals, huge numbers and
negative zero with ordinary ones; shapes mix the right one with near misses; dtypes include float32,
float16, ints, bools, complex and objects. Where the input is valid, the result is also checked
against an independent computation (numpy) or against the float64 result.

Examples per test: ``DIFFIK_HYPOTHESIS_EXAMPLES`` (default 50); seed: ``DIFFIK_TEST_SEED``.
"""

from __future__ import annotations

import warnings

import numpy as np
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import diffik as dk
from diffik.ik import target_pose

from .conftest import HYPOTHESIS_EXAMPLES, SEED

SETTINGS = settings(
    max_examples=HYPOTHESIS_EXAMPLES,
    deadline=None,
    database=None,  # nothing written into the source tree
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
)

SPECIAL = [
    np.nan,
    np.inf,
    -np.inf,
    5e-324,
    -5e-324,
    1e-310,
    2.2250738585072014e-308,
    1e-300,
    1e154,
    1e300,
    -1e308,
    1.7976931348623157e308,
    -0.0,
    0.0,
]
ORDINARY = st.floats(-3.0, 3.0, allow_nan=False)
VALUES = st.one_of(ORDINARY, ORDINARY, st.sampled_from(SPECIAL), st.floats(allow_nan=True, allow_infinity=True))
DTYPES = [np.float64, np.float64, np.float64, np.float32, np.float16, np.int64, np.int32, np.bool_, np.complex128]
ALLOWED = (dk.DiffikError, MemoryError)

ROBOTS = {
    "panda": dk.robots.panda(),
    "planar2": dk.robots.planar2(),
    "puma560": dk.robots.puma560(),
    "prismatic": dk.from_dh(
        [[0.1, 0.5, 0.2, 0.0], [0.0, -0.5, 0.0, 0.3], [0.2, 0.0, 0.1, 0.0]],
        kinds=["prismatic", "revolute", "prismatic"],
        lower=[-1.0, -3.0, 0.0],
        upper=[1.0, 3.0, 2.0],
    ),
}


def robots():
    return st.sampled_from(sorted(ROBOTS))


@st.composite
def arrays(draw, shape, values=VALUES):
    """An array of `shape` in one of DTYPES (complex ones with a non-zero imaginary part)."""
    a = draw(hnp.arrays(np.float64, shape, elements=values))
    dtype = draw(st.sampled_from(DTYPES))
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        if dtype is np.complex128:
            return a + 1j
        return a.astype(dtype)


def near_shapes(right: tuple[int, ...]):
    """The right shape most of the time, else a near miss or any small shape."""

    def misses(shape):
        out = [shape[:-1] + (shape[-1] + 1,), shape + (1,), (1,) + shape, shape[::-1]]
        if shape[-1] > 0:
            out.append(shape[:-1] + (shape[-1] - 1,))
        return out

    return st.one_of(
        st.just(right),
        st.just(right),
        st.just(right),
        st.sampled_from(misses(right)),
        hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=8),
    )


def configurations(nq: int):
    """q of shape (nq,) or (N, nq), or a near miss."""
    return st.one_of(
        near_shapes((nq,)).flatmap(arrays),
        st.integers(0, 4).flatmap(lambda n: near_shapes((n, nq))).flatmap(arrays),
    )


def valid(a: np.ndarray, shape_ok: bool) -> bool:
    """A real, finite array of an accepted shape."""
    return shape_ok and a.dtype.kind in "fiub" and bool(np.isfinite(a).all())


def finite(x) -> bool:
    return bool(np.isfinite(np.asarray(x, dtype=float)).all())


def check(call, shape_check, *, must_succeed: bool):
    """Runs `call`; a result passes `shape_check` and is finite, an exception is a DiffikError or
    MemoryError; when `must_succeed`, an exception fails."""
    try:
        out = call()
    except ALLOWED as e:
        assert not must_succeed, f"a valid input was refused: {type(e).__name__}: {e}"
        return None
    shape_check(out)
    return out


# ---------------------------------------------------------------------------
# Kinematics


@SETTINGS
@seed(SEED)
@given(name=robots(), data=st.data())
def test_fk_jacobian_and_fk_jacobian(name, data):
    robot = ROBOTS[name]
    n = robot.nq
    q = data.draw(configurations(n), label="q")
    batch = q.ndim == 2 and q.shape[1] == n
    ok_shape = (q.shape == (n,)) or batch
    lead = q.shape[:1] if batch else ()

    def pose_shape(T):
        assert T.shape == lead + (4, 4) and T.dtype == np.float64, T.shape
        assert finite(T), "non-finite pose"

    def jac_shape(J):
        assert J.shape == lead + (6, n), J.shape
        assert finite(J), "non-finite Jacobian"

    # overflowing values (a prismatic joint at 1e308) may be refused; finite ordinary ones may not
    moderate = valid(q, ok_shape) and bool(np.all(np.abs(q.astype(np.float64)) < 1e6))
    T = check(lambda: robot.fk(q), pose_shape, must_succeed=moderate)
    J = check(
        lambda: robot.jacobian(q, reference=data.draw(st.sampled_from(["world", "body", "space"]))),
        jac_shape,
        must_succeed=moderate,
    )
    check(lambda: robot.fk_jacobian(q), lambda TJ: (pose_shape(TJ[0]), jac_shape(TJ[1])), must_succeed=moderate)
    if moderate and q.dtype != np.float64:
        q64 = q.astype(np.float64)
        np.testing.assert_array_equal(T, robot.fk(q64))
        assert J is not None


@SETTINGS
@seed(SEED)
@given(name=robots(), data=st.data())
def test_within_limits(name, data):
    robot = ROBOTS[name]
    n = robot.nq
    q = data.draw(configurations(n), label="q")
    batch = q.ndim == 2 and q.shape[1] == n
    ok_shape = (q.shape == (n,)) or batch
    try:
        out = robot.within_limits(q)
    except ALLOWED:
        assert not valid(q, ok_shape), "a valid q was refused"
        return
    assert ok_shape and q.dtype.kind != "c", f"accepted q of shape {q.shape}, dtype {q.dtype}"
    q64 = q.astype(np.float64)
    expected = np.all((q64 >= robot.lower) & (q64 <= robot.upper), axis=-1)
    if batch:
        assert isinstance(out, np.ndarray) and out.dtype == np.bool_ and out.shape == q.shape[:1]
        np.testing.assert_array_equal(out, expected)
    else:
        assert type(out) is bool and out == bool(expected)


# ---------------------------------------------------------------------------
# Linear algebra


def matrices():
    """J of shape (m, n) or (N, m, n) with small m, n, N, or a near miss."""
    single = st.tuples(st.integers(1, 7), st.integers(1, 8))
    batch = st.tuples(st.integers(0, 3), st.integers(1, 7), st.integers(1, 8))
    shapes = st.one_of(single, single, batch, hnp.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=4))
    return shapes.flatmap(arrays)


def scale_of(J: np.ndarray) -> float:
    with np.errstate(all="ignore"):
        s = float(np.max(np.abs(J))) if J.size else 0.0
    return s if np.isfinite(s) and s > 0 else 1.0


def power_of_two_below(x: float) -> float:
    """The largest power of two <= x: dividing by it is exact and brings x into [1, 2)."""
    return float(np.ldexp(1.0, int(np.frexp(x)[1]) - 1))


def penrose_residual(J: np.ndarray, P: np.ndarray) -> float:
    """max |J P J - J| / max |J|, computed on J scaled by a power of two (exact) so nothing overflows."""
    s = power_of_two_below(scale_of(J))
    Js, Ps = J / s, P * s
    with np.errstate(all="ignore"):
        r = np.max(np.abs(Js @ Ps @ Js - Js)) if J.size else 0.0
    return float(r)


LINALG = {
    "pinv": (lambda J, m, n: dk.linalg.pinv(J), lambda m, n: (n, m)),
    "singular_values": (lambda J, m, n: dk.linalg.singular_values(J), lambda m, n: (min(m, n),)),
    "dls": (lambda J, m, n: dk.linalg.dls(J, 0.05), lambda m, n: (n, m)),
    "dls_adaptive": (lambda J, m, n: dk.linalg.dls_adaptive(J, 0.1, 0.05), lambda m, n: (n, m)),
    "nullspace_projector": (lambda J, m, n: dk.linalg.nullspace_projector(J), lambda m, n: (n, n)),
    "weighted_pinv": (lambda J, m, n: dk.linalg.weighted_pinv(J, np.full(n, 2.0), np.ones(m)), lambda m, n: (n, m)),
    "right_inverse": (lambda J, m, n: dk.linalg.right_inverse(J), lambda m, n: (n, m)),
    "left_inverse": (lambda J, m, n: dk.linalg.left_inverse(J), lambda m, n: (n, m)),
    "inverse": (lambda J, m, n: dk.linalg.inverse(J), lambda m, n: (n, m)),
    "solve_pinv": (lambda J, m, n: dk.linalg.solve_pinv(J, np.ones(m)), lambda m, n: (n,)),
    "solve_dls": (lambda J, m, n: dk.linalg.solve_dls(J, np.ones(m), 0.05), lambda m, n: (n,)),
    "sdls": (lambda J, m, n: dk.linalg.sdls(J, np.ones(m)), lambda m, n: (n,)),
    "solve_with_nullspace": (
        lambda J, m, n: dk.linalg.solve_with_nullspace(J, np.ones(m), np.ones(n)),
        lambda m, n: (n,),
    ),
}


@SETTINGS
@seed(SEED)
@given(J=matrices(), fn=st.sampled_from(sorted(LINALG)))
def test_linalg_functions(J, fn):
    call, result_shape = LINALG[fn]
    ok_shape = J.ndim in (2, 3) and J.shape[-1] > 0 and J.shape[-2] > 0
    m, n = (J.shape[-2], J.shape[-1]) if ok_shape else (1, 1)
    lead = J.shape[:1] if J.ndim == 3 else ()

    def shape_check(out):
        assert ok_shape and J.dtype.kind != "c", f"accepted J of shape {J.shape}, dtype {J.dtype}"
        assert out.shape == lead + result_shape(m, n), (out.shape, J.shape)
        assert finite(out), f"{fn} returned non-finite values for J of scale {scale_of(J):.3g}"

    out = check(lambda: call(J, m, n), shape_check, must_succeed=False)
    if out is None or J.ndim != 2 or J.dtype.kind == "b":
        return
    J64 = J.astype(np.float64)
    if fn == "pinv":
        assert penrose_residual(J64, out) <= 1e-6, f"J P J != J (scale {scale_of(J64):.3g})"
    if fn == "singular_values":
        s = power_of_two_below(scale_of(J64))
        ref = np.linalg.svd(J64 / s, compute_uv=False) * s  # exact scaling: numpy's values at any magnitude
        np.testing.assert_allclose(out, ref, rtol=1e-6, atol=4 * 5e-324 + 1e-12 * float(ref.max(initial=0.0)))


# ---------------------------------------------------------------------------
# Statics


@SETTINGS
@seed(SEED)
@given(J=matrices(), data=st.data())
def test_statics_functions(J, data):
    m, n = J.shape if J.ndim == 2 else (6, 1)
    w = data.draw(st.one_of(near_shapes((m,)).flatmap(arrays), st.just(np.ones(m))), label="wrench")

    def torques(out):
        assert J.ndim in (2, 3), f"accepted J of shape {J.shape}"
        assert out.shape == J.shape[:-2] + (J.shape[-1],), out.shape
        assert finite(out), "non-finite torques"

    check(lambda: dk.statics.joint_torques(J, w), torques, must_succeed=False)

    def ellipsoid(e, force):
        assert J.ndim == 2, f"accepted J of shape {J.shape}"
        k = min(m, n)
        assert e.axes.shape == (m, k) and e.lengths.shape == (k,), (e.axes.shape, e.lengths.shape)
        assert finite(e.axes), "non-finite axes"
        assert not np.isnan(e.lengths).any(), "NaN lengths"
        if not force:
            assert finite(e.lengths)

    check(lambda: dk.statics.velocity_ellipsoid(J), lambda e: ellipsoid(e, False), must_succeed=False)
    check(lambda: dk.statics.force_ellipsoid(J), lambda e: ellipsoid(e, True), must_succeed=False)
    tau = data.draw(arrays((n,)), label="tau")

    def tip(r):
        assert J.ndim == 2, f"accepted J of shape {J.shape}"
        assert r.wrench.shape == (m,) and finite(r.wrench) and finite(r.residual), r
        assert not np.isnan(r.force_gain)

    method = data.draw(st.sampled_from(["pinv", "dls"]))
    check(lambda: dk.statics.tip_wrench(J, tau, method=method), tip, must_succeed=False)


def poses():
    rigid = st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3), st.floats(-2, 2)).map(_rigid)
    return st.one_of(rigid, rigid, near_shapes((4, 4)).flatmap(arrays))


def _rigid(v) -> np.ndarray:
    a, b, c, p = v
    return target_pose([p, -p, 0.5 * p], rpy=[a, b, c])


@SETTINGS
@seed(SEED)
@given(pose=poses(), data=st.data())
def test_frame_changes(pose, data):
    v = data.draw(st.one_of(st.just(np.array([1.0, -2.0, 0.5, 0.1, 0.2, -0.3])), near_shapes((6,)).flatmap(arrays)))
    for fn in (dk.statics.wrench_to_frame, dk.statics.twist_to_frame):

        def six(out):
            assert out.shape == (6,) and finite(out), out

        check(lambda fn=fn: fn(v, pose), six, must_succeed=False)


# ---------------------------------------------------------------------------
# Analysis and IK


def tasks():
    flags = arrays((6,), st.one_of(st.sampled_from([0.0, 1.0]), st.sampled_from([0.0, 1.0]), VALUES))
    return st.one_of(
        st.sampled_from(["full", "position", "orientation", "", "bogus"]), flags, near_shapes((6,)).flatmap(arrays)
    )


@SETTINGS
@seed(SEED)
@given(name=robots(), data=st.data())
def test_analyze(name, data):
    robot = ROBOTS[name]
    q = data.draw(configurations(robot.nq), label="q")
    task = data.draw(tasks(), label="task")
    try:
        rep = dk.analyze(robot, q, task=task)
    except ALLOWED:
        return
    reports = rep.reports if isinstance(rep, dk.BatchReport) else [rep]
    for r in reports:
        assert finite(r.singular_values) and finite(r.q), r
        assert np.isfinite(r.manipulability), r.manipulability
        assert not np.isnan(r.condition_number)
        assert r.kind in ("regular", "boundary", "internal")
        assert isinstance(r.explain(), str)


@st.composite
def targets(draw, robot):
    kind = draw(st.sampled_from(["reachable", "reachable", "hostile", "batch"]))
    if kind == "hostile":
        return draw(near_shapes((4, 4)).flatmap(arrays))
    Q = robot.random_configurations(3 if kind == "batch" else 1, seed=draw(st.integers(0, 1000)))
    T = robot.fk(Q)
    return T if kind == "batch" else T[0]


OPTIONS = st.fixed_dictionaries(
    {},
    optional={
        "tolerance": st.sampled_from([1e-6, 0.0, -1.0, np.nan, np.inf, 1e308]),
        "max_iterations": st.sampled_from([0, 1, 50, -1, 2**63]),
        "damping": st.sampled_from([0.0, 1e-3, -1.0, np.nan, np.inf]),
        "max_step": st.sampled_from([0.1, 0.0, -1.0, np.nan, 1e308]),
        "weights": st.sampled_from([[1.0] * 6, [0.0] * 6, [1, 1, 1, 0, 0, np.nan], [1.0] * 5]),
        "method": st.sampled_from(["lm", "newton", "transpose", "bogus"]),
        "task": st.sampled_from(["full", "position", [1, 1, 1, 0, 0, 0], [np.inf] * 6]),
        "seed": st.sampled_from([0, 1, 2**64 - 1, 2**64, -1]),
    },
)


@SETTINGS
@seed(SEED)
@given(name=robots(), data=st.data())
def test_ik(name, data):
    robot = ROBOTS[name]
    target = data.draw(targets(robot), label="target")
    options = data.draw(OPTIONS, label="options")
    q0 = data.draw(st.one_of(st.none(), st.just(robot.neutral()), configurations(robot.nq)), label="q0")
    try:
        res = dk.ik(robot, target, q0, max_time=0.002, max_restarts=2, **options)
    except ALLOWED:
        return
    q = np.asarray(res.q)
    lead = target.shape[:-2] if isinstance(target, np.ndarray) and target.ndim == 3 else ()
    assert q.shape == lead + (robot.nq,), q.shape
    assert finite(q), "non-finite IK solution"
    assert finite(res.position_error) and finite(res.rotation_error)
    statuses = [res.status] if isinstance(res.status, str) else res.status
    assert all(s in ("converged", "max_iterations", "stalled", "timeout") for s in statuses)
    inside = robot.within_limits(q)
    assert bool(np.all(inside)), "IK solution outside the joint limits"
