"""Type stubs of the compiled extension. Shapes: n = nq = nv joints, N = batch size.

Poses are (4, 4) homogeneous matrices of a frame in the base frame (m). Jacobians are (6, n), rows
[v; w] (m/s and rad/s per unit joint rate): "world" = tip-origin velocity in base axes (the lecture's
J), "body" = the same twist in tip axes, "space" = the twist at the base origin in base axes.
"""

from collections.abc import Callable, Iterable, Mapping, Sequence
from os import PathLike
from typing import Any, Literal, NoReturn, TypeAlias, TypedDict, final, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray
from typing_extensions import Self, Unpack, disjoint_base

__version__: str
# Every name the extension registers (PyO3 fills the runtime __all__ with them).
__all__ = [
    "__version__",
    "Model",
    "ModelBuilder",
    "from_dh",
    "from_screws",
    "robot",
    "robot_names",
    "IkOptions",
    "IkResult",
    "IkBatchResult",
    "IkSolver",
    "MultiIkResult",
    "ik",
    "ik_all",
    "_linalg_pinv",
    "_linalg_singular_values",
    "_linalg_dls",
    "_linalg_dls_adaptive",
    "_linalg_right_inverse",
    "_linalg_left_inverse",
    "_linalg_inverse",
    "_linalg_weighted_pinv",
    "_linalg_nullspace_projector",
    "_linalg_sdls",
    "_linalg_solve_with_nullspace",
    "_linalg_solve_pinv",
    "_linalg_solve_dls",
    "_linalg_solve_dls_adaptive",
    "Report",
    "_analysis_analyze",
    "_analysis_find_singularities",
    "_analysis_felt_singularity",
    "_statics_joint_torques",
    "_statics_tip_wrench",
    "_statics_wrench_to_frame",
    "_statics_twist_to_frame",
    "_statics_ellipsoid",
    "_spatial_map",
    "_spatial_rodrigues",
    "_spatial_axis_angle",
    "Trajectory",
    "Shape",
    "Sphere",
    "Capsule",
    "Box",
    "HalfSpace",
    "ConvexHull",
    "Distances",
    "CollisionModel",
    "orientation_error",
    "Controller",
    "ControlResult",
    "NullspaceTask",
    "TrackResult",
    "_track",
    "FrameTask",
    "ComTask",
    "RelativeFrameTask",
    "FixedFrame",
    "SupportPolygonLimit",
    "PostureTask",
    "DampingTask",
    "ManipulabilityTask",
    "PositionLimit",
    "VelocityLimit",
    "AccelerationLimit",
    "CollisionLimit",
]

_F64: TypeAlias = NDArray[np.float64]

