"""dk.spatial against independent references: scipy's Rotation and matrix exponential, the closed
forms of Modern Robotics (Lynch and Park) and the frame changes of dk.statics."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CASES
from scipy.linalg import expm, logm
from scipy.spatial.transform import Rotation

import diffik as dk

sp = dk.spatial


def _twist_matrix(xi):
    """The 4 x 4 matrix [[S(w), v], [0, 0]] of a twist [v; w], whose expm is exp_se3."""
    m = np.zeros((4, 4))
    m[:3, :3] = sp.hat(xi[3:])
    m[:3, 3] = xi[:3]
    return m


@pytest.fixture
def rotvecs(rng):
    w = rng.normal(size=(CASES, 3))
    w *= (rng.uniform(0.0, np.pi, size=CASES) / np.linalg.norm(w, axis=1))[:, None]
    # near 0 and near pi, where the formulas switch
    return np.vstack([w, [[1e-9, 0, 0], [0, 0, np.pi - 1e-9], [0, np.pi, 0], [0.0, 0.0, 0.0]]])


def test_exp_so3_matches_scipy_and_log_inverts_it(rotvecs):
    R = sp.exp_so3(rotvecs)
    np.testing.assert_allclose(R, Rotation.from_rotvec(rotvecs).as_matrix(), atol=1e-14)
    back = sp.log_so3(R)
    # at pi exactly, w and -w are the same rotation
    same = np.allclose(back, rotvecs, atol=1e-7) or np.allclose(sp.exp_so3(back), R, atol=1e-14)
    assert same
    np.testing.assert_allclose(sp.exp_so3(back), R, atol=1e-13)
    for i in (0, len(rotvecs) - 1):
        np.testing.assert_array_equal(sp.exp_so3(rotvecs[i]), R[i])


def test_exp_se3_matches_the_matrix_exponential_and_log_inverts_it(rng):
    for _ in range(CASES):
        xi = np.concatenate([rng.normal(size=3), rng.uniform(-2, 2, size=3)])
        T = sp.exp_se3(xi)
        np.testing.assert_allclose(T, expm(_twist_matrix(xi)), atol=1e-12)
        np.testing.assert_allclose(sp.log_se3(T), xi, atol=1e-10)
        np.testing.assert_allclose(_twist_matrix(sp.log_se3(T)), logm(T).real, atol=1e-8)


def test_modern_robotics_examples():
    # Lynch and Park, Modern Robotics, the examples of MatrixLog3 and MatrixExp6 (twists reordered [v; w])
    R = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    np.testing.assert_allclose(sp.log_so3(R), [1.2092] * 3, atol=1e-4)
    xi = np.array([0.0, 2.3562, 2.3562, 1.5708, 0.0, 0.0])
    expected = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 3.0], [0.0, 0.0, 0.0, 1.0]])
    np.testing.assert_allclose(sp.exp_se3(xi), expected, atol=1e-4)


def test_hat_and_vee():
    w = np.array([1.0, -2.0, 0.5])
    p = np.array([0.3, 0.1, -0.7])
    np.testing.assert_allclose(sp.hat(w) @ p, np.cross(w, p), atol=1e-15)
    np.testing.assert_array_equal(sp.vee(sp.hat(w)), w)
    assert sp.hat(np.ones((5, 3))).shape == (5, 3, 3)


def _random_pose(rng):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rng.uniform(-2, 2, size=3)).as_matrix()
    T[:3, 3] = rng.normal(size=3)
    return T


def test_adjoints_change_frames_as_statics_does_and_keep_power(rng):
    for _ in range(CASES):
        T = _random_pose(rng)
        xi, w = rng.normal(size=6), rng.normal(size=6)
        np.testing.assert_allclose(sp.adjoint(T) @ xi, dk.statics.twist_to_frame(xi, T), atol=1e-12)
        np.testing.assert_allclose(sp.adjoint_dual(T) @ w, dk.statics.wrench_to_frame(w, T), atol=1e-12)
        # power is the same in both frames: (Ad^-T w) . (Ad xi) = w . xi
        assert abs((sp.adjoint_dual(T) @ w) @ (sp.adjoint(T) @ xi) - w @ xi) < 1e-11
        # Ad(exp(xi)) = expm(ad(xi)), the adjoint of the exponential
        A = sp.adjoint(sp.exp_se3(xi))
        ad = np.zeros((6, 6))
        ad[:3, :3] = ad[3:, 3:] = sp.hat(xi[3:])
        ad[:3, 3:] = sp.hat(xi[:3])
        np.testing.assert_allclose(A, expm(ad), atol=1e-10)


def test_rodrigues_both_ways(rng):
    for _ in range(CASES):
        axis = rng.normal(size=3)
        angle = rng.uniform(0.0, np.pi)
        R = sp.rodrigues(axis * 3.0, angle)
        np.testing.assert_allclose(R, sp.exp_so3(axis / np.linalg.norm(axis) * angle), atol=1e-14)
        k, theta = sp.axis_angle(R)
        assert abs(theta - angle) < 1e-12
        np.testing.assert_allclose(k, axis / np.linalg.norm(axis), atol=1e-9)
    k, theta = sp.axis_angle(np.eye(3))
    assert theta == 0.0 and k.tolist() == [0.0, 0.0, 1.0]


def test_decoupled_interpolation_is_a_straight_line_at_a_constant_turn_rate(rng):
    T0, T1 = _random_pose(rng), _random_pose(rng)
    s = np.linspace(0.0, 1.0, 11)
    path = sp.interpolate(T0, T1, s)
    np.testing.assert_allclose(path[0], T0, atol=1e-12)
    np.testing.assert_allclose(path[-1], T1, atol=1e-12)
    np.testing.assert_allclose(path[:, :3, 3], np.outer(1 - s, T0[:3, 3]) + np.outer(s, T1[:3, 3]), atol=1e-12)
    # equal steps of the same rotation, about one axis: the relative rotation between neighbours is constant
    steps = [sp.log_so3(path[i, :3, :3].T @ path[i + 1, :3, :3]) for i in range(10)]
    np.testing.assert_allclose(steps, [steps[0]] * 10, atol=1e-12)
    # the same as scipy's slerp
    from scipy.spatial.transform import Slerp

    slerp = Slerp([0.0, 1.0], Rotation.from_matrix([T0[:3, :3], T1[:3, :3]]))
    np.testing.assert_allclose(path[:, :3, :3], slerp(s).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(sp.interpolate(T0, T1, 0.3), path[3], atol=1e-15)


def test_screw_interpolation_follows_the_constant_twist(rng):
    T0, T1 = _random_pose(rng), _random_pose(rng)
    s = np.array([0.0, 0.25, 0.5, 1.0])
    path = sp.interpolate(T0, T1, s, path="screw")
    rel = np.linalg.inv(T0) @ T1
    for si, Ti in zip(s, path, strict=True):
        np.testing.assert_allclose(Ti, T0 @ expm(si * logm(rel).real), atol=1e-9)


def test_errors():
    with pytest.raises(dk.ShapeError, match=r"expected w of shape \(3,\) or \(N, 3\), got shape \(4,\)"):
        sp.exp_so3(np.zeros(4))
    with pytest.raises(dk.InvalidParameterError, match="rotation is not orthonormal"):
        sp.log_so3(2.0 * np.eye(3))
    with pytest.raises(dk.InvalidParameterError, match=r"T\[1\]"):
        sp.log_se3(np.stack([np.eye(4), np.full((4, 4), 2.0)]))
    with pytest.raises(dk.NonFiniteError):
        sp.exp_se3([0.0, 0.0, np.nan, 0.0, 0.0, 0.0])
    with pytest.raises(dk.UnknownNameError, match="valid names: decoupled, screw"):
        sp.interpolate(np.eye(4), np.eye(4), 0.5, path="linear")
    with pytest.raises(dk.InvalidParameterError):
        sp.rodrigues([0.0, 0.0, 0.0], 1.0)
