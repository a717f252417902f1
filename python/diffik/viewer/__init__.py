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

import threading
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from .._diffik import Model
from .._errors import DiffikError, InvalidParameterError
from .._rotations import quat_wxyz as _wxyz
from . import _panel, _tasks
from ._meshes import ellipsoid_mesh as _ellipsoid
from ._meshes import rotation_from_wxyz as _rotation
from ._meshes import shape_mesh as _mesh
from ._meshes import stick_collision, stick_geometries, urdf_visuals
from ._panel import BASE_RANGE as BASE_RANGE  # the sliders' range (m) of a floating base's position
from ._panel import check_port

__all__ = ["FOLLOW", "Viewer", "show", "stick_collision", "stick_geometries", "urdf_visuals"]

#: How the robot follows the target: IK to the target's pose from the current joint values, or a
#: controller stepped at the viewer's rate (its rates integrated), as on a robot.
FOLLOW = ("ik", "qp", "clik")
ROBOT_RGB = (238, 128, 40)
NEAR_RGB = (220, 30, 30)
ELLIPSOID_RGB = (60, 120, 230)
ELLIPSOID_SCALE = 0.25


def _viser() -> Any:
    try:
        import viser  # type: ignore[import-untyped]
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError('diffik.viewer needs viser: pip install "diffik[viewer]"') from e
    return viser