@final
class Model:
    """A robot: an immutable kinematic tree of joints (a serial chain being one without branches) with named
    frames. Safe to share between threads."""

    @staticmethod
    def from_urdf(
        path: str,
        base: str | None = None,
        tip: str | None = None,
        *,
        floating_base: Literal["free", "planar"] | None = None,
        mimic: bool = True,
    ) -> Model:
        """The whole tree below base (default: the root) of a URDF file, or the chain base -> tip when a tip is
        given; joints in Pinocchio's order."""
    @staticmethod
    def from_urdf_string(
        text: str,
        base: str | None = None,
        tip: str | None = None,
        *,
        floating_base: Literal["free", "planar"] | None = None,
        mimic: bool = True,
    ) -> Model: ...
    def joint_id(self, name: str) -> int: ...
    def idx_q(self, name: str) -> int:
        """Where joint `name`'s values start in q (Pinocchio's idx_q)."""
    def idx_v(self, name: str) -> int:
        """Where joint `name`'s velocities start in v and in a Jacobian's columns."""
    @property
    def has_one_value_joints(self) -> bool: ...
    def integrate(self, q: ArrayLike, v: ArrayLike) -> _F64:
        """(nq,): q moved by the velocity v (nv,) for one unit of time (pass v * dt)."""
    def difference(self, q0: ArrayLike, q1: ArrayLike) -> _F64:
        """(nv,): the v with integrate(q0, v) == q1."""
    def interpolate(self, q0: ArrayLike, q1: ArrayLike, t: float) -> _F64: ...
    def normalize(self, q: ArrayLike) -> _F64:
        """(nq,): q with every quaternion of unit length."""
    @staticmethod
    def from_dh(
        table: ArrayLike,
        convention: str = "standard",
        kinds: Sequence[str] | None = None,
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
        tool: ArrayLike | None = None,
        name: str = "dh",
    ) -> Model: ...
    @staticmethod
    def from_screws(home: ArrayLike, screws: ArrayLike, body: bool = False, name: str = "screws") -> Model: ...
    @staticmethod
    def from_mjcf(path: str | PathLike[str], *, frame_sites: bool = True, tip: str | None = None) -> Model:
        """The kinematic tree of an MJCF file compiled by MuJoCo (diffik/_mjcf_model.py; needs mujoco)."""
    @staticmethod
    def from_mjcf_string(xml: str, *, frame_sites: bool = True, tip: str | None = None) -> Model: ...
    @property
    def name(self) -> str: ...
    @property
    def nq(self) -> int: ...
    @property
    def nv(self) -> int: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def velocity_names(self) -> list[str]: ...
    @property
    def parents(self) -> list[int | None]:
        """Per joint, the joint it hangs from (None: the base); parents come first."""
    @property
    def is_chain(self) -> bool: ...
    def support(self, frame: str | None = None) -> list[int]:
        """Indices of the joints that move `frame`, ascending."""
    @property
    def mass(self) -> float:
        """kg; 0 when the links have no <inertial>."""
    def com(self, q: ArrayLike) -> _F64:
        """(3,) centre of mass, m, world frame."""
    @overload
    def com_jacobian(self, q: ArrayLike, with_com: Literal[False] = False) -> _F64:
        """(3, nv): c_dot = J v; with_com=True: (com (3,), J (3, nv)) from the same pass."""
    @overload
    def com_jacobian(self, q: ArrayLike, with_com: Literal[True]) -> tuple[_F64, _F64]: ...
    @overload
    def com_jacobian(self, q: ArrayLike, with_com: bool) -> _F64 | tuple[_F64, _F64]: ...
    def relative_jacobian(self, q: ArrayLike, frame: str, relative_to: str) -> tuple[_F64, _F64]:
        """(pose (4, 4), J (6, nv)) of `frame` in `relative_to`, rows [p_dot; w] in relative_to's axes."""
    def jacobians(self, q: ArrayLike, frames: Sequence[str], reference: str = "world") -> _F64:
        """(len(frames), 6, nv) from one forward pass."""
    def reduced(self, lock: dict[str, float | ArrayLike]) -> Model:
        """This model with the joints of `lock` fixed at the given values."""
    def chain_joints(self, base: str, tip: str) -> list[int]: ...
    def chain(self, base: str, tip: str) -> Model:
        """The chain from frame `base` to frame `tip` as a model of its own."""
    @property
    def joint_kinds(self) -> list[str]:
        """ "revolute", "continuous", "prismatic" or "helical" per joint."""
    @property
    def frame_names(self) -> list[str]:
        """The base first, then link and tool frames."""
    @property
    def joint_placements(self) -> _F64:
        """(nq, 4, 4): each joint's internal frame (z along its axis) in the previous joint's (the base's for
        the first); joint i's pose is placement_0 M(q_0) ... placement_i M(q_i)."""
    @property
    def frame_parents(self) -> list[int | None]:
        """The last joint moving each frame (frame_names order); None for frames fixed to the base."""
    @property
    def frame_placements(self) -> _F64:
        """(frames, 4, 4): each frame in its parent joint's internal frame (the base frame when it has none)."""
    @property
    def tip(self) -> str: ...
    @property
    def base(self) -> str: ...
    @property
    def lower(self) -> _F64:
        """(nq,) lower limits, rad or m; -inf for continuous joints, angles that wrap and quaternions."""
    @property
    def upper(self) -> _F64:
        """(n,) upper limits, rad or m; +inf for continuous joints."""
    @property
    def velocity_limit(self) -> _F64:
        """(nv,) rad/s or m/s; +inf where none is given."""
    @property
    def effort_limit(self) -> _F64:
        """(n,) N·m or N; +inf where none is given."""
    def neutral(self) -> _F64:
        """(n,): 0 where the limits contain it, else the middle of the limits."""
    def reach(self, frame: str | None = None) -> tuple[_F64, float]:
        """(centre (3,), radius), m: a sphere about the first joint's origin holding every position of
        `frame` (default: the tip); a target farther than the radius from the centre is out of reach.
        Links add their fixed lengths, prismatic joints their largest travel (InvalidParameterError
        when unlimited)."""
    def wrist_reach(self, frame: str | None = None) -> tuple[_F64, _F64, float]:
        """(offset (3,), centre (3,), radius), m: for a pose (R, p) of `frame`, the origin of the last joint
        moving it is p + R @ offset, and stays within radius of centre; farther, the pose is out of reach."""
    def elbow_reach(self, frame: str | None = None) -> tuple[_F64, float, float, float] | None:
        """(axis (3,), along, rho, radius) or None: for a pose (R, p) of `frame` the joint before the last has its
        origin on the circle of centre p + R @ offset + along R @ axis, axis R @ axis, radius rho, and within
        radius of the centre of wrist_reach; None when the last joint slides or is the first."""
    def random_configurations(self, n: int, seed: int = ...) -> _F64:
        """(n, nq) uniform within the limits; unlimited angles in [-pi, pi], unlimited prismatic in [-1, 1] m."""
    def within_limits(self, q: ArrayLike) -> bool | NDArray[np.bool_]:
        """q (n,) -> bool; q (N, n) -> (N,) bools. True where every value is within its limits."""
    def fk(self, q: ArrayLike, frame: str | None = None) -> _F64:
        """Pose of `frame` (default: tip) in the base frame: q (n,) -> (4, 4); q (N, n) -> (N, 4, 4)."""
    def fk_all(self, q: ArrayLike) -> _F64:
        """(n_frames, 4, 4): every frame's pose in `frame_names` order; dict(zip(model.frame_names, poses))
        for a dict."""
    def jacobian(self, q: ArrayLike, frame: str | None = None, reference: str = "world") -> _F64:
        """Geometric Jacobian: q (n,) -> (6, n); q (N, n) -> (N, 6, n). reference: world | body | space."""
    def fk_jacobian(self, q: ArrayLike, frame: str | None = None, reference: str = "world") -> tuple[_F64, _F64]:
        """(pose, Jacobian) in one pass: ((4, 4), (6, n)) or ((N, 4, 4), (N, 6, n))."""
    def position_jacobian(self, q: ArrayLike, frame: str | None = None) -> _F64:
        """(3, n): the linear rows of the world Jacobian."""
    def analytical_jacobian(self, q: ArrayLike, euler: str = "zyz", frame: str | None = None) -> _F64:
        """(6, n), rows [p_dot; a_dot] for Euler angles a ("zyz" or "rpy"). Raises SingularError at gimbal lock."""
    def with_tool(self, tool: ArrayLike, name: str = "tool") -> Model:
        """A copy whose tip is the current tip followed by the fixed (4, 4) transform `tool`."""
    def with_tip(self, frame: str) -> Model: ...
    def with_joint_limits(self, joint: str, lower: float, upper: float) -> Model:
        """A copy with `joint`'s position limits (rad or m); a floating base's translations (m) for a
        free-flyer or planar joint, which is unbounded until given them."""
    def to_bytes(self) -> bytes:
        """The model as bytes (name, joints, placements, limits, frames, tip; every number exact)."""
    @staticmethod
    def from_bytes(data: bytes) -> Model:
        """A model from ``to_bytes``; invalid bytes raise InvalidParameterError."""
    def __reduce__(self) -> tuple[Any, tuple[bytes]]: ...

