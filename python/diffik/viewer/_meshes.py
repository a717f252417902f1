"""The viewer's meshes: collision shapes as triangle meshes, sticks for a robot without geometry, and a
URDF's visual meshes."""

from __future__ import annotations

import pathlib
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import Any

import numpy as np

from .._diffik import Model
from .._errors import DiffikError, InvalidParameterError, UrdfError
from ..ik import rpy_matrix


def joint_poses(robot: Model, q: np.ndarray) -> list[np.ndarray]:
    """Base-frame poses of the joints' internal frames (z along each axis) at ``q``, every joint of a tree
    (read from ``fk_all``: a frame of joint i placed by ``frame_placements`` in joint i's internal frame)."""
    poses = robot.fk_all(q)
    internal: dict[int, np.ndarray] = {}
    for k, (name, parent) in enumerate(zip(robot.frame_names, robot.frame_parents, strict=True)):
        if parent is not None and (parent not in internal or name == robot.joint_names[parent]):
            internal[parent] = poses[k] @ np.linalg.inv(robot.frame_placements[k])
    out: list[np.ndarray] = []
    placements = robot.joint_placements
    for i, parent in enumerate(robot.parents):  # a joint without frames: its placement after its parent's
        out.append(internal.get(i, (np.eye(4) if parent is None else out[parent]) @ placements[i]))
    return out


def stick_geometries(robot: Model, radius: float | None = None) -> list[tuple[str, str, Any, np.ndarray]]:
    """Sticks for a robot without geometry, as ``(name, frame, Capsule, placement (4, 4))``: for each joint
    a capsule from its origin to each child joint's origin (every branch), or to its farthest frame when it
    has no child; for a fixed-base tree, from the base's origin to the joints on it. ``radius`` m (default 4 %
    of the reach, at least 1 cm; 2 cm when the reach is unknown, as for a tree)."""
    from ..collision import Capsule

    q = robot.neutral()
    poses = robot.fk_all(q)
    names, fparents = robot.frame_names, robot.frame_parents
    joints = joint_poses(robot, q)
    if radius is None:
        try:
            radius = max(0.01, 0.04 * robot.reach()[1])
        except DiffikError:
            radius = 0.02
    out: list[tuple[str, str, Any, np.ndarray]] = []
    floating = any(
        k in ("free-flyer", "planar") for k, p in zip(robot.joint_kinds, robot.parents, strict=True) if p is None
    )

    def stick(frame: str, a: np.ndarray, b: np.ndarray) -> None:  # a == b: a ball at the joint
        X = np.linalg.inv(poses[names.index(frame)])
        pa, pb = (X @ np.append(a, 1.0))[:3], (X @ np.append(b, 1.0))[:3]
        out.append((f"stick_{len(out)}", frame, Capsule(radius, a=pa, b=pb), np.eye(4)))

    for i, J in enumerate(joints):
        frames = [k for k, p in enumerate(fparents) if p == i]
        if not frames:
            continue
        children = [c for c, p in enumerate(robot.parents) if p == i]
        ends = [joints[c][:3, 3] for c in children]
        if not ends:
            far = max(frames, key=lambda k: np.linalg.norm(poses[k][:3, 3] - J[:3, 3]))
            ends = [poses[far][:3, 3]]
        for end in ends:
            stick(names[frames[0]], J[:3, 3], end)
        base = poses[names.index(robot.base)][:3, 3]
        if robot.parents[i] is None and not floating and not robot.is_chain and np.linalg.norm(J[:3, 3] - base) > 0:
            stick(robot.base, base, J[:3, 3])  # a palm, a torso
    return out


def stick_collision(robot: Model, radius: float | None = None) -> Any:
    """A collision model of sticks (:func:`stick_geometries`); for drawing a robot that has no collision
    geometry. Its joints must each have one value (a collision model's rule)."""
    from ..collision import CollisionModel

    geometries = [(frame, shape) for _, frame, shape, _ in stick_geometries(robot, radius)]
    return CollisionModel(robot, geometries=geometries, pairs=[])


