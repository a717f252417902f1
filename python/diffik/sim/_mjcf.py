"""The MJCF of a diffik ``Model``: one MuJoCo body per joint and per frame, the collision model's shapes
as geoms, joint limits, inertias, and velocity or position actuators.

Layout (all poses written with 17 significant digits, so MuJoCo's forward kinematics equals diffik's):

- body ``JOINT.axis`` for each joint, nested base to tip, placed by ``Model.joint_placements``; its
  hinge (revolute, continuous) or slide (prismatic) joint is at the body's origin about its z axis;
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


@dataclass
class MujocoModel:
    """A diffik robot built for MuJoCo.

    ``xml`` is the MJCF text, ``model`` the compiled ``mujoco.MjModel``; ``frame_bodies`` maps each
    frame name of the robot to its MuJoCo body id, ``obstacles`` each obstacle name to its mocap index;
    ``robot_geoms`` and ``obstacle_geoms`` are geom ids; ``actuator`` is ``"velocity"`` or
    ``"position"`` (a position actuator with a velocity actuator beside it per joint: PD with the
    commanded rate as the velocity reference).
    """

    xml: str
    model: Any
    robot: Model
    actuator: str
    frame_bodies: dict[str, int] = field(default_factory=dict)
    obstacles: dict[str, int] = field(default_factory=dict)
    robot_geoms: list[int] = field(default_factory=list)
    obstacle_geoms: list[int] = field(default_factory=list)

    def fk_error(self, q: np.ndarray) -> float:
        """Largest difference (m, and rad as a rotation-matrix entry) between MuJoCo's poses of the
        frame bodies and diffik's ``fk_all`` at the configurations ``q`` (N, n) or (n,)."""
        mujoco = _mujoco()
        Q = np.atleast_2d(np.asarray(q, dtype=float))
        data = mujoco.MjData(self.model)
        worst = 0.0
        for qk in Q:
            data.qpos[:] = qk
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
    gains: np.ndarray | None = None,
    gravity: bool = True,
    obstacles: list[tuple[str, Any, Any]] | None = None,
) -> str:
    """The MJCF text (see :func:`diffik.sim.mujoco_model`); ``gains`` (n,) the joint inertias that scale the
    actuator gains (1 when None)."""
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
    n = robot.nq
    scale = np.ones(n) if gains is None else np.asarray(gains, dtype=float)
    inertials = urdf_inertials(urdf, robot.base, robot.tip) if urdf is not None else {}

    root = ET.Element("mujoco", model=robot.name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="auto")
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

    # Joint bodies, nested base to tip.
    joint_bodies = []
    parent = world
    placements = robot.joint_placements
    lower, upper = robot.lower, robot.upper
    for i, (name, kind) in enumerate(zip(robot.joint_names, kinds, strict=True)):
        body = ET.SubElement(parent, "body", name=f"{name}.axis", gravcomp="1")
        _place(body, placements[i])
        j = ET.SubElement(body, "joint", name=name, type="slide" if kind == "prismatic" else "hinge", axis="0 0 1")
        if np.isfinite(lower[i]) and np.isfinite(upper[i]):
            j.set("range", f"{_num(lower[i])} {_num(upper[i])}")
        effort = robot.effort_limit[i]
        if np.isfinite(effort):
            j.set("actuatorfrcrange", f"{_num(-effort)} {_num(effort)}")
        j.set("damping", "0")
        joint_bodies.append(body)
        parent = body

    # Frame bodies with their geoms and inertias.
    geoms: dict[str, list[tuple[str, Any, np.ndarray]]] = {}
    if collision is not None:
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

    acts = ET.SubElement(root, "actuator")
    vlim = robot.velocity_limit
    for i, name in enumerate(robot.joint_names):
        m = max(float(scale[i]), 1e-6)
        if actuator == "velocity":
            a = ET.SubElement(acts, "velocity", name=name, joint=name, kv=_num(m / VELOCITY_TIME_CONSTANT))
            if np.isfinite(vlim[i]):
                a.set("ctrlrange", f"{_num(-vlim[i])} {_num(vlim[i])}")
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
    data = mujoco.MjData(model)
    data.qpos[:] = q0
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, M)  # MuJoCo 4
    except TypeError:  # pragma: no cover - MuJoCo 3's signature
        mujoco.mj_fullM(model, M, data.qM)
    xml = build_xml(robot, collision, gains=np.diag(M), **options)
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
    return MujocoModel(xml, model, robot, actuator, frames, mocap, robot_geoms, obstacle_geoms)


def _compile(mujoco: Any, xml: str) -> Any:
    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as e:
        raise InvalidParameterError(
            f"MuJoCo refused the model built from this robot: {e}; check the URDF's inertias and meshes"
        ) from e