@final
class Trajectory:
    """A straight line (orientation by slerp) or a circle (constant orientation) in the base frame, timed
    by a quintic profile (``duration=``, s) or a trapezoid (``v_max=`` m/s, ``a_max=`` m/s^2, and for a
    line ``w_max=`` rad/s, ``alpha_max=`` rad/s^2; the tighter bound sets the profile)."""

    @staticmethod
    def line(
        start: ArrayLike,
        end: ArrayLike,
        *,
        duration: float | None = None,
        v_max: float | None = None,
        a_max: float | None = None,
        w_max: float | None = None,
        alpha_max: float | None = None,
    ) -> Trajectory: ...
    @staticmethod
    def circle(
        start: ArrayLike,
        center: ArrayLike,
        axis: ArrayLike,
        angle: float = ...,
        *,
        duration: float | None = None,
        v_max: float | None = None,
        a_max: float | None = None,
    ) -> Trajectory: ...
    @staticmethod
    def waypoints(
        poses: ArrayLike,
        *,
        duration: float | None = None,
        v_max: float | None = None,
        a_max: float | None = None,
        w_max: float | None = None,
        alpha_max: float | None = None,
    ) -> Trajectory:
        """Straight segments through ``poses`` (K, 4, 4), each timed on its own: at rest at every via point."""
    @property
    def duration(self) -> float:
        """Time from start to end, s."""
    def sample(self, t: ArrayLike) -> tuple[_F64, _F64, _F64]:
        """(pose, twist [v; w], acceleration) at t: (4, 4), (6,), (6,) for a number; (K, 4, 4), (K, 6), (K, 6)
        for (K,) times; held at the ends outside [0, duration]."""

@final
class ModelBuilder:
    """Builds a tree joint by joint with URDF semantics (origin in the parent link frame, axis in the joint frame);
    a joint on an earlier link starts a branch."""

    def __new__(cls, name: str = "robot", base: str = "base") -> ModelBuilder: ...
    def joint(
        self,
        name: str,
        kind: str,
        parent: str,
        child: str,
        origin: ArrayLike | None = None,
        axis: ArrayLike | None = None,
        lower: float = ...,
        upper: float = ...,
        velocity: float = ...,
        effort: float = ...,
        pitch: float = 0.0,
    ) -> ModelBuilder: ...
    def mimic(self, joint: str, master: str, multiplier: float = 1.0, offset: float = 0.0) -> ModelBuilder: ...
    def frame(self, name: str, parent: str, offset: ArrayLike | None = None) -> ModelBuilder: ...
    def build(self, tip: str) -> Model: ...

def from_dh(
    table: ArrayLike,
    convention: str = "standard",
    kinds: Sequence[str] | None = None,
    lower: ArrayLike | None = None,
    upper: ArrayLike | None = None,
    tool: ArrayLike | None = None,
    name: str = "dh",
) -> Model: ...
def from_screws(home: ArrayLike, screws: ArrayLike, body: bool = False, name: str = "screws") -> Model: ...
def robot(name: str, lengths: Sequence[float] | None = None) -> Model: ...
def robot_names() -> list[str]: ...

# IK (documented in diffik/ik.py and docs/ik.md)
class _IkFields(TypedDict, total=False):
    """The keyword options of IkOptions, ik, ik_all and IkSolver; None restores a field's default."""

    method: str | None
    frame: str | None
    task: str | Sequence[float] | None
    weights: ArrayLike | None
    axes: str | None
    tolerance: float | None
    position_tolerance: float | None
    rotation_tolerance: float | None
    step_tolerance: float | None
    max_iterations: int | None
    max_restarts: int | None
    max_time: float | None
    seed: int | None
    objective: str | None
    prefer_nearest: bool | None
    collision: CollisionModel | None
    min_distance: float | None
    max_step: float | None
    damping: float | None
    damping_bias: float | None
    stall_window: int | None
    stall_ratio: float | None
    polish: bool | None
    limit_avoidance: float | None

