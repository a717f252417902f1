"""A diffik ``Model`` from an MJCF file, read by MuJoCo's own compiler (``pip install "diffik[sim]"``).

MuJoCo compiles the file (includes, defaults, ``<frame>``, angles in degrees, URDF input, ...); the
tree is then read from the compiled ``MjModel`` (``body_pos``, ``body_quat``, ``jnt_pos``,
``jnt_axis``, ``jnt_range``, ``jnt_limited``, ``qpos0``), so what MuJoCo's ``mj_kinematics``
computes is what diffik computes.

Map (see docs/guide.md, "Loading MJCF"):

- the world body is the base frame ``"world"``; every other body is a frame named by the body
  (``"body<id>"`` when unnamed); a body without joints is a frame fixed to its parent body;
- ``hinge`` -> ``"revolute"`` when limited, ``"continuous"`` when not; ``slide`` -> ``"prismatic"``
  (unbounded when not limited); ``ball`` -> ``"spherical"``; ``free`` -> ``"free-flyer"``;
  unnamed joints are ``"joint<id>"``;
- several joints in one body are a chain: the link after joint ``J`` of body ``B`` is ``"B/J"``,
  except after the last joint, whose link is ``B`` itself (``"B/J"`` again, with ``B`` a frame
  fixed to it, when that joint's anchor ``pos`` is not the body origin);
- sites are frames fixed to their body (``frame_sites=True``), named by the site (``"site<id>"`` when
  unnamed).

q is MuJoCo's qpos joint by joint, with each quaternion reordered from MuJoCo's (w, x, y, z) to
diffik's (x, y, z, w); a hinge's or slide's ``ref`` is folded into the joint's placement, so its q
is qpos itself and its limits are ``range``. v is qvel, except a free joint's linear velocity, which
MuJoCo gives in world axes and diffik in the body's axes. :func:`qpos_to_q`, :func:`q_to_qpos`,
:func:`qvel_to_v` and :func:`v_to_qvel` convert.
"""

from __future__ import annotations

import os
from os import PathLike
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._diffik import Model, ModelBuilder
from ._errors import InvalidParameterError, ShapeError

HINGE_KINDS = ("revolute", "continuous")


def _mujoco() -> Any:
    try:
        import mujoco  # type: ignore[import-untyped]
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError('Model.from_mjcf needs MuJoCo: pip install "diffik[sim]"') from e
    return mujoco


def _pose(mujoco: Any, pos: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """(4, 4) from MuJoCo's position and (w, x, y, z) quaternion, rotated by MuJoCo's own routine."""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat_wxyz, dtype=float))
    T = np.eye(4)
    T[:3, :3] = R.reshape(3, 3)
    T[:3, 3] = pos
    return T


def _shift(p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _about(mujoco: Any, axis: np.ndarray, angle: float) -> np.ndarray:
    """(4, 4) rotation by `angle` about the unit `axis`, as MuJoCo computes a hinge's rotation."""
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, np.asarray(axis, dtype=float), float(angle))
    return _pose(mujoco, np.zeros(3), quat)


def _unique(name: str, used: set[str]) -> str:
    while name in used:
        name += "_"
    used.add(name)
    return name


def _names(mj: Any, obj: Any, count: int, prefix: str) -> list[str]:
    """Names of MuJoCo objects of one type; ``prefix<id>`` for the unnamed (made unique)."""
    mujoco = _mujoco()
    given = [mujoco.mj_id2name(mj, obj, i) or "" for i in range(count)]
    used = {g for g in given if g}
    return [g if g else _unique(f"{prefix}{i}", used) for i, g in enumerate(given)]


def body_names(mj: Any) -> list[str]:
    """The frame name of each MuJoCo body (index = body id): its name, or ``"body<id>"``; ``"world"`` for 0."""
    names = _names(mj, _mujoco().mjtObj.mjOBJ_BODY, mj.nbody, "body")
    names[0] = "world"
    return names


