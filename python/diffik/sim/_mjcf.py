"""The MJCF of a diffik ``Model``: one MuJoCo body per joint and per frame, the collision model's shapes
as geoms, joint limits, inertias, and velocity or position actuators.

Layout (all poses written with 17 significant digits, so MuJoCo's forward kinematics equals diffik's):

- body ``JOINT.axis`` for each joint, a child of its parent joint's body (``Model.parents``; the world's
  for a joint on the base), placed by ``Model.joint_placements``; at the body's origin, about or along
  its z axis: a hinge (revolute, continuous), a slide (prismatic), a ball (spherical), a free joint
  (free-flyer, on the base only), or for a planar joint the slides ``JOINT.x``, ``JOINT.y`` and the
  hinge ``JOINT``; a mimic joint is a hinge or slide held to its master by an equality constraint;
- body ``FRAME`` for each frame of the model, a child of its parent joint's body (or of the world)
  placed by ``Model.frame_placements``; it carries the frame's geoms and inertia;
- body ``obstacle/NAME`` for each obstacle: a mocap body, so its pose can be set while simulating.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from os import PathLike
from typing import Any

import numpy as np

from .._diffik import Model, Shape
from .._errors import InvalidParameterError
from .._rotations import quat_wxyz as _quat
from ..ik import rpy_matrix
from ._sticks import add_sticks

#: The mass (kg) and rotational inertia (kg m^2, each principal axis) given to a joint none of whose
#: frames has an inertia in the URDF or a geometry to compute one from (at its first frame's origin).
DEFAULT_LINK_MASS = 0.5
DEFAULT_LINK_INERTIA = 1e-3
#: The density (kg/m^3) MuJoCo gives geoms when it computes a body's inertia from them (its default, water).
GEOM_DENSITY = 1000.0
#: Time constant (s) of each joint's velocity loop, and natural frequency (rad/s) of the position loop:
#: the actuator gains are these times the joint's diagonal inertia at the initial configuration.
VELOCITY_TIME_CONSTANT = 0.002
POSITION_FREQUENCY = 200.0
ACTUATORS = ("velocity", "position")

ROBOT_RGBA = (0.93, 0.50, 0.16, 1.0)
OBSTACLE_RGBA = (0.20, 0.45, 0.85, 0.6)


def _num(x: float) -> str:
    return repr(float(x)) if x != 0 else "0"


def _vec(v: Any) -> str:
    return " ".join(_num(x) for x in np.asarray(v, dtype=float).ravel())


def _place(el: ET.Element, T: np.ndarray) -> None:
    el.set("pos", _vec(T[:3, 3]))
    el.set("quat", _vec(_quat(T[:3, :3])))


@dataclass(frozen=True)
class JointMap:
    """How one joint of a diffik model is written in MuJoCo: ``mj_joints`` its MuJoCo joints (a planar
    joint's slides x, y and its hinge; one joint otherwise), ``iq``, ``iv`` where its values and rates
    start in q and v; a mimic joint's ``master`` (joint index) with ``multiplier`` and ``offset``
    (its value is ``multiplier * q[iq] + offset``, ``iq`` the master's)."""

    name: str
    kind: str
    mj_joints: tuple[str, ...]
    iq: int
    iv: int
    master: int | None = None
    multiplier: float = 1.0
    offset: float = 0.0
    placement: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def own(self) -> bool:
        """A one-value joint with a value of its own in q (not a mimic): the actuated joints."""
        return self.master is None and self.kind in ONE_VALUE


@dataclass
class MujocoModel:
    """A diffik robot built for MuJoCo.

    ``xml`` is the MJCF text, ``model`` the compiled ``mujoco.MjModel``; ``frame_bodies`` maps each
    frame name of the robot to its MuJoCo body id, ``obstacles`` each obstacle name to its mocap index;
    ``robot_geoms`` and ``obstacle_geoms`` are geom ids; ``actuator`` is ``"velocity"`` or
    ``"position"`` (a position actuator with a velocity actuator beside it per joint: PD with the
    commanded rate as the velocity reference). ``joints`` says how each joint is written (see
    :class:`JointMap`); :meth:`q_to_qpos`, :meth:`qpos_to_q` and :meth:`qvel_to_v` convert MuJoCo's
    state and diffik's (a quaternion is (w, x, y, z) in qpos and (x, y, z, w) in q; a free joint's
    linear velocity is in world axes in qvel and in the base's axes in v, a planar joint's likewise).
    """

    xml: str
    model: Any
    robot: Model
    actuator: str
    frame_bodies: dict[str, int] = field(default_factory=dict)
    obstacles: dict[str, int] = field(default_factory=dict)
    robot_geoms: list[int] = field(default_factory=list)
    obstacle_geoms: list[int] = field(default_factory=list)
    joints: list[JointMap] = field(default_factory=list)

    def _adr(self, name: str) -> tuple[int, int]:
        j = self.model.joint(name)
        return int(j.qposadr[0]), int(j.dofadr[0])

    def q_to_qpos(self, q: Any) -> np.ndarray:
        """MuJoCo's qpos (model.nq,) of diffik's q (robot.nq,)."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.robot.nq,):
            raise InvalidParameterError(f"q must have {self.robot.nq} values, got shape {q.shape}")
        out = np.array(self.model.qpos0, dtype=float)
        for jm in self.joints:
            a = self._adr(jm.mj_joints[0])[0]
            if jm.kind == "free-flyer":
                T = np.eye(4)
                T[:3, :3] = _quat_matrix(q[jm.iq + 3 : jm.iq + 7])
                T[:3, 3] = q[jm.iq : jm.iq + 3]
                if jm.placement is not None and not np.array_equal(jm.placement, np.eye(4)):
                    T = jm.placement @ T
                    out[a : a + 3], out[a + 3 : a + 7] = T[:3, 3], _quat(T[:3, :3])
                else:  # as given: MuJoCo normalises the quaternion as diffik does
                    out[a : a + 3], out[a + 3 : a + 7] = q[jm.iq : jm.iq + 3], q[jm.iq + 3 : jm.iq + 7][_TO_WXYZ]
            elif jm.kind == "spherical":
                out[a : a + 4] = q[jm.iq : jm.iq + 4][_TO_WXYZ]
            elif jm.kind == "planar":
                for k, mj in enumerate(jm.mj_joints):
                    out[self._adr(mj)[0]] = q[jm.iq + k]
            elif jm.master is not None:
                out[a] = jm.multiplier * q[jm.iq] + jm.offset
            else:
                out[a] = q[jm.iq]
        return out

    def qpos_to_q(self, qpos: Any) -> np.ndarray:
        """diffik's q (robot.nq,) of MuJoCo's qpos (model.nq,): the inverse of :meth:`q_to_qpos`."""
        qpos = np.asarray(qpos, dtype=float)
        out = np.zeros(self.robot.nq)
        for jm in self.joints:
            a = self._adr(jm.mj_joints[0])[0]
            if jm.kind == "free-flyer":
                T = np.eye(4)
                T[:3, :3] = _quat_matrix(qpos[a + 3 : a + 7][_TO_XYZW])
                T[:3, 3] = qpos[a : a + 3]
                if jm.placement is not None and not np.array_equal(jm.placement, np.eye(4)):
                    T = np.linalg.inv(jm.placement) @ T
                    out[jm.iq : jm.iq + 3], out[jm.iq + 3 : jm.iq + 7] = T[:3, 3], _quat(T[:3, :3])[_TO_XYZW]
                else:
                    out[jm.iq : jm.iq + 3], out[jm.iq + 3 : jm.iq + 7] = qpos[a : a + 3], qpos[a + 3 : a + 7][_TO_XYZW]
            elif jm.kind == "spherical":
                out[jm.iq : jm.iq + 4] = qpos[a : a + 4][_TO_XYZW]
            elif jm.kind == "planar":
                for k, mj in enumerate(jm.mj_joints):
                    out[jm.iq + k] = qpos[self._adr(mj)[0]]
            elif jm.master is None:
                out[jm.iq] = qpos[a]
        return out

    def qvel_to_v(self, qpos: Any, qvel: Any) -> np.ndarray:
        """diffik's v (robot.nv,) of MuJoCo's qvel (model.nv,) at qpos."""
        qpos, qvel = np.asarray(qpos, dtype=float), np.asarray(qvel, dtype=float)
        out = np.zeros(self.robot.nv)
        for jm in self.joints:
            a, d = self._adr(jm.mj_joints[0])
            if jm.kind == "free-flyer":  # MuJoCo: linear in world axes, angular in the body's
                R = _quat_matrix(qpos[a + 3 : a + 7][_TO_XYZW])
                out[jm.iv : jm.iv + 3] = R.T @ qvel[d : d + 3]
                out[jm.iv + 3 : jm.iv + 6] = qvel[d + 3 : d + 6]
            elif jm.kind == "spherical":
                out[jm.iv : jm.iv + 3] = qvel[d : d + 3]
            elif jm.kind == "planar":  # MuJoCo's slides along the parent's x and y; diffik's in the base's axes
                dx, dy, dyaw = (self._adr(mj)[1] for mj in jm.mj_joints)
                yaw = qpos[self._adr(jm.mj_joints[2])[0]]
                c, s_ = np.cos(yaw), np.sin(yaw)
                out[jm.iv] = c * qvel[dx] + s_ * qvel[dy]
                out[jm.iv + 1] = -s_ * qvel[dx] + c * qvel[dy]
                out[jm.iv + 2] = qvel[dyaw]
            elif jm.master is None:
                out[jm.iv] = qvel[d]
        return out

    def actuated_dofs(self) -> np.ndarray:
        """MuJoCo's dof address of each actuated joint, in v order (the joints with a value of their own)."""
        return np.array([self._adr(jm.name)[1] for jm in self.joints if jm.own], dtype=int)

    def fk_error(self, q: np.ndarray) -> float:
        """Largest difference (m, and rad as a rotation-matrix entry) between MuJoCo's poses of the
        frame bodies and diffik's ``fk_all`` at the configurations ``q`` (N, n) or (n,)."""
        mujoco = _mujoco()
        Q = np.atleast_2d(np.asarray(q, dtype=float))
        data = mujoco.MjData(self.model)
        worst = 0.0
        for qk in Q:
            data.qpos[:] = self.q_to_qpos(qk)
            mujoco.mj_kinematics(self.model, data)
            want = dict(zip(self.robot.frame_names, self.robot.fk_all(qk), strict=True))
            for name, body in self.frame_bodies.items():
                T = want[name]
                worst = max(
                    worst,
                    float(np.abs(data.xpos[body] - T[:3, 3]).max()),
                    float(np.abs(data.xmat[body].reshape(3, 3) - T[:3, :3]).max()),
                )
        return worst


ONE_VALUE = ("revolute", "continuous", "prismatic")
_TO_WXYZ = [3, 0, 1, 2]
_TO_XYZW = [1, 2, 3, 0]


def _quat_matrix(xyzw: np.ndarray) -> np.ndarray:
    """The rotation matrix of a quaternion (x, y, z, w), normalised first."""
    x, y, z, w = np.asarray(xyzw, dtype=float) / np.linalg.norm(xyzw)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _own_values(robot: Model, q: np.ndarray) -> np.ndarray:
    """Each one-value joint's own value (angle or travel) at q, read from its internal frame's pose relative
    to its parent's (NaN for the other kinds)."""
    poses = robot.fk_all(q)
    names, fparents, fplace = robot.frame_names, robot.frame_parents, robot.frame_placements
    internal: dict[int, np.ndarray] = {}
    for k, (name, parent) in enumerate(zip(names, fparents, strict=True)):
        if parent is not None and (parent not in internal or name == robot.joint_names[parent]):
            internal[parent] = poses[k] @ np.linalg.inv(fplace[k])
    out = np.full(len(robot.joint_names), np.nan)
    placements = robot.joint_placements
    for i, (kind, parent) in enumerate(zip(robot.joint_kinds, robot.parents, strict=True)):
        if kind not in ONE_VALUE or i not in internal:
            continue
        above = np.eye(4) if parent is None else internal[parent]
        M = np.linalg.solve(above @ placements[i], internal[i])
        out[i] = M[2, 3] if kind == "prismatic" else math.atan2(M[1, 0], M[0, 0])
    return out


def joint_map(robot: Model) -> list[JointMap]:
    """How each joint of ``robot`` is written in MuJoCo (:class:`JointMap`), mimic joints found among the
    one-value joints sharing an entry of q (the master is the one whose value is that entry)."""
    names, kinds, parents = robot.joint_names, robot.joint_kinds, robot.parents
    placements = robot.joint_placements
    iq = [robot.idx_q(n) for n in names]
    iv = [robot.idx_v(n) for n in names]
    groups: dict[int, list[int]] = {}
    for i, kind in enumerate(kinds):
        if kind in ONE_VALUE:
            groups.setdefault(iq[i], []).append(i)
    shared = {k: g for k, g in groups.items() if len(g) > 1}
    slope, intercept = {}, {}
    if shared:  # each member's value at two values of the shared entry: value = slope * q + intercept
        qa = robot.neutral()
        qa[list(shared)] = 0.0
        qb = qa.copy()
        qb[list(shared)] = 0.5
        va, vb = _own_values(robot, qa), _own_values(robot, qb)
        for g in shared.values():
            for i in g:
                slope[i], intercept[i] = (vb[i] - va[i]) / 0.5, va[i]
    out = []
    for i, (name, kind, parent) in enumerate(zip(names, kinds, parents, strict=True)):
        if kind == "free-flyer" and parent is not None:
            raise InvalidParameterError(
                f"joint '{name}' is a free-flyer below joint '{names[parent]}'; MuJoCo has free joints on the "
                "world only: make it the model's base (floating_base='free')"
            )
        master, mult, off = None, 1.0, 0.0
        members = shared.get(iq[i]) if kind in ONE_VALUE else None
        if members is not None:
            heads = [k for k in members if abs(slope[k] - 1.0) < 1e-9 and abs(intercept[k]) < 1e-9]
            if not heads or not np.isfinite(slope[i]):
                raise InvalidParameterError(
                    f"joint '{name}' shares q[{iq[i]}] with {', '.join(names[k] for k in members if k != i)} and no "
                    "joint of them takes that value as it is: this model cannot be written for MuJoCo"
                )
            if i != heads[0]:
                master, mult, off = heads[0], float(slope[i]), float(intercept[i])
        mj = (f"{name}.x", f"{name}.y", name) if kind == "planar" else (name,)
        out.append(JointMap(name, kind, mj, iq[i], iv[i], master, mult, off, placements[i]))
    return out


def _mujoco():
    try:
        import mujoco  # type: ignore[import-untyped]
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError('diffik.sim needs MuJoCo: pip install "diffik[sim]"') from e
    return mujoco


def urdf_inertials(
    path: str | PathLike[str], base: str | None = None, tip: str | None = None
) -> dict[str, tuple[float, np.ndarray, np.ndarray]]:
    """The ``<inertial>`` of each link of a URDF file: ``{link: (mass kg, origin (4, 4), inertia (3, 3) kg m^2)}``.

    The inertia is about the centre of mass, in the axes of the inertial origin. The text is loaded
    first as diffik loads it (``base``, ``tip`` as in ``Model.from_urdf``), so hostile XML is refused
    before this parser sees it. Links without a positive mass and a positive-definite inertia are left out.
    """
    with open(path, encoding="utf-8") as f:
        text = f.read()
    Model.from_urdf_string(text, base=base, tip=tip)  # the XML guard: depth, entities, root
    out = {}
    for link in ET.fromstring(text).iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass_el, inertia_el = inertial.find("mass"), inertial.find("inertia")
        if mass_el is None or inertia_el is None:
            continue
        mass = float(mass_el.get("value", "0"))
        g = {k: float(inertia_el.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        inertia = np.array(
            [[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]], [g["ixz"], g["iyz"], g["izz"]]]
        )
        origin = np.eye(4)
        o = inertial.find("origin")
        if o is not None:
            origin[:3, 3] = [float(v) for v in o.get("xyz", "0 0 0").split()]
            r, p, y = (float(v) for v in o.get("rpy", "0 0 0").split())
            origin[:3, :3] = rpy_matrix(r, p, y)
        if mass > 0 and np.all(np.isfinite(inertia)) and np.all(np.linalg.eigvalsh(inertia) > 0):
            out[link.get("name", "")] = (mass, origin, inertia)
    return out


def _geom(parent: ET.Element, name: str, shape: Any, placement: np.ndarray, assets: ET.Element, robot: bool) -> None:
    """One geom of ``shape`` placed by ``placement`` (4, 4) in ``parent``'s frame."""
    g = ET.SubElement(parent, "geom", name=name)
    kind = shape.kind
    if kind == "sphere":
        g.set("type", "sphere")
        g.set("size", _num(shape.radius))
        g.set("pos", _vec(placement[:3, 3]))
    elif kind == "capsule":
        a = placement[:3, :3] @ shape.a + placement[:3, 3]
        b = placement[:3, :3] @ shape.b + placement[:3, 3]
        if np.linalg.norm(b - a) < 1e-12:
            g.set("type", "sphere")
            g.set("pos", _vec(a))
        else:
            g.set("type", "capsule")
            g.set("fromto", f"{_vec(a)} {_vec(b)}")
        g.set("size", _num(shape.radius))
    elif kind == "box":
        g.set("type", "box")
        g.set("size", _vec(shape.half_extents))
        _place(g, placement)
    elif kind == "convex hull":
        mesh = f"{name}.hull"
        ET.SubElement(assets, "mesh", name=mesh, vertex=_vec(shape.vertices))
        g.set("type", "mesh")
        g.set("mesh", mesh)
        _place(g, placement)
    elif kind == "half-space":
        if robot:
            raise InvalidParameterError(f"geometry '{name}': a half-space can only be an obstacle")
        n = np.asarray(shape.normal, dtype=float)
        T = placement @ _frame_with_z(n, shape.offset)
        g.set("type", "plane")
        g.set("size", "0 0 1")
        _place(g, T)
    else:  # pragma: no cover - every Shape kind is handled above
        raise InvalidParameterError(f"geometry '{name}': shape kind '{kind}' cannot be simulated")
    # Robot geoms touch obstacles (contype 1 & conaffinity 1); robot pairs only as listed in <contact>.
    g.set("contype", "1" if robot else "0")
    g.set("conaffinity", "0" if robot else "1")
    g.set("rgba", _vec(ROBOT_RGBA if robot else OBSTACLE_RGBA))
    g.set("group", "1" if robot else "2")


def _limits(joint: ET.Element, lo: float, hi: float) -> None:
    if np.isfinite(lo) and np.isfinite(hi):
        joint.set("range", f"{_num(lo)} {_num(hi)}")


def _frame_with_z(n: np.ndarray, offset: float) -> np.ndarray:
    """A frame whose z axis is ``n`` and whose origin is ``offset * n``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, n)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(n, x), n])
    T[:3, 3] = offset * n
    return T


def build_xml(
    robot: Model,
    collision: Any = None,
    *,
    actuator: str = "velocity",
    timestep: float = 0.001,
    urdf: str | PathLike[str] | None = None,
    gains: dict[str, float] | None = None,
    gravity: bool = True,
    obstacles: list[tuple[str, Any, Any]] | None = None,
) -> str:
    """The MJCF text (see :func:`diffik.sim.mujoco_model`); ``gains`` the joint inertias that scale the
    actuator gains, by joint name (1 when None)."""
    if actuator not in ACTUATORS:
        raise InvalidParameterError(f"unknown actuator '{actuator}'; choose one of {', '.join(ACTUATORS)}")
    if not (math.isfinite(timestep) and 0 < timestep <= 0.1):
        raise InvalidParameterError(f"timestep = {timestep} s; give a time step in (0, 0.1] s, e.g. 0.001")
    kinds = robot.joint_kinds
    if "helical" in kinds:
        raise InvalidParameterError(
            f"joint '{robot.joint_names[kinds.index('helical')]}' is helical; MuJoCo has no screw joint, so this "
            "model cannot be simulated (make it a revolute and a prismatic joint)"
        )
    joints = joint_map(robot)
    scale = {} if gains is None else dict(gains)
    tree = not robot.is_chain or not robot.has_one_value_joints
    inertials = urdf_inertials(urdf, None if tree else robot.base, None if tree else robot.tip) if urdf else {}

    root = ET.Element("mujoco", model=robot.name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="auto", balanceinertia="true")
    ET.SubElement(
        root, "option", timestep=_num(timestep), integrator="implicitfast", gravity="0 0 -9.81" if gravity else "0 0 0"
    )
    ET.SubElement(root, "default").append(ET.Element("geom", density=_num(GEOM_DENSITY)))
    assets = ET.SubElement(root, "asset")
    ET.SubElement(
        assets,
        "texture",
        name="sky",
        type="skybox",
        builtin="gradient",
        rgb1="1 1 1",
        rgb2="0.6 0.7 0.8",
        width="64",
        height="64",
    )
    ET.SubElement(
        assets,
        "texture",
        name="grid",
        type="2d",
        builtin="checker",
        rgb1="0.9 0.9 0.9",
        rgb2="0.75 0.76 0.8",
        width="256",
        height="256",
    )
    ET.SubElement(assets, "material", name="grid", texture="grid", texrepeat="8 8")
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", pos="0 0 3", dir="0 0 -1", directional="true")
    # A floor to see, not to touch (no contact type): the robot's base plane, z = 0.
    ET.SubElement(
        world, "geom", name="floor", type="plane", size="2 2 0.01", material="grid", contype="0", conaffinity="0"
    )

    # Joint bodies: each in its parent joint's body (the world's for a joint on the base).
    joint_bodies: list[ET.Element] = []
    placements = robot.joint_placements
    lower, upper = robot.lower, robot.upper
    effort = robot.effort_limit
    equality = None
    for i, jm in enumerate(joints):
        parent = robot.parents[i]
        body = ET.SubElement(world if parent is None else joint_bodies[parent], "body", name=f"{jm.name}.axis")
        body.set("gravcomp", "1")
        _place(body, placements[i])
        joint_bodies.append(body)
        if jm.kind == "free-flyer":
            ET.SubElement(body, "freejoint", name=jm.name)
            continue
        if jm.kind == "spherical":
            ET.SubElement(body, "joint", name=jm.name, type="ball", damping="0")
            continue
        if jm.kind == "planar":  # x then y along the parent's axes, then the yaw: Trans(x, y, 0) Rz(yaw)
            for k, (mj, axis) in enumerate(zip(jm.mj_joints, ("1 0 0", "0 1 0", "0 0 1"), strict=True)):
                j = ET.SubElement(body, "joint", name=mj, type="hinge" if k == 2 else "slide", axis=axis)
                _limits(j, lower[jm.iq + k], upper[jm.iq + k])
                j.set("damping", "0")
            continue
        j = ET.SubElement(
            body, "joint", name=jm.name, type="slide" if jm.kind == "prismatic" else "hinge", axis="0 0 1"
        )
        if jm.master is not None:  # a mimic joint: held to its master by an equality constraint
            lo = jm.multiplier * np.array([lower[jm.iq], upper[jm.iq]]) + jm.offset
            _limits(j, float(np.min(lo)), float(np.max(lo)))
            if equality is None:
                equality = ET.Element("equality")
            ET.SubElement(
                equality,
                "joint",
                name=f"{jm.name}.mimic",
                joint1=jm.name,
                joint2=joints[jm.master].name,
                polycoef=f"{_num(jm.offset)} {_num(jm.multiplier)} 0 0 0",
            )
        else:
            _limits(j, lower[jm.iq], upper[jm.iq])
            if np.isfinite(effort[jm.iv]):
                j.set("actuatorfrcrange", f"{_num(-effort[jm.iv])} {_num(effort[jm.iv])}")
        j.set("damping", "0")

    # Frame bodies with their geoms and inertias; sticks to see a robot that has no geometry.
    geoms: dict[str, list[tuple[str, Any, np.ndarray]]] = {}
    if collision is None:
        add_sticks(robot, world, joint_bodies)
    else:
        check_collision(robot, collision)
        for gname, frame, shape, placement in collision.geometries:
            geoms.setdefault(frame, []).append((gname, shape, placement))
    frame_parents = robot.frame_parents
    frame_bodies = {}
    for fname, parent_joint, placement in zip(robot.frame_names, frame_parents, robot.frame_placements, strict=True):
        host = world if parent_joint is None else joint_bodies[parent_joint]
        body = ET.SubElement(host, "body", name=fname, gravcomp="1")
        _place(body, placement)
        frame_bodies[fname] = body
        if fname in inertials:
            mass, origin, inertia = inertials[fname]
            inertia = origin[:3, :3] @ inertia @ origin[:3, :3].T  # in the link's axes
            full = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
            ET.SubElement(body, "inertial", pos=_vec(origin[:3, 3]), mass=_num(mass), fullinertia=_vec(full))
        for gname, shape, gplace in geoms.get(fname, []):
            _geom(body, gname, shape, gplace, assets, robot=True)
    # A joint whose frames have neither inertia nor geometry gets the documented default on its first frame.
    for k, body in enumerate(joint_bodies):
        frames = [f for f, p in zip(robot.frame_names, frame_parents, strict=True) if p == k]
        if not any(f in inertials or f in geoms for f in frames):
            host = frame_bodies[frames[0]] if frames else body
            ET.SubElement(
                host,
                "inertial",
                pos="0 0 0",
                mass=_num(DEFAULT_LINK_MASS),
                diaginertia=_vec([DEFAULT_LINK_INERTIA] * 3),
            )

    # Obstacles: mocap bodies.
    for oname, shape, pose in obstacle_list(collision, obstacles):
        body = ET.SubElement(world, "body", name=f"obstacle/{oname}", mocap="true")
        _place(body, np.asarray(pose, dtype=float))
        _geom(body, f"obstacle/{oname}", shape, np.eye(4), assets, robot=False)

    # The collision model's self pairs, as explicit contact pairs.
    if collision is not None:
        obstacle_names = {name for name, _, _ in obstacle_list(collision, obstacles)}
        contact = ET.SubElement(root, "contact")
        for a, b in collision.pairs:
            if b not in obstacle_names:
                ET.SubElement(contact, "pair", geom1=a, geom2=b)

    if equality is not None:
        root.append(equality)
    acts = ET.SubElement(root, "actuator")
    vlim = robot.velocity_limit
    for jm in sorted((jm for jm in joints if jm.own), key=lambda jm: jm.iv):
        name, i = jm.name, jm.iq
        m = max(float(scale.get(name, 1.0)), 1e-6)
        if actuator == "velocity":
            a = ET.SubElement(acts, "velocity", name=name, joint=name, kv=_num(m / VELOCITY_TIME_CONSTANT))
            if np.isfinite(vlim[jm.iv]):
                a.set("ctrlrange", f"{_num(-vlim[jm.iv])} {_num(vlim[jm.iv])}")
        else:
            w = POSITION_FREQUENCY
            a = ET.SubElement(acts, "position", name=f"{name}.position", joint=name, kp=_num(m * w * w))
            if np.isfinite(lower[i]) and np.isfinite(upper[i]):
                a.set("ctrlrange", f"{_num(lower[i])} {_num(upper[i])}")
            ET.SubElement(acts, "velocity", name=f"{name}.velocity", joint=name, kv=_num(2.0 * m * w))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


def check_collision(robot: Model, collision: Any) -> None:
    """Refuses a collision model that is not one, or whose geometries sit on frames ``robot`` does not have."""
    from ..collision import CollisionModel

    if not isinstance(collision, CollisionModel):
        raise InvalidParameterError(
            f"collision must be a dk.collision.CollisionModel, 'builtin' or None, got {type(collision).__name__}"
        )
    frames = set(robot.frame_names)
    for name, frame, _, _ in collision.geometries:
        if frame not in frames:
            raise InvalidParameterError(
                f"geometry '{name}' is on frame '{frame}', which '{robot.name}' does not have: the collision model "
                "was built for another robot; build it with this one"
            )


def obstacle_list(collision: Any, extra: list[tuple[str, Any, Any]] | None) -> list[tuple[str, Any, Any]]:
    """The collision model's obstacles and the ``extra`` ones, as (name, shape, pose (4, 4)); names unique."""
    items = list(collision.obstacles) if collision is not None else []
    for item in extra or []:
        if not (isinstance(item, tuple | list) and len(item) == 3):
            raise InvalidParameterError(
                f"an obstacle is a tuple (name, shape, pose (4, 4)), got {item!r}; e.g. "
                '("ball", dk.collision.Sphere(0.05), pose)'
            )
        if not isinstance(item[1], Shape):
            raise InvalidParameterError(
                f"obstacle '{item[0]}': its shape must be a dk.collision shape (Sphere, Capsule, Box, HalfSpace, "
                f"ConvexHull), got {type(item[1]).__name__}"
            )
        pose = np.asarray(item[2], dtype=float)
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
            raise InvalidParameterError(f"obstacle '{item[0]}': its pose must be a finite (4, 4) array")
        items.append((str(item[0]), item[1], pose))
    names = [name for name, _, _ in items]
    for name in names:
        if names.count(name) > 1:
            raise InvalidParameterError(f"two obstacles are named '{name}'; give each its own name")
    return items


def compile_model(
    robot: Model, collision: Any, actuator: str, timestep: float, urdf, q0, gravity: bool, obstacles=None
):
    """Builds the MJCF twice: once to measure each joint's diagonal inertia at ``q0``, then with the
    actuator gains scaled by it. Returns a :class:`MujocoModel`."""
    mujoco = _mujoco()
    options = dict(actuator=actuator, timestep=timestep, urdf=urdf, gravity=gravity, obstacles=obstacles)
    xml = build_xml(robot, collision, **options)
    model = _compile(mujoco, xml)
    joints = joint_map(robot)
    data = mujoco.MjData(model)
    data.qpos[:] = MujocoModel(xml, model, robot, actuator, joints=joints).q_to_qpos(q0)
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, M)  # MuJoCo 4
    except TypeError:  # pragma: no cover - MuJoCo 3's signature
        mujoco.mj_fullM(model, M, data.qM)
    diag = np.diag(M)
    gains = {jm.name: float(diag[int(model.joint(jm.name).dofadr[0])]) for jm in joints if jm.own}
    xml = build_xml(robot, collision, gains=gains, **options)
    model = _compile(mujoco, xml)
    body = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b): b for b in range(model.nbody)}
    frames = {f: body[f] for f in robot.frame_names}
    mocap: dict[str, int] = {}
    obstacle_geoms: list[int] = []
    robot_geoms: list[int] = []
    robot_names = set(collision.geometry_names) if collision is not None else set()
    for g in range(model.ngeom):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        if name.startswith("obstacle/"):
            obstacle_geoms.append(g)
        elif name in robot_names:
            robot_geoms.append(g)
    for oname, _, _ in obstacle_list(collision, obstacles):
        mocap[oname] = int(model.body_mocapid[body[f"obstacle/{oname}"]])
    return MujocoModel(xml, model, robot, actuator, frames, mocap, robot_geoms, obstacle_geoms, joints)


def _compile(mujoco: Any, xml: str) -> Any:
    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as e:
        raise InvalidParameterError(
            f"MuJoCo refused the model built from this robot: {e}; check the URDF's inertias and meshes"
        ) from e