@final
class IkOptions:
    """Options of ik, ik_all and IkSolver, checked once when made. ``tolerance`` sets both tolerances;
    the defaults of max_iterations, max_step and stall_window follow the method."""

    def __new__(cls, **options: Unpack[_IkFields]) -> IkOptions: ...
    def replace(self, **changes: Unpack[_IkFields]) -> IkOptions:
        """A copy with some fields changed (checked as when made)."""
    @property
    def method(self) -> str:
        """ "lm" (default), "newton" or "transpose"."""
    @property
    def frame(self) -> str | None:
        """Name of the frame to place; None: the model's tip."""
    @property
    def task(self) -> str | tuple[float, ...]:
        """ "full" (default), "position", "orientation", or six 0/1 flags (x, y, z, rx, ry, rz)."""
    @property
    def weights(self) -> tuple[float, ...]:
        """Six non-negative weights of the components; 1 m counts as 1 rad. Default all 1."""
    @property
    def axes(self) -> str:
        """ "base" (default) or "target": the axes of the six components."""
    @property
    def position_tolerance(self) -> float:
        """m; default 1e-6."""
    @property
    def rotation_tolerance(self) -> float:
        """rad; default 1e-6."""
    @property
    def step_tolerance(self) -> float:
        """An attempt ends when ||dq|| (rad or m) is below it; default 1e-12."""
    @property
    def max_iterations(self) -> int:
        """Per attempt; default 60 (lm), 100 (newton), 2000 (transpose)."""
    @property
    def max_restarts(self) -> int:
        """Further attempts: the pose library's entries nearest the target (ten), then random configurations; default 100."""
    @property
    def max_time(self) -> float | None:
        """s per solve (per item of a batch); None (default): no limit, results independent of load."""
    @property
    def seed(self) -> int:
        """Seed of the restarts' random draws (after the pose library's); batch item i uses seed + i. Default 0."""
    @property
    def objective(self) -> str:
        """ "first" (default), "nearest", "manipulability" or "limit_margin": which of the distinct solutions to return."""
    @property
    def prefer_nearest(self) -> bool:
        """Search the whole budget and return the converged solution nearest q0. Default False."""
    @property
    def collision(self) -> CollisionModel | None:
        """Collision model whose pairs every success keeps min_distance apart; default None."""
    @property
    def min_distance(self) -> float:
        """m, >= 0; default 0 (touching allowed, overlap not)."""
    @property
    def max_step(self) -> float:
        """Largest joint step per iteration, rad or m; default inf (lm, newton), 0.5 (transpose)."""
    @property
    def damping(self) -> float:
        """LM's initial mu of lambda = mu E + damping_bias; default 0.1."""
    @property
    def damping_bias(self) -> float:
        """LM's floor of the damping; default 1e-9."""
    @property
    def stall_window(self) -> int:
        """Accepted steps over which the error must fall by stall_ratio; 0 off, at most 8. Default 2 (0 transpose)."""
    @property
    def stall_ratio(self) -> float:
        """In (0, 1]; default 0.7."""
    @property
    def polish(self) -> bool:
        """One more step after convergence; default True."""
    @property
    def limit_avoidance(self) -> float:
        """Gain of the null-space pull away from the limits (redundant tasks only); 0 off. Default 0.3."""

@final
class IkResult:
    """Outcome of one solve. Read-only."""

    @property
    def q(self) -> _F64:
        """(n,) solution (or best configuration found), rad or m, within the limits; continuous joints in [-pi, pi]."""
    @property
    def success(self) -> bool:
        """status == "converged"."""
    @property
    def status(self) -> str:
        """ "converged", "max_iterations", "stalled", "timeout" or "collision"."""
    @property
    def alternatives(self) -> _F64:
        """(k, n) other distinct solutions, best first by the objective; (0, n) with objective "first"."""
    @property
    def position_error(self) -> float:
        """Norm of the selected position error components at q, m."""
    @property
    def rotation_error(self) -> float:
        """Norm of the selected rotation error components at q, rad (the angle to the target for a full task)."""
    @property
    def iterations(self) -> int: ...
    @property
    def restarts(self) -> int: ...
    @property
    def elapsed(self) -> float:
        """Solve time in the core, s."""
    def __bool__(self) -> NoReturn:
        """Raises TypeError: use result.success."""

@final
class IkBatchResult:
    """Outcome of a batch of N solves, as arrays; len(batch) and batch[i] (an IkResult) give the items."""

    @property
    def q(self) -> _F64:
        """(N, n) solutions, rad or m, within the limits."""
    @property
    def success(self) -> NDArray[np.bool_]: ...
    @property
    def status(self) -> list[str]: ...
    @property
    def position_error(self) -> _F64: ...
    @property
    def rotation_error(self) -> _F64: ...
    @property
    def iterations(self) -> NDArray[np.int64]: ...
    @property
    def restarts(self) -> NDArray[np.int64]: ...
    @property
    def elapsed(self) -> _F64: ...
    def __len__(self) -> int: ...
    def __getitem__(self, i: int, /) -> IkResult: ...

@final
class MultiIkResult:
    """Outcome of dk.ik(robot, targets={frame: pose}, ...). Read-only."""

    @property
    def q(self) -> _F64:
        """(nq,) solution (or best configuration found with the fixed frames held), within the limits, quaternions unit."""
    @property
    def success(self) -> bool:
        """status == "converged": every target met, every fixed frame held."""
    @property
    def status(self) -> str:
        """ "converged", "max_iterations", "stalled", "timeout" or "collision" (met only in collision)."""
    @property
    def errors(self) -> dict[str, tuple[float, float]]:
        """{frame: (position error m, rotation error rad)} of the selected components at q."""
    @property
    def met(self) -> dict[str, bool]:
        """{frame: within the tolerances at q}."""
    @property
    def fixed_drift(self) -> dict[str, float]:
        """{fixed frame: largest selected error from its pose at q0, m or rad}."""
    @property
    def com_drift(self) -> float | None:
        """With "com" among the fixed frames: the centre of mass's largest held-axis drift from q0's, m."""
    @property
    def iterations(self) -> int: ...
    @property
    def restarts(self) -> int: ...
    @property
    def elapsed(self) -> float:
        """Solve time in the core, s."""
    def __bool__(self) -> NoReturn:
        """Raises TypeError: use result.success."""

_Mask: TypeAlias = Literal["pose", "position", "orientation"] | Sequence[bool]

@overload
def ik(
    robot: Model,
    target: ArrayLike,
    q0: ArrayLike | None = None,
    options: IkOptions | None = None,
    **overrides: Unpack[_IkFields],
) -> IkResult | IkBatchResult:
    """Joint values placing the options' frame (default: tip) at target: (4, 4) base-frame pose (m) -> IkResult,
    or (N, 4, 4) -> IkBatchResult (then q0 is (n,) shared or (N, n)). Without q0 the first attempt starts from the
    pose library's configuration nearest the target (objectives other than "first": the neutral configuration).
    A q0 up to 1e-4 outside a limit is clamped.
    Keyword overrides change fields of options for this call."""

