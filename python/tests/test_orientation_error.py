"""dk.orientation_error: axis-angle and quaternion errors against scipy's Rotation, exactness near 0 and pi,
where Euler-angle differences go wrong, batches and errors."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CASES, SEED

import diffik as dk

Rotation = pytest.importorskip("scipy.spatial.transform").Rotation


def rotations(n: int, seed: int) -> np.ndarray:
    return Rotation.random(n, random_state=seed).as_matrix()


def rotvec_matrix(v) -> np.ndarray:
    return Rotation.from_rotvec(v).as_matrix()


def test_axis_angle_base_and_current_frames_against_scipy():
    Rc, Rd = rotations(CASES, SEED), rotations(CASES, SEED + 1)
    for rc, rd in zip(Rc, Rd, strict=True):
        e = dk.orientation_error(rc, rd)
        assert np.allclose(e, Rotation.from_matrix(rd @ rc.T).as_rotvec(), atol=1e-10)
        assert np.allclose(rotvec_matrix(e) @ rc, rd, atol=1e-10)  # base axes: exp(e) R_c = R_d
        ec = dk.orientation_error(rc, rd, frame="current")
        assert np.allclose(rc @ rotvec_matrix(ec), rd, atol=1e-10)  # current axes: R_c exp(e) = R_d
        assert np.allclose(ec, rc.T @ e, atol=1e-10)  # the same vector in the other axes
        assert np.linalg.norm(e) <= np.pi + 1e-12


def test_quaternion_error_is_the_short_way_round():
    Rc, Rd = rotations(CASES, SEED + 2), rotations(CASES, SEED + 3)
    for rc, rd in zip(Rc, Rd, strict=True):
        q = Rotation.from_matrix(rd @ rc.T).as_quat()  # (x, y, z, w)
        if q[3] < 0:
            q = -q
        e = dk.orientation_error(rc, rd, kind="quaternion")
        assert np.allclose(e, q[:3], atol=1e-10)
        theta = np.linalg.norm(dk.orientation_error(rc, rd))
        assert np.linalg.norm(e) == pytest.approx(np.sin(theta / 2), abs=1e-10)
        ec = dk.orientation_error(rc, rd, kind="quaternion", frame="current")
        assert np.allclose(ec, rc.T @ e, atol=1e-10)


@pytest.mark.parametrize("angle", [0.0, 1e-15, 1e-9, 1e-5, np.pi - 1e-5, np.pi - 1e-9, np.pi - 1e-12, np.pi])
def test_exact_near_zero_and_pi(angle):
    rng = np.random.default_rng(SEED + 4)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    # at tiny angles the product below would round away the direction, so start from the identity there
    rc = rotations(1, SEED + 5)[0] if angle > 1e-6 else np.eye(3)
    rd = rotvec_matrix(angle * axis) @ rc
    e = dk.orientation_error(rc, rd)
    assert np.all(np.isfinite(e))
    assert np.linalg.norm(e) == pytest.approx(angle, abs=1e-9 if angle > 3 else 1e-15 + 1e-9 * angle)
    if 0 < angle < np.pi - 1e-6:
        assert np.allclose(e / angle, axis, atol=1e-7)
    else:
        # at pi, k and -k are the same rotation
        assert np.allclose(rotvec_matrix(e) @ rc, rd, atol=1e-9)
    q = dk.orientation_error(rc, rd, kind="quaternion")
    assert np.linalg.norm(q) == pytest.approx(np.sin(angle / 2), abs=1e-12)


def test_rpy_difference_is_the_rotation_vector_only_for_small_angles_near_zero():
    rng = np.random.default_rng(SEED + 6)
    for _ in range(CASES):
        v = rng.normal(size=3)
        v /= np.linalg.norm(v)
        for size in (1e-4, 1e-2):
            rd = rotvec_matrix(size * v)
            e = dk.orientation_error(np.eye(3), rd, kind="rpy")
            assert np.linalg.norm(e - size * v) <= size**2  # O(theta^2) off
    # a large error: the differences are no longer the rotation vector
    rd = rotvec_matrix([1.2, -0.9, 0.7])
    e = dk.orientation_error(np.eye(3), rd, kind="rpy")
    assert np.linalg.norm(e - dk.orientation_error(np.eye(3), rd)) > 0.3


def test_euler_differences_blow_up_at_gimbal_lock():
    """Where Euler differences go wrong: a 1e-3 rad rotation looks like a large angle change."""
    tiny = rotvec_matrix([0.0, 1e-3, 1e-3])
    # roll-pitch-yaw at pitch = pi/2 (its gimbal lock)
    rc = Rotation.from_euler("xyz", [0.3, np.pi / 2 - 1e-6, -0.4]).as_matrix()
    rd = tiny @ rc
    true_error = np.linalg.norm(dk.orientation_error(rc, rd))
    assert true_error == pytest.approx(np.sqrt(2) * 1e-3, rel=1e-9)
    assert np.linalg.norm(dk.orientation_error(rc, rd, kind="rpy")) > 100 * true_error
    # ZYZ at the identity (theta = 0, its gimbal lock)
    e_zyz = dk.orientation_error(np.eye(3), rotvec_matrix([1e-3, 0.0, 0.0]), kind="zyz")
    assert np.linalg.norm(e_zyz) > 1.0  # phi and psi jump by about pi/2 for a 1e-3 rad rotation
    # and a rotation by more than pi on one angle wraps: the differences are not a vector in any frame
    rc = Rotation.from_euler("xyz", [3.1, 0.0, 0.0]).as_matrix()
    rd = Rotation.from_euler("xyz", [-3.1, 0.0, 0.0]).as_matrix()
    assert np.allclose(dk.orientation_error(rc, rd, kind="rpy"), [2 * np.pi - 6.2, 0.0, 0.0], atol=1e-12)


def test_euler_differences_agree_with_scipy_away_from_gimbal_lock():
    def wrap(a):
        return (a + np.pi) % (2 * np.pi) - np.pi

    rng = np.random.default_rng(SEED + 7)
    for _ in range(CASES):
        ac = np.array([rng.uniform(-3, 3), rng.uniform(-1.2, 1.2), rng.uniform(-3, 3)])
        ad = np.array([rng.uniform(-3, 3), rng.uniform(-1.2, 1.2), rng.uniform(-3, 3)])
        # roll-pitch-yaw R = Rz(yaw) Ry(pitch) Rx(roll) is scipy's extrinsic "xyz"
        rc, rd = (Rotation.from_euler("xyz", a).as_matrix() for a in (ac, ad))
        assert np.allclose(dk.orientation_error(rc, rd, kind="rpy"), wrap(ad - ac), atol=1e-9)
        # ZYZ R = Rz(phi) Ry(theta) Rz(psi) is scipy's intrinsic "ZYZ"
        zc = np.array([ac[0], rng.uniform(0.2, 2.9), ac[2]])
        zd = np.array([ad[0], rng.uniform(0.2, 2.9), ad[2]])
        rc, rd = (Rotation.from_euler("ZYZ", a).as_matrix() for a in (zc, zd))
        assert np.allclose(dk.orientation_error(rc, rd, kind="zyz"), wrap(zd - zc), atol=1e-9)


@pytest.mark.parametrize("kind", ["axis_angle", "quaternion", "zyz", "rpy"])
def test_batch_equals_single_and_broadcasts(kind):
    Rc, Rd = rotations(40, SEED + 8), rotations(40, SEED + 9)
    e = dk.orientation_error(Rc, Rd, kind=kind)
    assert e.shape == (40, 3)
    for i in (0, 17, 39):
        assert np.array_equal(e[i], dk.orientation_error(Rc[i], Rd[i], kind=kind))
    one = dk.orientation_error(Rc[0], Rd, kind=kind)
    assert np.array_equal(one[5], dk.orientation_error(Rc[0], Rd[5], kind=kind))
    other = dk.orientation_error(Rc, Rd[0], kind=kind)
    assert np.array_equal(other[5], dk.orientation_error(Rc[5], Rd[0], kind=kind))
    assert dk.orientation_error(np.zeros((0, 3, 3)), Rd[0], kind=kind).shape == (0, 3)


def test_inputs_and_errors():
    r = rotations(1, SEED)[0]
    assert np.allclose(dk.orientation_error(r.tolist(), r.astype(np.float32)), 0.0, atol=1e-6)
    assert np.allclose(dk.orientation_error(np.asfortranarray(r), r), 0.0)
    with pytest.raises(dk.UnknownNameError, match="valid names: axis_angle, quaternion, zyz, rpy") as info:
        dk.orientation_error(r, r, kind="euler")
    assert "rpy" in info.value.available
    with pytest.raises(dk.UnknownNameError, match="base, current"):
        dk.orientation_error(r, r, frame="tool")
    with pytest.raises(dk.InvalidParameterError, match="frame='base'"):
        dk.orientation_error(r, r, kind="zyz", frame="current")
    with pytest.raises(dk.InvalidParameterError, match=r"invalid frame: Euler-angle differences"):
        dk.orientation_error(rotations(3, 0), r, kind="rpy", frame="current")
    with pytest.raises(dk.ShapeError, match=r"expected R_desired of shape \(3, 3\) or \(N, 3, 3\), got shape \(4, 4\)"):
        dk.orientation_error(r, np.eye(4))
    with pytest.raises(dk.ShapeError, match="same batch size, got 2 and 3"):
        dk.orientation_error(rotations(2, 0), rotations(3, 1))
    with pytest.raises(dk.InvalidParameterError, match="R_current: expected a rotation matrix"):
        dk.orientation_error(2 * r, r)
    bad = rotations(4, 2)
    bad[2, 1, 1] = np.nan
    with pytest.raises(dk.NonFiniteError, match=r"R_desired\[2\] must be finite"):
        dk.orientation_error(r, bad)
    bad[2] = 1.5 * np.eye(3)
    with pytest.raises(dk.InvalidParameterError, match=r"R_desired\[2\]"):
        dk.orientation_error(r, bad)