def joint_names(mj: Any) -> list[str]:
    """The diffik joint name of each MuJoCo joint (index = joint id): its name, or ``"joint<id>"``."""
    return _names(mj, _mujoco().mjtObj.mjOBJ_JOINT, mj.njnt, "joint")


def _model_name(mj: Any) -> str:
    raw = bytes(mj.names).split(b"\0", 1)[0].decode("utf-8", "replace")
    return raw or "mjcf"


def from_mj_model(mj: Any, *, frame_sites: bool = True, tip: str | None = None) -> Model:
    """A diffik ``Model`` of a compiled ``mujoco.MjModel`` (the map is in this module's docstring).

    ``tip`` is the model's end-effector frame (default: the last body in MuJoCo's order).
    Tendons, equality constraints, actuators, geoms and inertias are not read: each MuJoCo joint is
    an independent joint of diffik's. A ball joint's ``range`` (a cone) and ``springref`` are not
    read; a mocap body is fixed where the MJCF places it.
    """
    mujoco = _mujoco()
    bodies = body_names(mj)
    joints = joint_names(mj)
    b = ModelBuilder(_model_name(mj), "world")
    used = set(bodies)  # the links made for several joints in one body keep clear of every body's name
    kinds = {
        int(mujoco.mjtJoint.mjJNT_HINGE): "hinge",
        int(mujoco.mjtJoint.mjJNT_SLIDE): "slide",
        int(mujoco.mjtJoint.mjJNT_BALL): "ball",
        int(mujoco.mjtJoint.mjJNT_FREE): "free",
    }
    for i in range(1, mj.nbody):
        name = bodies[i]
        parent = bodies[int(mj.body_parentid[i])]
        pre = _pose(mujoco, mj.body_pos[i], mj.body_quat[i])  # this body in its parent's frame, at qpos0
        first, count = int(mj.body_jntadr[i]), int(mj.body_jntnum[i])
        if count == 0:
            b.frame(name, parent, pre)
            continue
        link = parent
        for j in range(first, first + count):
            kind = kinds[int(mj.jnt_type[j])]
            last = j == first + count - 1
            anchor = np.array(mj.jnt_pos[j], dtype=float)
            axis = np.array(mj.jnt_axis[j], dtype=float)
            ref = float(mj.qpos0[int(mj.jnt_qposadr[j])])
            if kind == "free":  # MuJoCo's qpos is the body's pose in the world (free joints are top-level)
                origin, after = np.eye(4), np.eye(4)
            elif kind == "slide":  # translation by axis (qpos - ref); the anchor plays no part
                origin, after = pre @ _shift(-ref * axis), np.eye(4)
            elif kind == "hinge":  # rotation by (qpos - ref) about the axis through the anchor
                origin, after = pre @ _shift(anchor) @ _about(mujoco, axis, -ref), _shift(-anchor)
            else:  # ball: rotation by the quaternion about the anchor
                origin, after = pre @ _shift(anchor), _shift(-anchor)
            offset = not np.array_equal(after, np.eye(4))
            child = name if last and not offset else _unique(f"{name}/{joints[j]}", used)
            if kind in ("hinge", "slide"):
                limited = bool(mj.jnt_limited[j])
                lower, upper = (float(mj.jnt_range[j, 0]), float(mj.jnt_range[j, 1])) if limited else (-np.inf, np.inf)
                effort = np.inf
                if bool(mj.jnt_actfrclimited[j]):
                    effort = float(np.abs(mj.jnt_actfrcrange[j]).max()) or np.inf
                dk_kind = "prismatic" if kind == "slide" else ("revolute" if limited else "continuous")
                b.joint(joints[j], dk_kind, link, child, origin, axis, lower, upper, np.inf, effort)
            else:
                b.joint(joints[j], "spherical" if kind == "ball" else "free-flyer", link, child, origin)
            link, pre = child, after
            if last and offset:
                b.frame(name, child, after)
    if frame_sites:
        for s in range(mj.nsite):
            site = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_SITE, s) or ""
            if not site:  # unnamed: "site<id>", kept clear of the frames made so far
                site = _unique(f"site{s}", used)
            elif site in used:
                raise InvalidParameterError(
                    f"site '{site}' has the name of a body (or of a link made for a body's joints); rename "
                    "one of them in the MJCF, or pass frame_sites=False to leave sites out"
                )
            used.add(site)
            b.frame(site, bodies[int(mj.site_bodyid[s])], _pose(mujoco, mj.site_pos[s], mj.site_quat[s]))
    return b.build(tip if tip is not None else bodies[-1])