class Viewer:
    """The viewer's server: a viser server on ``host:port`` showing ``robot``.

    ``collision``: a ``dk.collision.CollisionModel`` to draw (its obstacles too), ``"builtin"`` (default:
    the built-in capsules where the robot has them, else :func:`stick_collision`), or None for sticks.
    ``follow``: one of ``FOLLOW``; ``rate`` (Hz) steps a controller. ``q0`` (nq,) the first configuration
    (default: the neutral pose). ``visuals``: meshes to draw instead of the collision shapes, as
    :func:`urdf_visuals` returns them. ``frame``: the frame that follows the target (default: the model's
    tip), needed on a tree with several end frames.

    ``frames``: several frames that follow targets at once, a gizmo each, solved together by
    ``dk.IkSolver(robot, frames=frames, fixed=fixed, masks=masks)`` from the current configuration (``follow``
    ``"ik"``) or stepped there by the QP controller (``"qp"``), on any model (a floating base, a tree); the
    ``fixed`` frames are held where they are. The page then draws the centre of mass (when the model has
    inertials), its ground projection and the fixed frames' support polygon, with a readout line per frame.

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
        frames: Sequence[str] | None = None,
        fixed: Sequence[str] | None = None,
        masks: str | dict[str, Any] | None = None,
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
        if frames is not None and frame is not None:
            raise InvalidParameterError("give frame= (one frame) or frames=[...] (several), not both")
        if frames is None and (fixed is not None or masks is not None):
            raise InvalidParameterError("fixed= and masks= go with frames=[...]: name the frames that follow targets")
        self._tasks = _tasks.TaskFrames(robot, frames, fixed, masks) if frames is not None else None
        if self._tasks is not None and follow == "clik":
            raise InvalidParameterError("several frames follow by 'ik' or 'qp'; CLIK takes one frame (frame=...)")
        self.robot = robot
        self.note = None if self._tasks is not None else _panel.follow_note(robot)
        self.rate = float(rate)
        self._lock = threading.RLock()
        self._quiet = False  # set while the sliders are moved by the program, not by the user
        self._follow = follow
        self._controller: Any = None
        q = robot.neutral() if q0 is None else np.asarray(q0, dtype=float)
        if q.shape != (robot.nq,) or not np.all(np.isfinite(q)):
            raise InvalidParameterError(f"q0 must be {robot.nq} finite joint values")
        self._q = self._clip(q)
        self._slots = _panel.slots(robot)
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
        self._targets = self._tasks.poses(self._q) if self._tasks is not None else {}
        self._status: str | None = None
        if self._tasks is not None:
            self._target = self._targets[self._tasks.frames[0]]
        else:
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
        self._gizmos: dict[str, Any] = {}
        if not self.following:
            self._gizmo = None
            return
        reach = 0.15
        try:
            reach = max(0.1, 0.2 * self.robot.reach()[1])
        except DiffikError:
            pass
        if self._tasks is not None:
            self._gizmo = None
            for name in self._tasks.frames:
                T = self._targets[name]
                rot = self._tasks.position_only(name)
                g = scene.add_transform_controls(
                    f"/targets/{name}", scale=reach, disable_rotations=rot, wxyz=_wxyz(T[:3, :3]), position=T[:3, 3]
                )
                g.on_update(lambda _event, name=name: self._gizmo_moved(name))
                self._gizmos[name] = g
            return
        T = self._target
        self._gizmo = scene.add_transform_controls("/target", scale=reach, wxyz=_wxyz(T[:3, :3]), position=T[:3, 3])

        @self._gizmo.on_update
        def _(_event: Any) -> None:
            self._gizmo_moved()

    def _build_gui(self) -> None:
        gui = self.server.gui
        self._follow_gui = None
        if self.following:
            modes = FOLLOW if self._tasks is None else ("ik", "qp")
            dropdown = gui.add_dropdown("follow", modes, initial_value=self._follow)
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
        look, position = _panel.camera(self.robot, self._q)
        cam = self.server.initial_camera
        cam.look_at, cam.position, cam.up = tuple(look), tuple(position), (0.0, 0.0, 1.0)

    # -- events -----------------------------------------------------------------------------------

    def _connected(self, _client: Any) -> None:
        with self._lock:
            self._connections += 1

    def _gizmo_moved(self, frame: str | None = None) -> None:
        gizmo = self._gizmo if frame is None else self._gizmos[frame]
        if gizmo is None:
            return
        T = np.eye(4)
        T[:3, :3] = _rotation(np.asarray(gizmo.wxyz, dtype=float))
        T[:3, 3] = gizmo.position
        if frame is None:
            self._set_target(T, move_gizmo=False)
        else:
            self._set_targets({frame: T}, move_gizmo=False)

    def _slider_moved(self, _event: Any) -> None:
        if self._quiet:
            return
        with self._lock:
            q = self._q.copy()
            for k, s in enumerate(self._sliders):
                _, kind, i, _, _ = self._slots[k]
                if kind == "yaw":  # the base's yaw: a rotation about the world's z (roll and pitch kept)
                    R = _panel.yaw(float(s.value) - _panel.yaw_of(q[i : i + 4])) @ _panel.quat_matrix(q[i : i + 4])
                    q[i : i + 4] = _wxyz(R)[[1, 2, 3, 0]]
                else:
                    q[i] = float(s.value)
            self._q = self._clip(q)
            self._targets_to_frames()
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

    def set_target(self, pose: ArrayLike, frame: str | None = None) -> None:
        """Moves the target (and its gizmo on the page) to ``pose`` (4, 4); with ``"ik"`` the robot is
        there when this returns, with a controller it moves there at the viewer's rate. With several task
        frames, ``frame`` names the one (default: the first); the others keep their targets."""
        if not self.following:
            raise InvalidParameterError(f"this model cannot follow a target: {self.note}")
        if self._tasks is not None:
            self.set_targets({self._tasks.frames[0] if frame is None else frame: pose})
            return
        if frame is not None and frame != self.robot.tip:
            raise InvalidParameterError(f"this viewer follows '{self.robot.tip}' only; frames=[...] takes several")
        self._set_target(_panel.pose(pose), move_gizmo=True)

    def set_targets(self, targets: dict[str, ArrayLike]) -> None:
        """Moves the targets of some task frames ({frame: (4, 4)}, the others kept) and solves them all at
        once (``frames=[...]`` viewers)."""
        if self._tasks is None:
            raise InvalidParameterError("set_targets takes a viewer of several frames: Viewer(robot, frames=[...])")
        for f in targets:
            if f not in self._tasks.frames:
                raise InvalidParameterError(f"'{f}' is not a task frame; name one of {self._tasks.frames}")
        self._set_targets({f: _panel.pose(T) for f, T in targets.items()}, move_gizmo=True)

    @property
    def targets(self) -> dict[str, np.ndarray]:
        """The task frames' targets {frame: (4, 4)} (empty for a viewer of one frame)."""
        with self._lock:
            return {f: T.copy() for f, T in self._targets.items()}

    @property
    def markers(self) -> dict[str, Any]:
        """The scene handles (viser) of the centre of mass ``com``, ``com_ground``, ``com_line`` and the
        ``support_polygon`` (line segments, ``points`` (K, 2, 3)) of a viewer of several frames."""
        return dict(getattr(self, "_markers", {}))

    @property
    def gizmos(self) -> dict[str, Any]:
        """The target gizmos' scene handles (viser) by frame (the one frame's under its name)."""
        if self._gizmo is not None:
            return {self.robot.tip: self._gizmo}
        return dict(self._gizmos)

    def set_q(self, q: ArrayLike) -> None:
        """Shows the joint values ``q`` (nq,) (clipped to the limits, quaternions made unit); the target
        moves to the tip."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.robot.nq,) or not np.all(np.isfinite(q)):
            raise InvalidParameterError(f"q must be {self.robot.nq} finite joint values")
        with self._lock:
            self._q = self._clip(q)
            self._targets_to_frames()
            self._refresh()

    def state(self) -> dict[str, Any]:
        """The server's state: ``q`` (n,), ``target`` and ``tip`` (4, 4), ``position_error`` (m),
        ``sigma_min``, ``manipulability``, ``condition_number`` (of the tip's full Jacobian),
        ``near_singular``, ``explain`` (text), ``readout`` (the panel's HTML), ``follow``, ``clients``
        (browsers connected now) and ``connections`` (browsers that ever connected); ``note`` why the model
        cannot follow a target (None when it can; then the readouts are NaN and ``tip`` is None).

        With several task frames also ``targets`` {frame: (4, 4)}, ``frames`` {frame: {position_error (m),
        manipulability, near_singular, explain}}, ``com`` (3,) and ``com_ground`` (3,) (None without
        inertials), ``support_polygon`` (K, 3), ``com_margin`` (m, the CoM's ground projection inside the polygon: > 0;
        None without inertials or a polygon), ``status`` (the last IK solve's); ``position_error`` is then
        the largest frame's, ``tip`` and ``target`` the first frame's."""
        with self._lock:
            return {
                **self._readings,
                "targets": self.targets,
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

    def _set_targets(self, updates: dict[str, np.ndarray], move_gizmo: bool) -> None:
        assert self._tasks is not None
        with self._lock:
            self._targets.update(updates)
            self._target = self._targets[self._tasks.frames[0]]
            if move_gizmo:
                self._place_gizmo()
            if self._follow == "ik":
                res = self._tasks.solve(self._targets, self._q)  # from where the robot is, the fixed frames held
                self._q, self._status = res.q, res.status
                self._refresh()
            elif self._controller is not None:
                for f, T in updates.items():
                    self._controller.set_task_target(f, T)

    def _targets_to_frames(self) -> None:
        """The targets (and gizmos) to the followed frames' poses at the current q."""
        if self._tasks is not None:
            self._targets = self._tasks.poses(self._q)
            self._target = self._targets[self._tasks.frames[0]]
        elif self.following:
            self._target = self.robot.fk(self._q)
        self._place_gizmo()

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
        return _panel.yaw_of(self._q[i : i + 4]) if kind == "yaw" else float(self._q[i])

    def _place_gizmo(self) -> None:
        for f, g in self._gizmos.items():
            g.wxyz = _wxyz(self._targets[f][:3, :3])
            g.position = self._targets[f][:3, 3]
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
                if self._controller is None and self._tasks is not None:
                    self._controller = self._tasks.controller(self._targets, self._q)
                elif self._controller is None:
                    self._controller = control.QP(self.robot) if self._follow == "qp" else control.CLIK(self.robot)
                try:
                    if self._tasks is not None:  # the tasks carry their targets
                        v = self._controller.step(self._q, dt=dt)
                        if np.abs(v).max() >= 1e-6:
                            self._q = self._clip(self.robot.integrate(self._q, dt * v))
                            self._refresh()
                        continue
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
        if self._tasks is not None:
            self._refresh_tasks(q, sliders)
            return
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
            self._readout.content = _panel.note_html(self.note or "")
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
        self._readout.content = _panel.readout_html(self._readings)
        axes, lengths = pos.velocity_ellipsoid
        self._draw_ellipsoid(tip[:3, 3], axes, lengths, near)
        self._set_sliders(sliders)

    def _refresh_tasks(self, q: np.ndarray, sliders: bool) -> None:
        """The readouts of several task frames, the centre of mass and the support polygon."""
        assert self._tasks is not None
        self._readings = r = self._tasks.state(q, self._targets, self._status)
        with self.server.atomic():
            self._markers = _tasks.draw(self.server.scene, r["com"], r["com_ground"], r["support_polygon"])
        self._readout.content = _tasks.readout_html(r)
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
        v, f = _ellipsoid(axes, lengths, ELLIPSOID_SCALE)
        self.server.scene.add_mesh_simple(
            "/velocity_ellipsoid",
            v,
            f,
            color=NEAR_RGB if near else ELLIPSOID_RGB,
            opacity=0.35,
            position=centre,
            cast_shadow=False,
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