@overload
def ik(
    robot: Model,
    target: None = None,
    q0: ArrayLike | None = None,
    options: IkOptions | None = None,
    *,
    targets: dict[str, ArrayLike],
    masks: dict[str, _Mask] | None = None,
    weights: dict[str, float] | None = None,
    fixed: Sequence[str] | None = None,
    **overrides: Any,
) -> MultiIkResult:
    """Several frames at once: targets {frame: (4, 4) base-frame pose, m}, masks {frame: "pose" | "position" |
    "orientation" | 6 bools [x, y, z, rx, ry, rz]}, weights {frame: float > 0}, fixed frames held where they are at
    q0 (default: the neutral configuration). Overrides: tolerances, max_iterations, max_restarts, damping, seed,
    max_time, max_step, step_tolerance."""

def ik_all(
    robot: Model,
    target: ArrayLike,
    q0: ArrayLike | None = None,
    options: IkOptions | None = None,
    *,
    merge_tolerance: float = 1e-3,
    **overrides: Unpack[_IkFields],
) -> list[IkResult]:
    """Distinct solutions of one (4, 4) target from max_restarts + 1 searches, merged when every joint differs by
    less than merge_tolerance (rad or m), sorted by distance from q0; [] when none converges."""

@final
class IkSolver:
    """One robot and one set of options, checked once, with the workspace kept between solves (a control loop)."""

    @overload
    def __new__(cls, robot: Model, options: IkOptions | None = None, **overrides: Unpack[_IkFields]) -> IkSolver:
        """One frame (options.frame): solve takes (4, 4) or (N, 4, 4) targets."""
    @overload
    def __new__(
        cls,
        robot: Model,
        options: IkOptions | None = None,
        *,
        frames: Sequence[str],
        masks: Mapping[str, str | Sequence[bool]] | None = None,
        weights: Mapping[str, float] | None = None,
        fixed: Sequence[str] | None = None,
        **overrides: Any,
    ) -> IkSolver:
        """Several frames at once (masks and weights per frame, fixed frames held): solve takes {frame: (4, 4)}."""
    @property
    def robot(self) -> Model: ...
    @property
    def options(self) -> IkOptions: ...
    def solve(
        self,
        target: ArrayLike | Mapping[str, ArrayLike] | Sequence[Mapping[str, ArrayLike]],
        q0: ArrayLike | None = None,
    ) -> IkResult | IkBatchResult | MultiIkResult | list[MultiIkResult]:
        """(4, 4) target -> IkResult; (N, 4, 4) -> IkBatchResult; the same results as ik(robot, target, q0, options).
        With frames=: {frame: (4, 4)} -> MultiIkResult, a list of N such dicts -> list of N results (over the cores)."""

# linalg (documented in diffik/linalg.py); j is (m, n) or (N, m, n)
def _linalg_pinv(j: ArrayLike, rcond: float) -> _F64: ...
def _linalg_singular_values(j: ArrayLike) -> _F64: ...
def _linalg_dls(j: ArrayLike, damping: float) -> _F64: ...
def _linalg_dls_adaptive(j: ArrayLike, threshold: float, lambda_max: float) -> tuple[_F64, _F64]: ...
def _linalg_right_inverse(j: ArrayLike) -> _F64: ...
def _linalg_left_inverse(j: ArrayLike) -> _F64: ...
def _linalg_inverse(j: ArrayLike) -> _F64: ...
def _linalg_weighted_pinv(
    j: ArrayLike, joint_weights: ArrayLike | None, task_weights: ArrayLike | None, rcond: float
) -> _F64: ...
def _linalg_nullspace_projector(j: ArrayLike, rcond: float) -> _F64: ...
def _linalg_sdls(j: ArrayLike, x_dot: ArrayLike, gamma_max: float) -> _F64: ...
def _linalg_solve_with_nullspace(j: ArrayLike, x_dot: ArrayLike, q_dot0: ArrayLike, rcond: float) -> _F64: ...
def _linalg_solve_pinv(j: ArrayLike, x_dot: ArrayLike, rcond: float) -> _F64: ...
def _linalg_solve_dls(j: ArrayLike, x_dot: ArrayLike, damping: float) -> _F64: ...
def _linalg_solve_dls_adaptive(
    j: ArrayLike, x_dot: ArrayLike, threshold: float, lambda_max: float
) -> tuple[_F64, _F64]: ...
def orientation_error(
    R_current: ArrayLike, R_desired: ArrayLike, kind: str = "axis_angle", frame: str = "base"
) -> _F64:
    """Orientation error from R_current to R_desired, (3,) or (N, 3), rad. R_* are (3, 3) or (N, 3, 3); a single
    matrix broadcasts against a batch. kind: "axis_angle" (log(R_d R_c^T) for frame="base", log(R_c^T R_d) for
    frame="current"; exact near 0 and pi), "quaternion" (vector part sin(theta/2) k, short way round), "zyz" or
    "rpy" (Euler-angle differences wrapped to (-pi, pi], a small-angle approximation; frame="base" only)."""

# analysis (documented in diffik/analysis.py); task: "full" | "position" | "orientation" | six flags
@final
class Report:
    """Singularity analysis of one configuration; m_task task rows, k = min(m, n) singular values, d lost directions."""

    @property
    def q(self) -> _F64: ...
    @property
    def task(self) -> str: ...
    @property
    def rows(self) -> list[int]: ...
    @property
    def singular_values(self) -> _F64: ...
    @property
    def rank(self) -> int: ...
    @property
    def generic_rank(self) -> int: ...
    @property
    def manipulability(self) -> float: ...
    @property
    def condition_number(self) -> float: ...
    @property
    def translational(self) -> dict | None: ...
    @property
    def rotational(self) -> dict | None: ...
    @property
    def velocity_ellipsoid(self) -> tuple[_F64, _F64]: ...
    @property
    def force_ellipsoid(self) -> tuple[_F64, _F64]: ...
    @property
    def lost_directions(self) -> _F64: ...
    @property
    def lost_singular_values(self) -> _F64: ...
    @property
    def dependent_joints(self) -> _F64: ...
    @property
    def singular(self) -> bool: ...
    @property
    def near_singular(self) -> bool: ...
    @property
    def kind(self) -> str: ...
    @property
    def posture(self) -> str | None: ...
    @property
    def name(self) -> str | None: ...
    @property
    def aligned_axes(self) -> list[tuple[int, int, float]]: ...
    @property
    def reach_angle(self) -> float | None: ...
    def explain(self) -> str: ...