def _compiled(load: Any, what: str) -> Any:
    try:
        return load()
    except ValueError as e:  # MuJoCo's parse and compile errors, on several lines
        message = " ".join(str(e).split())
        raise InvalidParameterError(
            f"MuJoCo could not compile {what}: {message}; fix the MJCF and load it again"
        ) from e


def from_mjcf(path: str | PathLike[str], *, frame_sites: bool = True, tip: str | None = None) -> Model:
    """The kinematic tree of an MJCF file (or any file MuJoCo loads, URDF included), compiled by MuJoCo.

    Bodies are frames named by the body, joints keep MuJoCo's names, sites are frames when
    ``frame_sites``; ``tip`` defaults to the last body. q is MuJoCo's qpos with quaternions as
    (x, y, z, w): see ``diffik.sim.qpos_to_q`` and docs/guide.md ("Loading MJCF").
    """
    mujoco = _mujoco()
    path = os.fspath(path)
    if os.path.isdir(path):
        raise InvalidParameterError(f"cannot read '{path}': it is a directory; pass the path of the MJCF file")
    if not os.path.isfile(path):
        raise InvalidParameterError(f"cannot read '{path}': no such file; check the path")
    mj = _compiled(lambda: mujoco.MjModel.from_xml_path(path), f"'{path}'")
    return from_mj_model(mj, frame_sites=frame_sites, tip=tip)


def from_mjcf_string(xml: str, *, frame_sites: bool = True, tip: str | None = None) -> Model:
    """``from_mjcf`` of MJCF text (files it includes are looked up from the working directory)."""
    mujoco = _mujoco()
    mj = _compiled(lambda: mujoco.MjModel.from_xml_string(xml), "the MJCF text")
    return from_mj_model(mj, frame_sites=frame_sites, tip=tip)


# ---- qpos / qvel <-> q / v --------------------------------------------------------------------------


def _joint_map(model: Model, mj: Any) -> list[tuple[int, int, int, int, int]]:
    """Per MuJoCo joint: (type, qpos address, dof address, diffik idx_q, diffik idx_v)."""
    if mj.nq != model.nq or mj.nv != model.nv:
        raise InvalidParameterError(
            f"the MuJoCo model has nq={mj.nq}, nv={mj.nv} and the diffik model nq={model.nq}, nv={model.nv}; "
            "pass the model made by Model.from_mjcf from the same MjModel"
        )
    return [
        (int(mj.jnt_type[j]), int(mj.jnt_qposadr[j]), int(mj.jnt_dofadr[j]), model.idx_q(n), model.idx_v(n))
        for j, n in enumerate(joint_names(mj))
    ]


def _rows(x: ArrayLike, n: int, what: str) -> tuple[np.ndarray, bool]:
    a = np.asarray(x, dtype=float)
    if a.ndim not in (1, 2) or a.shape[-1] != n:
        raise ShapeError(f"expected {what} of shape ({n},) or (N, {n}), got shape {a.shape}")
    return np.atleast_2d(a), a.ndim == 1


_WXYZ_TO_XYZW = [1, 2, 3, 0]
_XYZW_TO_WXYZ = [3, 0, 1, 2]