def shape_mesh(shape: Any) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3), faces (F, 3)) of a collision shape in its own frame."""
    import trimesh  # a dependency of viser

    kind = shape.kind
    if kind == "sphere":
        m = trimesh.creation.icosphere(subdivisions=2, radius=shape.radius)
    elif kind == "capsule":
        a, b = np.asarray(shape.a), np.asarray(shape.b)
        length = float(np.linalg.norm(b - a))
        m = trimesh.creation.capsule(height=length, radius=shape.radius, count=[16, 16])
        if length > 0:
            z = (b - a) / length
            helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
            x = np.cross(helper, z)
            x /= np.linalg.norm(x)
            T = np.eye(4)
            T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
            T[:3, 3] = 0.5 * (a + b)
            m.apply_transform(T)
        else:
            m.apply_translation(a)
    elif kind == "box":
        m = trimesh.creation.box(extents=2 * np.asarray(shape.half_extents))
    elif kind == "convex hull":
        m = trimesh.convex.convex_hull(np.asarray(shape.vertices))
    else:
        raise InvalidParameterError(f"a {kind} cannot be drawn; give obstacles a bounded shape")
    return np.asarray(m.vertices, dtype=np.float32), np.asarray(m.faces, dtype=np.uint32)


def ellipsoid_mesh(axes: np.ndarray, lengths: np.ndarray, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """An ellipsoid's mesh (vertices (V, 3) float32, faces (F, 3) uint32) about the origin: semi-axes along the
    columns of ``axes`` (3, k), of lengths ``scale * lengths`` (k,) (at least 2 mm; a missing axis flat)."""
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    full = np.zeros(3)
    full[: len(lengths)] = lengths
    basis = np.zeros((3, 3))
    basis[:, : axes.shape[1]] = axes
    A = basis * np.maximum(scale * full, 2e-3)
    v = np.asarray(sphere.vertices) @ A.T
    return v.astype(np.float32), np.asarray(sphere.faces, dtype=np.uint32)


def rotation_from_wxyz(wxyz: np.ndarray) -> np.ndarray:
    w, x, y, z = wxyz / np.linalg.norm(wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _resolve(filename: str, urdf_dir: pathlib.Path, package_dirs: list[pathlib.Path]) -> pathlib.Path | None:
    """The file a URDF mesh name points at: ``package://NAME/rest`` in ``DIR/NAME/rest`` (or ``DIR/rest``
    when DIR is named NAME) for each of ``package_dirs``, ``file://`` paths, or paths relative to the URDF.
    A ``package://`` name that leaves its package (``..``, an absolute path) raises UrdfError."""
    if filename.startswith("package://"):
        name, _, rest = filename[len("package://") :].partition("/")
        parts = pathlib.PurePosixPath(rest).parts
        if name in ("", ".", "..") or "\\" in filename or rest.startswith("/") or any(p == ".." for p in parts):
            shown = filename if len(filename) <= 80 else filename[:80] + "..."
            raise UrdfError(
                f"mesh '{shown}' leaves its package (a package name and a path inside it, without '..' or a "
                "leading '/', are expected: package://NAME/path/to/mesh)"
            )
        for d in package_dirs:
            for candidate in (d / name / rest, d / rest if d.name == name else None):
                if candidate is not None and candidate.is_file():
                    return candidate
        return None
    path = pathlib.Path(filename[len("file://") :] if filename.startswith("file://") else filename)
    path = path if path.is_absolute() else urdf_dir / path
    return path if path.is_file() else None


def urdf_visuals(
    robot: Model, urdf: str | pathlib.Path, package_dirs: Sequence[str | pathlib.Path] | None = None
) -> list[tuple[str, Any, np.ndarray]] | None:
    """The ``<visual>`` elements of ``robot``'s links in ``urdf``: ``[(frame, trimesh.Trimesh, placement (4, 4)
    in the frame)]``, meshes loaded by trimesh (STL, OBJ, PLY; COLLADA with pycollada) and scaled, boxes,
    cylinders and spheres made. None when a link of the chain has a visual that cannot be loaded (a missing
    file, an unreadable format), so the caller draws the collision model instead. The text is loaded as
    diffik loads URDFs first (the XML guard)."""
    import trimesh  # a dependency of viser

    path = pathlib.Path(urdf)
    text = path.read_text(encoding="utf-8")
    if robot.is_chain and robot.has_one_value_joints:
        Model.from_urdf_string(text, base=robot.base, tip=robot.tip)
    else:  # a tree, a floating base: the whole file
        Model.from_urdf_string(text)
    frames = set(robot.frame_names)
    dirs = [pathlib.Path(d) for d in (package_dirs or [])] + list(path.resolve().parents)[:6]
    out = []
    for link in ET.fromstring(text).iter("link"):
        name = link.get("name", "")
        if name not in frames:
            continue
        for visual in link.findall("visual"):
            placement = np.eye(4)
            origin = visual.find("origin")
            if origin is not None:
                placement[:3, 3] = [float(v) for v in origin.get("xyz", "0 0 0").split()]
                placement[:3, :3] = rpy_matrix(*(float(v) for v in origin.get("rpy", "0 0 0").split()))
            geometry = visual.find("geometry")
            shape = None if geometry is None else next(iter(geometry), None)
            if shape is None:
                continue
            try:
                if shape.tag == "mesh":
                    file = _resolve(shape.get("filename", ""), path.parent, dirs)
                    if file is None:
                        return None
                    mesh = trimesh.load(str(file), force="mesh")
                    mesh.apply_scale([float(v) for v in shape.get("scale", "1 1 1").split()])
                elif shape.tag == "box":
                    mesh = trimesh.creation.box(extents=[float(v) for v in shape.get("size", "0 0 0").split()])
                elif shape.tag == "cylinder":
                    mesh = trimesh.creation.cylinder(float(shape.get("radius", 0)), float(shape.get("length", 0)))
                elif shape.tag == "sphere":
                    mesh = trimesh.creation.icosphere(subdivisions=2, radius=float(shape.get("radius", 0)))
                else:
                    return None
            except UrdfError:
                raise  # a mesh name that leaves its package is an error, not a visual to skip
            except (ValueError, OSError, ImportError, KeyError, IndexError):
                return None
            out.append((name, mesh, placement))
    return out or None