def _analysis_analyze(
    model: Model,
    q: ArrayLike,
    task: str | ArrayLike | None = None,
    rcond: float | None = None,
    near: float | None = None,
    frame: str | None = None,
) -> Report | dict: ...
def _analysis_find_singularities(
    model: Model,
    task: str | ArrayLike | None = None,
    starts: int = ...,  # 64
    seed: int = ...,  # 0
    max_iterations: int = ...,  # 60
    tolerance: float = 1e-12,
    near: float | None = None,
) -> list[Report]: ...
def _analysis_felt_singularity(
    model: Model,
    q: ArrayLike,
    joint: int,
    distances: ArrayLike | None = None,
    damping: float = 0.05,
    task: str | ArrayLike | None = None,
) -> dict: ...

# statics (documented in diffik/statics.py)
def _statics_joint_torques(jacobian: ArrayLike, wrench: ArrayLike) -> _F64: ...
def _statics_tip_wrench(
    jacobian: ArrayLike,
    tau: ArrayLike,
    method: str = "pinv",
    rcond: float = 1e-10,
    damping: float = 0.05,
    near: float = 1e-2,
) -> dict: ...
def _statics_wrench_to_frame(wrench: ArrayLike, pose: ArrayLike) -> _F64: ...
def _statics_twist_to_frame(twist: ArrayLike, pose: ArrayLike) -> _F64: ...
def _statics_ellipsoid(jacobian: ArrayLike, force: bool = True) -> tuple[_F64, _F64]: ...

# spatial (documented in diffik/spatial.py)
def _spatial_map(name: str, x: ArrayLike, what: str) -> _F64: ...
def _spatial_rodrigues(axis: Sequence[float], angle: float) -> _F64: ...
def _spatial_axis_angle(r: ArrayLike) -> tuple[_F64, float]: ...

@final
class NullspaceTask:
    """A secondary objective for the null space of a controller's task (its joint velocity ``z``
    is projected through ``I - J^+ J``)."""

    @staticmethod
    def posture(q_ref: ArrayLike | None = None, gain: float = 1.0, *, q_rest: ArrayLike | None = None) -> NullspaceTask:
        """``z = -gain (q - q_ref)``: back to the rest posture ``q_ref`` (n,); ``q_rest=`` is its
        deprecated old name."""
    @staticmethod
    def joint_limits(gain: float = 1.0) -> NullspaceTask: ...
    @staticmethod
    def manipulability(gain: float = 1.0) -> NullspaceTask: ...
    @staticmethod
    def avoid_point(
        frame: str, obstacle: ArrayLike, point: ArrayLike | None = None, influence: float = 0.2, gain: float = 1.0
    ) -> NullspaceTask: ...

@final
class ControlResult:
    """The answer of one control step; its arrays are read-only (each read returns the same array)."""

    @property
    def q_dot(self) -> _F64:
        """Joint rates (n,), rad/s or m/s; read-only."""
    @property
    def error(self) -> _F64:
        """``[p_d - p; e_o]`` (6,), base axes; read-only."""
    @property
    def pose(self) -> _F64:
        """The controlled frame's pose at q (4, 4); read-only."""
    @property
    def position_error(self) -> float: ...
    @property
    def orientation_error(self) -> float: ...
    @property
    def sigma_min(self) -> float: ...
    @property
    def manipulability(self) -> float: ...
    @property
    def scale(self) -> float: ...
    @property
    def damping(self) -> float: ...
    @property
    def status(self) -> str:
        """``"ok"``, ``"scaled"``, ``"infeasible"`` or ``"iteration_limit"``."""
    @property
    def active(self) -> list[tuple[str, int]]:
        """Active constraints as (kind, joint or pair index)."""