def qpos_to_q(model: Model, mj: Any, qpos: ArrayLike) -> np.ndarray:
    """diffik's q (nq,) or (N, nq) of MuJoCo's qpos, for a model made by ``Model.from_mjcf``."""
    mujoco = _mujoco()
    rows, one = _rows(qpos, mj.nq, "qpos")
    out = np.empty_like(rows)
    for kind, qa, _, iq, _ in _joint_map(model, mj):
        if kind == mujoco.mjtJoint.mjJNT_FREE:
            out[:, iq : iq + 3] = rows[:, qa : qa + 3]
            out[:, iq + 3 : iq + 7] = rows[:, qa + 3 : qa + 7][:, _WXYZ_TO_XYZW]
        elif kind == mujoco.mjtJoint.mjJNT_BALL:
            out[:, iq : iq + 4] = rows[:, qa : qa + 4][:, _WXYZ_TO_XYZW]
        else:
            out[:, iq] = rows[:, qa]
    return out[0] if one else out


def q_to_qpos(model: Model, mj: Any, q: ArrayLike) -> np.ndarray:
    """MuJoCo's qpos (nq,) or (N, nq) of diffik's q: the inverse of :func:`qpos_to_q`."""
    mujoco = _mujoco()
    rows, one = _rows(q, model.nq, "q")
    out = np.empty_like(rows)
    for kind, qa, _, iq, _ in _joint_map(model, mj):
        if kind == mujoco.mjtJoint.mjJNT_FREE:
            out[:, qa : qa + 3] = rows[:, iq : iq + 3]
            out[:, qa + 3 : qa + 7] = rows[:, iq + 3 : iq + 7][:, _XYZW_TO_WXYZ]
        elif kind == mujoco.mjtJoint.mjJNT_BALL:
            out[:, qa : qa + 4] = rows[:, iq : iq + 4][:, _XYZW_TO_WXYZ]
        else:
            out[:, qa] = rows[:, iq]
    return out[0] if one else out


def _free_rotation(mujoco: Any, quat_wxyz: np.ndarray) -> np.ndarray:
    R = np.zeros(9)
    quat = np.asarray(quat_wxyz, dtype=float)
    mujoco.mju_quat2Mat(R, quat / np.linalg.norm(quat))
    return R.reshape(3, 3)


def _velocities(model: Model, mj: Any, qpos: ArrayLike, x: ArrayLike, to_v: bool) -> np.ndarray:
    mujoco = _mujoco()
    q_rows, _ = _rows(qpos, mj.nq, "qpos")
    rows, one = _rows(x, mj.nv, "qvel" if to_v else "v")
    if q_rows.shape[0] != rows.shape[0]:
        raise ShapeError(f"expected as many qpos as velocities, got {q_rows.shape[0]} and {rows.shape[0]}")
    out = np.empty_like(rows)
    for kind, qa, da, _, iv in _joint_map(model, mj):
        src, dst = (da, iv) if to_v else (iv, da)
        width = {mujoco.mjtJoint.mjJNT_FREE: 6, mujoco.mjtJoint.mjJNT_BALL: 3}.get(kind, 1)
        out[:, dst : dst + width] = rows[:, src : src + width]
        if kind == mujoco.mjtJoint.mjJNT_FREE:  # linear velocity: MuJoCo's in world axes, diffik's in the body's
            for k in range(rows.shape[0]):
                R = _free_rotation(mujoco, q_rows[k, qa + 3 : qa + 7])
                lin = rows[k, src : src + 3]
                out[k, dst : dst + 3] = R.T @ lin if to_v else R @ lin
    return out[0] if one else out


def qvel_to_v(model: Model, mj: Any, qpos: ArrayLike, qvel: ArrayLike) -> np.ndarray:
    """diffik's v (nv,) or (N, nv) of MuJoCo's qvel at qpos (a free joint's linear velocity rotated into
    its body's axes; everything else as it is)."""
    return _velocities(model, mj, qpos, qvel, True)


def v_to_qvel(model: Model, mj: Any, qpos: ArrayLike, v: ArrayLike) -> np.ndarray:
    """MuJoCo's qvel (nv,) or (N, nv) of diffik's v at qpos: the inverse of :func:`qvel_to_v`."""
    return _velocities(model, mj, qpos, v, False)
