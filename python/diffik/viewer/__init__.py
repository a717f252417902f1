"""An interactive viewer in the browser (``pip install "diffik[viewer]"``, built on viser).

``dk.viewer.show(robot)`` (or ``diffik view ROBOT``) serves a page on http://127.0.0.1:8080: the robot drawn
from its collision model (the built-in capsules, a URDF's collision meshes as convex hulls, or sticks
between the joints when it has none), a target gizmo to drag that the tip follows through IK or a
controller, a slider per joint, and live readouts of the tip's smallest singular value, manipulability,
condition number and the singularity analysis's explanation (``dk.analyze(...).explain()``), red near a
singularity, with the tip's translational velocity ellipsoid drawn at the tip (its semi-axes ``sigma_i``,
m/s per rad/s, drawn at ``ELLIPSOID_SCALE`` m per m/s).

:class:`Viewer` is the server's Python API: ``set_target(pose)``, ``set_q(q)``, ``state()`` (the joint values,
the target, the tip and the readouts), ``close()``. Poses are (4, 4) in the robot's base frame (the
page's world), metres. Importing ``diffik`` does not import viser.
"""

from __future__ import annotations

import html
import threading
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from .._diffik import Model
from .._errors import DiffikError, InvalidParameterError
from .._rotations import quat_wxyz as _wxyz
from ._meshes import rotation_from_wxyz as _rotation
from ._meshes import shape_mesh as _mesh
from ._meshes import stick_collision, stick_geometries, urdf_visuals

__all__ = ["FOLLOW", "Viewer", "show", "stick_collision", "stick_geometries", "urdf_visuals"]

#: How the robot follows the target: IK to the target's pose from the current joint values, or a
#: controller stepped at the viewer's rate (its rates integrated), as on a robot.
FOLLOW = ("ik", "qp", "clik")
ROBOT_RGB = (238, 128, 40)
NEAR_RGB = (220, 30, 30)
ELLIPSOID_RGB = (60, 120, 230)
ELLIPSOID_SCALE = 0.25
#: Range (m) of the sliders of a floating base's position.
BASE_RANGE = 2.0


def _viser() -> Any:
    try:
        import viser  # type: ignore[import-untyped]
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError('diffik.viewer needs viser: pip install "diffik[viewer]"') from e
    return viser


def check_port(port: Any) -> int:
    """``port`` as a TCP port number (0 to 65535; 0 lets the system choose), or InvalidParameterError: checked
    before a server or a thread starts (viser searches upward from a port it cannot bind, so a port of -1
    would never return)."""
    if isinstance(port, (bool, np.bool_)) or not isinstance(port, (int, np.integer)) or not 0 <= port <= 65535:
        shown = repr(port) if len(repr(port)) <= 40 else repr(port)[:40] + "..."
        raise InvalidParameterError(f"port = {shown}; give a TCP port number from 0 to 65535, e.g. 8080")
    return int(port)