@disjoint_base
class Controller:
    """Base class of every controller: ``step`` and ``solve``."""

    def __new__(
        cls, law: str, robot: Model, frame: str | None = None, options: dict[str, Any] | None = None
    ) -> Self: ...
    @property
    def robot(self) -> Model: ...
    def step(
        self, q: ArrayLike, target: ArrayLike | None = None, target_twist: ArrayLike | None = None, *, dt: float
    ) -> _F64:
        """Joint rates (nv,) for ``q`` (nq,) over the control period ``dt`` (s); for ``q`` (N, nq), the
        rates (N, nv) of N robots, each stepped by its own copy of the controller, kept from call to
        call (made by the first batched call; ``reset_batch`` starts over). Without ``target`` a QP, MPC
        or TaskPriority keeps its tasks' targets (a single step only)."""
    def solve(
        self, q: ArrayLike, target: ArrayLike | None = None, target_twist: ArrayLike | None = None, *, dt: float
    ) -> ControlResult: ...
    @property
    def batch_size(self) -> int:
        """How many robots a batched ``step`` keeps the state of (0 before the first batched step)."""
    def reset_batch(self, rows: Sequence[int] | None = None) -> None:
        """Forgets the batch's per-robot states (the next batched ``step`` starts a batch of any size
        from this controller's state), or starts the robots ``rows`` over from it."""
    def set_task_target(self, k: int | str, pose: ArrayLike, twist: ArrayLike | None = None) -> None:
        """Sets the target pose (4, 4) and twist (6,) of frame task ``k``: of a TaskPriority (0 is the highest), a
        QP (its frame tasks over every level, in order) or an MPC (task 0 follows the reference; the others hold
        their target, with no twist). ``step`` and ``solve`` set task 0's. A QP also finds a task by name: a
        frame task's or relative frame task's frame (a pose), ``"com"`` (a position (3,) or (2,), ``twist`` its
        velocity) or ``"posture"`` (a configuration (nq,))."""
    def _sync_targets(self) -> None: ...
    def set_obstacle_pose(self, name: str, pose: ArrayLike) -> None:
        """Moves obstacle ``name`` of a QP's collision limit to ``pose`` (4, 4)."""
    @property
    def min_distance(self) -> float:
        """Smallest distance of the last step's collision query (m; inf without a collision limit)."""
    def set_obstacle_velocity(self, name: str, velocity: ArrayLike) -> None:
        """MPC: predict obstacle ``name`` moving at ``velocity`` (3,) m/s (base frame) over the horizon."""
    def set_reference(self, trajectory: Trajectory, t0: float = 0.0) -> None:
        """MPC: follow ``trajectory`` from time ``t0`` (s), previewing it over the horizon."""
    def clear_reference(self) -> None:
        """MPC: back to the target given to ``step``."""
    def refine(self) -> ControlResult:
        """MPC: one more QP on the last step's problem, linearised at the current plan."""
    def _plan(self) -> tuple[_F64, _F64, _F64, float]: ...
    def _solver_iterations(self) -> tuple[int, int, bool]: ...
    def _max_iterations(self) -> int | None: ...
    def _set_max_iterations(self, cap: Any) -> None: ...
    def last_qp(self) -> dict[str, _F64] | None:
        """MPC: the last step's QP over the predicted configurations ``z = (q_1 .. q_N)`` (N n):
        minimise ``1/2 z^T P z + q^T z`` subject to ``l <= A z <= u`` (dense arrays), with the band
        solver's ``z``; ``None`` when the band solver did not answer the step."""

@final
class TrackResult:
    """Every step of a tracked path, as arrays (K steps, n joints)."""

    @property
    def t(self) -> _F64: ...
    @property
    def q(self) -> _F64: ...
    @property
    def q_dot(self) -> _F64: ...
    @property
    def pose(self) -> _F64: ...
    @property
    def desired(self) -> _F64: ...
    @property
    def position_error(self) -> _F64: ...
    @property
    def orientation_error(self) -> _F64: ...
    @property
    def sigma_min(self) -> _F64: ...
    @property
    def manipulability(self) -> _F64: ...
    @property
    def scale(self) -> _F64: ...
    @property
    def status(self) -> list[str]: ...
    @property
    def active(self) -> list[tuple[int, str, int]]: ...
    def summary(self) -> dict[str, float]: ...
    def __len__(self) -> int: ...

def _track(
    trajectory: Trajectory,
    controller: Controller,
    dt: float,
    q0: ArrayLike,
    progress: Callable[[int, int], None] | None = None,
) -> TrackResult: ...

@final
class FrameTask:
    """A frame following a target: weighted rows of its world Jacobian toward ``x_dot_d + K e``."""

    def __new__(
        cls,
        frame: str | None = None,
        position_cost: float | ArrayLike | None = None,
        orientation_cost: float | ArrayLike | None = None,
        gain: float = 10.0,
        error: str = "axis_angle",
        target: ArrayLike | None = None,
    ) -> Self: ...
    def set_target(self, target: ArrayLike, twist: ArrayLike | None = None) -> None:
        """Sets the target pose (4, 4) and twist (6,); every QP built with this task takes it at its next step."""

@final
class PostureTask:
    """``cost |v - gain difference(q, q_ref)|^2`` (nv rows, or those of ``joints``); ``q_ref=None`` is the
    neutral pose."""

    def __new__(
        cls, q_ref: ArrayLike | None = None, cost: float = 1e-3, gain: float = 1.0, joints: Sequence[str] | None = None
    ) -> Self: ...
    def set_target(self, q_ref: ArrayLike) -> None:
        """Sets the reference configuration (nq,); every QP built with this task takes it at its next step."""

@final
class ComTask:
    """The centre of mass (3,) following a target: rows ``sqrt(cost) J_com`` (3 x nv), values
    ``gain (c_d - c)``; a (2,) target or ``mask`` controls (x, y) only; ``target=None`` holds the CoM
    where the first step finds it."""

    def __new__(
        cls, cost: float = 1.0, gain: float = 1.0, target: ArrayLike | None = None, mask: Sequence[bool] | None = None
    ) -> Self: ...
    def set_target(self, target: ArrayLike, velocity: ArrayLike | None = None) -> None: ...

@final
class RelativeFrameTask:
    """``frame``'s pose in ``root``'s frame following a target (relative Jacobian, 6 x nv, root's axes)."""

    def __new__(
        cls,
        frame: str,
        root: str,
        cost: float | ArrayLike | None = None,
        gain: float = 10.0,
        target: ArrayLike | None = None,
        error: str = "axis_angle",
    ) -> Self: ...
    def set_target(self, target: ArrayLike, twist: ArrayLike | None = None) -> None: ...

@final
class FixedFrame:
    """Hard limit: ``frame``'s twist is zero (its world Jacobian's selected rows as equalities);
    ``mask="position"`` for a point contact; ``gain`` in [0, 1] feeds the drift back per step."""

    def __new__(cls, frame: str, mask: str | Sequence[bool] | None = None, gain: float = 0.0) -> Self: ...

@final
class SupportPolygonLimit:
    """Hard limit: the CoM's ground projection inside the convex hull of the soles of ``frames`` shrunk by
    ``margin`` (m); ``polygon`` the soles' corners (K, 2) in each frame's axes (one for all, or one per frame)."""

    def __new__(
        cls, frames: Sequence[str], margin: float = 0.01, polygon: ArrayLike | None = None, gain: float = 0.5
    ) -> Self: ...

