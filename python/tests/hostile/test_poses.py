"""4 x 4 inputs that are not rigid transforms are refused; rigid ones with rounding are accepted."""

from __future__ import annotations

import numpy as np
import pytest

import diffik as dk


def _rot(a: float, b: float, c: float) -> np.ndarray:
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    rz = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rx = np.array([[1, 0, 0], [0, cc, -sc], [0, sc, cc]])
    return rz @ ry @ rx


def _pose(R: np.ndarray, p=(0.1, -0.2, 0.3)) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


RIGID = _pose(_rot(0.3, -0.4, 1.1))


def _non_rigid() -> dict[str, np.ndarray]:
    scaled = RIGID.copy()
    scaled[:3, :3] *= 2.0
    reflected = RIGID.copy()
    reflected[:3, 0] *= -1.0
    sheared = RIGID.copy()
    sheared[0, 1] += 0.1
    bottom = RIGID.copy()
    bottom[3, :] = [0.0, 0.0, 0.5, 1.0]
    bottom_scale = RIGID.copy()
    bottom_scale[3, 3] = 2.0
    return {
        "full-2": np.full((4, 4), 2.0),
        "full-1e154": np.full((4, 4), 1e154),
        "zeros": np.zeros((4, 4)),
        "scaled-rotation": scaled,
        "reflection": reflected,
        "shear": sheared,
        "projective-row": bottom,
        "w-2": bottom_scale,
    }


NON_RIGID = _non_rigid()


def _float32_rounded() -> np.ndarray:
    return RIGID.astype(np.float32).astype(np.float64)  # orthonormal to about 1e-7


def _joint_builder(origin=None) -> dk.ModelBuilder:
    return dk.ModelBuilder("pose").joint("j", "revolute", "base", "l1", origin=origin, lower=-1, upper=1)


CONSTRUCTORS = {
    "with_tool": lambda T: dk.robots.panda().with_tool(T),
    "builder-origin": lambda T: _joint_builder(origin=T).build("l1"),
    "builder-frame": lambda T: _joint_builder().frame("f", "l1", offset=T).build("f"),
    "from_dh-tool": lambda T: dk.from_dh([[0.1, 0.2, 0.3, 0.0], [0.2, 0.0, 0.0, 0.1]], tool=T),
    "from_screws-home": lambda T: dk.from_screws(T, [[0, 0, 1, 0, 0, 0], [0, 1, 0, -0.1, 0, 0.2]]),
    "wrench_to_frame": lambda T: dk.statics.wrench_to_frame(np.ones(6), T),
    "twist_to_frame": lambda T: dk.statics.twist_to_frame(np.ones(6), T),
}


@pytest.mark.parametrize("matrix", list(NON_RIGID), ids=list(NON_RIGID))
@pytest.mark.parametrize("where", list(CONSTRUCTORS))
def test_non_rigid_pose_is_an_invalid_parameter(where, matrix):
    with pytest.raises(dk.InvalidParameterError):
        CONSTRUCTORS[where](NON_RIGID[matrix])


@pytest.mark.parametrize("where", list(CONSTRUCTORS))
def test_rigid_pose_rounded_through_float32_is_accepted(where):
    T32 = _float32_rounded()
    assert np.abs(T32[:3, :3].T @ T32[:3, :3] - np.eye(3)).max() > 1e-9  # really not orthonormal to 1e-9
    out = CONSTRUCTORS[where](T32)
    exact = CONSTRUCTORS[where](RIGID)
    if isinstance(out, dk.Model):
        q = out.neutral() + 0.1
        np.testing.assert_allclose(out.fk(q), exact.fk(q), atol=1e-6)
        assert bool(np.isfinite(out.jacobian(q)).all())
    else:
        np.testing.assert_allclose(out, exact, atol=1e-6)


def test_float32_pose_array_is_accepted():
    T = RIGID.astype(np.float32)
    np.testing.assert_allclose(
        dk.statics.wrench_to_frame(np.ones(6), T), dk.statics.wrench_to_frame(np.ones(6), RIGID), atol=1e-5
    )
    dk.robots.panda().with_tool(T)


def test_frame_changes_with_a_rigid_pose_are_exact():
    w = np.array([1.0, -2.0, 0.5, 0.1, 0.2, -0.3])
    R, p = RIGID[:3, :3], RIGID[:3, 3]
    f, m = R @ w[:3], R @ w[3:] + np.cross(p, R @ w[:3])
    np.testing.assert_allclose(dk.statics.wrench_to_frame(w, RIGID), np.r_[f, m], atol=1e-14)
    v, om = R @ w[:3] + np.cross(p, R @ w[3:]), R @ w[3:]
    np.testing.assert_allclose(dk.statics.twist_to_frame(w, RIGID), np.r_[v, om], atol=1e-14)