class Viewer:
    """The viewer's server: a viser server on ``host:port`` showing ``robot``.

    ``collision``: a ``dk.collision.CollisionModel`` to draw (its obstacles too), ``"builtin"`` (default:
    the built-in capsules where the robot has them, else :func:`stick_collision`), or None for sticks.
    ``follow``: one of ``FOLLOW``; ``rate`` (Hz) steps a controller. ``q0`` (nq,) the first configuration
    (default: the neutral pose). ``visuals``: meshes to draw instead of the collision shapes, as
    :func:`urdf_visuals` returns them. ``frame``: the frame that follows the target (default: the model's
    tip), needed on a tree with several end frames.

    Whole robots: every branch is drawn; a slider per joint with a value of its own (a mimic joint follows
    its master's), and for a floating base its position (x, y, z; x, y for a planar base) and yaw. The
    target gizmo and the readouts need a model IK and the controllers take (each joint one value, a frame
    to follow); otherwise the page says why (``state()["note"]``) and shows the sliders alone.
    """

    def __init__(
        self,
        robot: Model,
        collision: Any = "builtin",
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        follow: str = "ik",
        q0: ArrayLike | None = None,
        rate: float = 50.0,
        visuals: list[tuple[str, Any, np.ndarray]] | None = None,
        frame: str | None = None,
    ) -> None:
        if not isinstance(robot, Model):
            raise InvalidParameterError(f"robot must be a dk.Model, got {type(robot).__name__}")
        if follow not in FOLLOW:
            raise InvalidParameterError(f"unknown follow mode '{follow}'; choose one of {', '.join(FOLLOW)}")
        if not (np.isfinite(rate) and 1.0 <= rate <= 1000.0):
            raise InvalidParameterError(f"rate = {rate} Hz; give a rate in [1, 1000] Hz")
        check_port(port)
        viser = _viser()
        if frame is not None:
            if frame not in robot.frame_names:
                raise InvalidParameterError(
                    f"frame '{frame}' is not a frame of '{robot.name}'; name one of frame_names"
                )
            robot = robot.with_tip(frame)
        self.robot = robot
        self.note = _follow_note(robot)
        self.rate = float(rate)
        self._lock = threading.RLock()
        self._quiet = False  # set while the sliders are moved by the program, not by the user
        self._follow = follow
        self._controller: Any = None
        q = robot.neutral() if q0 is None else np.asarray(q0, dtype=float)
        if q.shape != (robot.nq,) or not np.all(np.isfinite(q)):
            raise InvalidParameterError(f"q0 must be {robot.nq} finite joint values")
        self._q = self._clip(q)
        self._slots = _slots(robot)
        if isinstance(collision, str):
            if collision != "builtin":
                raise InvalidParameterError(f"collision = {collision!r}; give a CollisionModel, 'builtin' or None")
            from ..sim import default_collision

            collision = default_collision(robot)
        if collision is not None:
            from ..sim._mjcf import check_collision

            check_collision(robot, collision)
        self._geometries = list(collision.geometries) if collision is not None else stick_geometries(robot)
        if collision is None and robot.has_one_value_joints:
            collision = stick_collision(robot)
        self.collision = collision
        self.visuals = visuals
        self._target = robot.fk(self._q) if self.following else np.eye(4)
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self._connections = 0
        self.server.on_client_connect(self._connected)
        self._aim_camera()
        self._build_scene()
        self._build_gui()
        self._refresh()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="diffik-viewer", daemon=True)
        self._thread.start()

    # -- the scene --------------------------------------------------------------------------------

    def _build_scene(self) -> None:
        scene = self.server.scene
        scene.set_up_direction("+z")
        scene.add_grid("/grid", width=2.0, height=2.0, cell_size=0.1)
        self._frames = {}
        if self.visuals:
            frames_used = {frame for frame, _, _ in self.visuals}
        else:
            frames_used = {frame for _, frame, _, _ in self._geometries}
        for frame in self.robot.frame_names:
            if frame in frames_used:
                self._frames[frame] = scene.add_frame(f"/robot/{frame}", show_axes=False)
        if self.visuals:
            for k, (frame, mesh, placement) in enumerate(self.visuals):
                scene.add_mesh_trimesh(
                    f"/robot/{frame}/visual_{k}", mesh, wxyz=_wxyz(placement[:3, :3]), position=placement[:3, 3]
                )
        else:
            for name, frame, shape, placement in self._geometries:
                v, f = _mesh(shape)
                scene.add_mesh_simple(
                    f"/robot/{frame}/{name}",
                    v,
                    f,
                    color=ROBOT_RGB,
                    wxyz=_wxyz(placement[:3, :3]),
                    position=placement[:3, 3],
                )
        for name, shape, pose in self.collision.obstacles if self.collision is not None else []:
            if shape.kind == "half-space":
                continue
            v, f = _mesh(shape)
            scene.add_mesh_simple(
                f"/obstacles/{name}",
                v,
                f,
                color=(90, 90, 200),
                opacity=0.6,
                wxyz=_wxyz(pose[:3, :3]),
                position=pose[:3, 3],
            )
        if not self.following:
            self._gizmo = None
            return
        reach = 0.15
        try:
            reach = max(0.1, 0.2 * self.robot.reach()[1])
        except DiffikError:
            pass
        T = self._target
        self._gizmo = scene.add_transform_controls("/target", scale=reach, wxyz=_wxyz(T[:3, :3]), position=T[:3, 3])

        @self._gizmo.on_update
        def _(_event: Any) -> None:
            self._gizmo_moved()

    def _build_gui(self) -> None:
        gui = self.server.gui
        self._follow_gui = None
        if self.following:
            dropdown = gui.add_dropdown("follow", FOLLOW, initial_value=self._follow)
            self._follow_gui = dropdown

            @dropdown.on_update
            def _(_event: Any) -> None:
                self.set_follow(dropdown.value)

        self._readout = gui.add_html("")
        self._sliders: list[Any] = []
        with gui.add_folder("joints"):
            for label, _, _, lo, hi in self._slots:
                value = float(np.clip(self._slot_value(len(self._sliders)), lo, hi))
                s = gui.add_slider(label, min=float(lo), max=float(hi), step=1e-3, initial_value=value)
                s.on_update(self._slider_moved)
                self._sliders.append(s)

    def _aim_camera(self) -> None:
        """The first view: from the front right, above, at a distance that shows the whole reach."""
        try:
            centre, radius = self.robot.reach()
        except DiffikError:  # a tree, a floating base: the box of its frames
            points = self.robot.fk_all(self._q)[:, :3, 3]
            lo, hi = points.min(axis=0), points.max(axis=0)
            centre, radius = 0.5 * (lo + hi), max(0.5 * float(np.linalg.norm(hi - lo)), 0.3)
        look = np.asarray(centre, dtype=float) * [1.0, 1.0, 0.6]
        cam = self.server.initial_camera
        cam.look_at = tuple(look)
        cam.position = tuple(look + 1.5 * max(radius, 0.3) * np.array([0.9, 0.75, 0.55]))
        cam.up = (0.0, 0.0, 1.0)

    # -- events -----------------------------------------------------------------------------------

    def _connected(self, _client: Any) -> None:
        with self._lock:
            self._connections += 1

    def _gizmo_moved(self) -> None:
        if self._gizmo is None:
            return
        T = np.eye(4)
        T[:3, :3] = _rotation(np.asarray(self._gizmo.wxyz, dtype=float))
        T[:3, 3] = self._gizmo.position
        self._set_target(T, move_gizmo=False)

    def _slider_moved(self, _event: Any) -> None:
        if self._quiet:
            return
        with self._lock:
            q = self._q.copy()
            for k, s in enumerate(self._sliders):
                _, kind, i, _, _ = self._slots[k]
                if kind == "yaw":  # the base's yaw: a rotation about the world's z (roll and pitch kept)
                    R = _yaw(float(s.value) - _yaw_of(q[i : i + 4])) @ _quat_matrix(q[i : i + 4])
                    q[i : i + 4] = _wxyz(R)[[1, 2, 3, 0]]
                else:
                    q[i] = float(s.value)
            self._q = self._clip(q)
            if self.following:
                self._target = self.robot.fk(self._q)
                self._place_gizmo()
            self._refresh(sliders=False)

    # -- the API ----------------------------------------------------------------------------------

    @property
    def url(self) -> str:
        """Where the page is served."""
        return f"http://{self.server.get_host()}:{self.server.get_port()}"

    @property
    def sliders(self) -> list[Any]:
        """The joint sliders' GUI handles (viser), in q's order (a floating base's x, y, (z,) yaw first);
        setting one's ``value`` moves that joint."""
        return list(self._sliders)

    @property
    def following(self) -> bool:
        """True when the robot can follow a target (IK and the controllers take the model); else ``note``
        says why not."""
        return self.note is None

    def frame_poses(self) -> dict[str, np.ndarray]:
        """The pose (4, 4) on the page of each frame drawn (its scene node's position and rotation)."""
        with self._lock:
            out = {}
            for frame, handle in self._frames.items():
                T = np.eye(4)
                T[:3, :3] = _rotation(np.asarray(handle.wxyz, dtype=float))
                T[:3, 3] = handle.position
                out[frame] = T
            return out

    @property
    def q(self) -> np.ndarray:
        """The joint values shown (n,)."""
        with self._lock:
            return self._q.copy()

    @property
    def target(self) -> np.ndarray:
        """The target's pose (4, 4)."""
        with self._lock:
            return self._target.copy()

    def set_follow(self, follow: str) -> None:
        """Follows the target through ``"ik"``, ``"qp"`` or ``"clik"`` (see ``FOLLOW``)."""
        if follow not in FOLLOW:
            raise InvalidParameterError(f"unknown follow mode '{follow}'; choose one of {', '.join(FOLLOW)}")
        with self._lock:
            self._follow = follow
            self._controller = None

    def set_target(self, pose: ArrayLike) -> None:
        """Moves the target (and its gizmo on the page) to ``pose`` (4, 4); with ``"ik"`` the robot is
        there when this returns, with a controller it moves there at the viewer's rate."""
        if not self.following:
            raise InvalidParameterError(f"this model cannot follow a target: {self.note}")
        T = np.asarray(pose, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise InvalidParameterError("the target must be a finite (4, 4) pose")
        self._set_target(T, move_gizmo=True)

    def set_q(self, q: ArrayLike) -> None:
        """Shows the joint values ``q`` (nq,) (clipped to the limits, quaternions made unit); the target
        moves to the tip."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.robot.nq,) or not np.all(np.isfinite(q)):
            raise InvalidParameterError(f"q must be {self.robot.nq} finite joint values")
        with self._lock:
            self._q = self._clip(q)
            if self.following:
                self._target = self.robot.fk(self._q)
                self._place_gizmo()
            self._refresh()

    def state(self) -> dict[str, Any]:
        """The server's state: ``q`` (n,), ``target`` and ``tip`` (4, 4), ``position_error`` (m),
        ``sigma_min``, ``manipulability``, ``condition_number`` (of the tip's full Jacobian),
        ``near_singular``, ``explain`` (text), ``readout`` (the panel's HTML), ``follow``, ``clients``
        (browsers connected now) and ``connections`` (browsers that ever connected); ``note`` why the model
        cannot follow a target (None when it can; then the readouts are NaN and ``tip`` is None)."""
        with self._lock:
            return {
                **self._readings,
                "q": self._q.copy(),
                "target": self._target.copy(),
                "follow": self._follow,
                "note": self.note,
                "readout": self._readout.content,
                "clients": len(self.server.get_clients()),
                "connections": self._connections,
            }

    def close(self) -> None:
        """Stops the server."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.server.stop()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # -- internals --------------------------------------------------------------------------------

    def _set_target(self, T: np.ndarray, move_gizmo: bool) -> None:
        from ..ik import ik

        with self._lock:
            self._target = T
            if move_gizmo:
                self._place_gizmo()
            if self._follow == "ik":
                res = ik(self.robot, T, self._q)  # from where the arm is: it moves on continuously
                self._q = res.q
                self._refresh()

    def _clip(self, q: np.ndarray) -> np.ndarray:
        if not self.robot.has_one_value_joints:
            q = self.robot.normalize(q)
        return np.clip(q, self.robot.lower, self.robot.upper)

    def _slot_value(self, k: int) -> float:
        _, kind, i, _, _ = self._slots[k]
        return _yaw_of(self._q[i : i + 4]) if kind == "yaw" else float(self._q[i])

    def _place_gizmo(self) -> None:
        if self._gizmo is None:
            return
        self._gizmo.wxyz = _wxyz(self._target[:3, :3])
        self._gizmo.position = self._target[:3, 3]

    def _loop(self) -> None:
        """Steps the controller while one is chosen."""
        from .. import control

        dt = 1.0 / self.rate
        while not self._stop.wait(dt):
            with self._lock:
                if self._follow == "ik" or not self.following:
                    continue
                if self._controller is None:
                    self._controller = control.QP(self.robot) if self._follow == "qp" else control.CLIK(self.robot)
                try:
                    q_dot = self._controller.step(self._q, self._target, dt=dt)
                except DiffikError as e:  # the controller refused this state: back to IK, and say why
                    self._follow = "ik"
                    shown = self._follow_gui.value if self._follow_gui is not None else "the controller"
                    self._readings["explain"] = f"{shown} stopped: {e}"
                    continue
                if np.abs(q_dot).max() < 1e-6:
                    continue
                self._q = np.clip(self._q + dt * q_dot, self.robot.lower, self.robot.upper)
                self._refresh()

    def _refresh(self, sliders: bool = True) -> None:
        """Draws the robot at the current q, and updates the readouts, the ellipsoid and the sliders."""
        from ..analysis import analyze

        q = self._q
        poses = dict(zip(self.robot.frame_names, self.robot.fk_all(q), strict=True))
        with self.server.atomic():
            for frame, handle in self._frames.items():
                T = poses[frame]
                handle.wxyz = _wxyz(T[:3, :3])
                handle.position = T[:3, 3]
        if not self.following:
            nan = float("nan")
            self._readings = {
                "tip": None,
                "position_error": nan,
                "sigma_min": nan,
                "manipulability": nan,
                "condition_number": nan,
                "near_singular": False,
                "explain": self.note,
            }
            self._readout.content = _note_html(self.note or "")
            self._set_sliders(sliders)
            return
        tip = poses[self.robot.tip]
        rep = analyze(self.robot, q)
        sv = rep.singular_values
        pos = analyze(self.robot, q, task="position")
        near = bool(rep.near_singular or pos.near_singular)
        self._readings = {
            "tip": tip,
            "position_error": float(np.linalg.norm(tip[:3, 3] - self._target[:3, 3])),
            "sigma_min": float(sv[-1]),
            "manipulability": float(rep.manipulability),
            "condition_number": float(rep.condition_number),
            "near_singular": near,
            "explain": rep.explain(),
        }
        self._readout.content = _readout_html(self._readings)
        axes, lengths = pos.velocity_ellipsoid
        self._draw_ellipsoid(tip[:3, 3], axes, lengths, near)
        self._set_sliders(sliders)

    def _set_sliders(self, sliders: bool) -> None:
        if not sliders:
            return
        self._quiet = True
        try:
            for k, s in enumerate(self._sliders):
                s.value = float(np.clip(self._slot_value(k), s.min, s.max))
        finally:
            self._quiet = False

    def _draw_ellipsoid(self, centre: np.ndarray, axes: np.ndarray, lengths: np.ndarray, near: bool) -> None:
        import trimesh

        sphere = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
        full = np.zeros(3)
        full[: len(lengths)] = lengths
        basis = np.zeros((3, 3))
        basis[:, : axes.shape[1]] = axes
        A = basis * np.maximum(ELLIPSOID_SCALE * full, 2e-3)
        v = np.asarray(sphere.vertices) @ A.T
        self.server.scene.add_mesh_simple(
            "/velocity_ellipsoid",
            v.astype(np.float32),
            np.asarray(sphere.faces, dtype=np.uint32),
            color=NEAR_RGB if near else ELLIPSOID_RGB,
            opacity=0.35,
            position=centre,
            cast_shadow=False,
        )


def _follow_note(robot: Model) -> str | None:
    """Why ``robot`` cannot follow a target (None when it can): IK and the controllers take models whose
    joints each have one value, and a frame to place."""
    if not robot.has_one_value_joints:
        kinds = sorted({k for k in robot.joint_kinds if k not in ("revolute", "continuous", "prismatic", "helical")})
        what = f"a {' and a '.join(kinds)} joint" if kinds else "mimic joints"
        return (
            f"following a target needs a model whose joints each have one value, and this one has {what}; the "
            "sliders move it. To follow a target, load it with a fixed base (and mimic=False) and name a frame "
            "(frame=..., diffik view --tip LINK)"
        )
    try:
        robot.fk(robot.neutral())
    except DiffikError:
        return (
            "this tree has several end frames: following a target needs a frame, so name it (frame=..., "
            "diffik view --tip LINK); the sliders move every joint"
        )
    return None


def _slots(robot: Model) -> list[tuple[str, str, int, float, float]]:
    """The sliders: (label, "value" or "yaw", index into q, min, max), in q's order; none for a mimic joint
    (its master's moves it) or a spherical joint."""
    out: list[tuple[str, str, int, float, float]] = []
    seen: set[int] = set()
    for name, kind in zip(robot.joint_names, robot.joint_kinds, strict=True):
        i = robot.idx_q(name)
        if i in seen:
            continue
        seen.add(i)
        if kind == "free-flyer":
            out += [(f"{name} {a} (m)", "value", i + k, -BASE_RANGE, BASE_RANGE) for k, a in enumerate("xyz")]
            out.append((f"{name} yaw (rad)", "yaw", i + 3, -np.pi, np.pi))
        elif kind == "planar":
            out += [(f"{name} {a} (m)", "value", i + k, -BASE_RANGE, BASE_RANGE) for k, a in enumerate("xy")]
            out.append((f"{name} yaw (rad)", "value", i + 2, -np.pi, np.pi))
        elif kind != "spherical":
            lo, hi = robot.lower[i], robot.upper[i]
            wide = 1.0 if kind == "prismatic" else np.pi
            out.append((name, "value", i, lo if np.isfinite(lo) else -wide, hi if np.isfinite(hi) else wide))
    return out


def _quat_matrix(xyzw: np.ndarray) -> np.ndarray:
    x, y, z, w = xyzw
    return _rotation(np.array([w, x, y, z]))


def _yaw_of(xyzw: np.ndarray) -> float:
    """The yaw (rad) of a quaternion (x, y, z, w): the heading of its x axis in the world's x-y plane."""
    R = _quat_matrix(np.asarray(xyzw, dtype=float))
    return float(np.arctan2(R[1, 0], R[0, 0]))


def _yaw(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _note_html(note: str) -> str:
    return (
        '<div style="font-family: sans-serif; font-size: 0.8em; padding: 0 0.5em; color: #8a5a00">'
        f"{html.escape(note)}</div>"
    )


def _readout_html(r: dict[str, Any]) -> str:
    colour = "#d21e1e" if r["near_singular"] else "#1a7f37"
    word = "near a singularity" if r["near_singular"] else "regular"
    explain = html.escape(r["explain"]).replace("\n", "<br>")
    return (
        f'<div style="font-family: monospace; font-size: 0.8em; padding: 0 0.5em">'
        f'<b style="color: {colour}">{word}</b><br>'
        f'sigma_min: <span style="color: {colour}">{r["sigma_min"]:.4f}</span><br>'
        f"manipulability: {r['manipulability']:.4g}<br>"
        f"condition number: {r['condition_number']:.4g}<br>"
        f"tip to target: {1e3 * r['position_error']:.1f} mm<br>"
        f'<div style="font-family: sans-serif; margin-top: 0.4em">{explain}</div></div>'
    )


def show(
    robot: Model | str,
    collision: Any = "builtin",
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    follow: str = "ik",
    frame: str | None = None,
    floating_base: Literal["free", "planar"] | None = None,
) -> Viewer:
    """Serves the viewer of ``robot`` on http://HOST:PORT and returns it (the server runs in the background
    until ``close()`` or the end of the program). ``robot`` may be a built-in's name or a URDF file's path,
    drawn as ``diffik view`` draws it (the whole tree; ``floating_base`` as in ``Model.from_urdf``)."""
    if isinstance(robot, str):
        from ._command import load

        robot, collision, visuals, _ = load(robot, floating_base=floating_base)
        return Viewer(robot, collision, host=host, port=port, follow=follow, visuals=visuals, frame=frame)
    return Viewer(robot, collision, host=host, port=port, follow=follow, frame=frame)