@final
class DampingTask:
    """``cost |q_dot|^2``."""

    def __new__(cls, cost: float = 1e-2) -> Self: ...

@final
class ManipulabilityTask:
    """A linear term ``-gain dw/dq . q_dot`` that raises the manipulability of ``frame``."""

    def __new__(cls, frame: str | None = None, gain: float = 0.01) -> Self: ...

@final
class PositionLimit:
    """Joint positions as rate bounds covering at most ``gain`` of the distance to a limit per step."""

    def __new__(cls, gain: float = 0.5) -> Self: ...

@final
class VelocityLimit:
    """``|q_dot_i| <= limits_i``; ``None`` takes the model's."""

    def __new__(cls, limits: ArrayLike | None = None) -> Self: ...

@final
class AccelerationLimit:
    """``|q_dot_i - q_dot_prev_i| <= limits_i dt``."""

    def __new__(cls, limits: ArrayLike) -> Self: ...

# collision (documented in diffik/collision.py)
@disjoint_base
class Shape:
    """A collision shape in its own frame (m); made by one of the subclasses."""

    @property
    def kind(self) -> str:
        """ "sphere", "capsule", "box", "half-space" or "convex hull"."""

@final
class Sphere(Shape):
    """A ball of radius (m) about the frame's origin."""

    def __new__(cls, radius: float) -> Sphere: ...
    @property
    def radius(self) -> float: ...

@final
class Capsule(Shape):
    """A capsule of radius (m): along z, centred, length between its end-cap centres; or around the
    segment from a to b (m)."""

    def __new__(
        cls, radius: float, length: float | None = None, *, a: ArrayLike | None = None, b: ArrayLike | None = None
    ) -> Capsule: ...
    @property
    def radius(self) -> float: ...
    @property
    def a(self) -> _F64: ...
    @property
    def b(self) -> _F64: ...
    @property
    def length(self) -> float: ...

@final
class Box(Shape):
    """A box centred on the frame's origin with half side lengths half_extents (3,), m."""

    def __new__(cls, half_extents: ArrayLike) -> Box: ...
    @property
    def half_extents(self) -> _F64: ...

@final
class HalfSpace(Shape):
    """The points x with normal . x <= offset (m); normal points out of the solid side. Obstacles only."""

    def __new__(cls, normal: ArrayLike, offset: float = 0.0) -> HalfSpace: ...
    @property
    def normal(self) -> _F64: ...
    @property
    def offset(self) -> float: ...

@final
class ConvexHull(Shape):
    """The convex hull of points (k, 3), m; they must span a volume."""

    def __new__(cls, points: ArrayLike) -> ConvexHull: ...
    @property
    def vertices(self) -> _F64: ...

@final
class Distances:
    """The distances of one query, one entry per pair (P pairs)."""

    @property
    def names(self) -> list[tuple[str, str]]:
        """(side a, side b) of each pair; side a is a robot geometry."""
    @property
    def distance(self) -> _F64:
        """(P,) signed distances, m; negative = penetration depth; a lower bound where not computed."""
    @property
    def points_a(self) -> _F64:
        """(P, 3) witness points on side a, base frame, m."""
    @property
    def points_b(self) -> _F64:
        """(P, 3) witness points on side b, base frame, m."""
    @property
    def normals(self) -> _F64:
        """(P, 3) unit normals from a to b: points_b - points_a = distance * normals."""
    @property
    def computed(self) -> NDArray[np.bool_]:
        """(P,) bool: which pairs were computed; the others are farther than max_distance."""
    def __len__(self) -> int: ...

@final
class CollisionModel:
    """Geometries on a robot's frames, world obstacles, and the pairs a query computes."""

    def __new__(
        cls,
        robot: Model,
        geometries: Iterable[tuple[str, Shape] | tuple[str, Shape, ArrayLike]] | None = None,
        urdf: str | PathLike[str] | None = None,
        package_dirs: Sequence[str | PathLike[str]] | None = None,
        pairs: Iterable[tuple[str, str]] | None = None,
        mesh: str = "hull",
    ) -> CollisionModel: ...
    @staticmethod
    def builtin(robot: Model) -> CollisionModel: ...
    def add_obstacle(self, name: str, shape: Shape, pose: ArrayLike | None = None) -> None: ...
    def set_obstacle_pose(self, name: str, pose: ArrayLike) -> None: ...
    def distances(self, q: ArrayLike, max_distance: float = ...) -> Distances: ...
    def min_distance(self, q: ArrayLike) -> float: ...
    def in_collision(self, q: ArrayLike) -> bool: ...
    def distance_jacobian(self, q: ArrayLike, max_distance: float = ...) -> _F64:
        """(P, nv): row p is d(distance_p)/dq = n^T (J_b(p_b) - J_a(p_a)); zero rows beyond max_distance."""
    @property
    def pairs(self) -> list[tuple[str, str]]: ...
    @property
    def excluded_pairs(self) -> list[tuple[str, str, float]]: ...
    @property
    def geometry_names(self) -> list[str]: ...
    @property
    def geometries(self) -> list[tuple[str, str, Shape, _F64]]:
        """(name, frame, shape, placement (4, 4) of the shape in the frame) of each robot geometry."""
    @property
    def obstacles(self) -> list[tuple[str, Shape, _F64]]:
        """(name, shape, pose (4, 4) in the base frame) of each obstacle."""
    @property
    def obstacle_names(self) -> list[str]: ...
    @property
    def skipped_links(self) -> list[str]: ...

@final
class CollisionLimit:
    """Velocity dampers ``d_dot >= -gain (d - safety) / (influence - safety)`` for the pairs of
    ``collision`` closer than ``influence`` (m); the model is copied."""

    def __new__(
        cls, collision: CollisionModel, influence: float = 0.1, safety: float = 0.02, gain: float = 0.5
    ) -> Self: ...
