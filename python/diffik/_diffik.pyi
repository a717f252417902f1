"""Type stubs of the compiled extension. Shapes: n = nq = nv joints, N = batch size.

Poses are (4, 4) homogeneous matrices of a frame in the base frame (m). Jacobians are (6, n), rows
[v; w] (m/s and rad/s per unit joint rate): "world" = tip-origin velocity in base axes (the lecture's
J), "body" = the same twist in tip axes, "space" = the twist at the base origin in base axes.
"""

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str

F64 = NDArray[np.float64]

class Model:
    """A robot: an immutable serial chain of n joints with named frames. Safe to share between threads."""

    @staticmethod
    def from_urdf(path: str, base: str | None = None, tip: str | None = None) -> Model:
        """The chain base -> tip of a URDF file; base defaults to the root, tip to the single leaf."""
    @staticmethod
    def from_urdf_string(text: str, base: str | None = None, tip: str | None = None) -> Model: ...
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
    @property
    def name(self) -> str: ...
    @property
    def nq(self) -> int: ...
    @property
    def nv(self) -> int: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def joint_kinds(self) -> list[str]:
        """ "revolute", "continuous", "prismatic" or "helical" per joint."""
    @property
    def frame_names(self) -> list[str]:
        """The base first, then link and tool frames."""
    @property
    def tip(self) -> str: ...
    @property
    def base(self) -> str: ...
    @property
    def lower(self) -> F64:
        """(n,) lower limits, rad or m; -inf for continuous joints."""
    @property
    def upper(self) -> F64:
        """(n,) upper limits, rad or m; +inf for continuous joints."""
    @property
    def velocity_limit(self) -> F64:
        """(n,) rad/s or m/s; +inf where none is given."""
    @property
    def effort_limit(self) -> F64:
        """(n,) N·m or N; +inf where none is given."""
    def neutral(self) -> F64:
        """(n,): 0 where the limits contain it, else the middle of the limits."""
    def random_configurations(self, n: int, seed: int = 0) -> F64:
        """(n, nq) uniform within the limits; unlimited angles in [-pi, pi], unlimited prismatic in [-1, 1] m."""
    def within_limits(self, q: ArrayLike) -> bool | NDArray[np.bool_]:
        """q (n,) -> bool; q (N, n) -> (N,) bools. True where every value is within its limits."""
    def fk(self, q: ArrayLike, frame: str | None = None) -> F64:
        """Pose of `frame` (default: tip) in the base frame: q (n,) -> (4, 4); q (N, n) -> (N, 4, 4)."""
    def fk_all(self, q: ArrayLike) -> dict[str, F64]:
        """Every frame's (4, 4) pose, keyed by frame name."""
    def jacobian(self, q: ArrayLike, frame: str | None = None, reference: str = "world") -> F64:
        """Geometric Jacobian: q (n,) -> (6, n); q (N, n) -> (N, 6, n). reference: world | body | space."""
    def fk_jacobian(self, q: ArrayLike, frame: str | None = None, reference: str = "world") -> tuple[F64, F64]:
        """(pose, Jacobian) in one pass: ((4, 4), (6, n)) or ((N, 4, 4), (N, 6, n))."""
    def position_jacobian(self, q: ArrayLike, frame: str | None = None) -> F64:
        """(3, n): the linear rows of the world Jacobian."""
    def analytical_jacobian(self, q: ArrayLike, euler: str = "zyz", frame: str | None = None) -> F64:
        """(6, n), rows [p_dot; a_dot] for Euler angles a ("zyz" or "rpy"). Raises SingularError at gimbal lock."""
    def with_tool(self, tool: ArrayLike, name: str = "tool") -> Model:
        """A copy whose tip is the current tip followed by the fixed (4, 4) transform `tool`."""
    def with_tip(self, frame: str) -> Model: ...

class ModelBuilder:
    """Builds a chain joint by joint with URDF semantics (origin in the parent link frame, axis in the joint frame)."""

    def __init__(self, name: str = "robot", base: str = "base") -> None: ...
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

class IkResult:
    """Outcome of :func:`ik`. Single solve: ``q`` (n,), scalars otherwise. Batch of N: ``q`` (N, n),
    ``success`` bool (N,), ``status`` list of N str, errors and ``elapsed`` float (N,), counts int64 (N,);
    ``len(res)`` and ``res[i]`` (a single IkResult) work on batches."""

    @property
    def q(self) -> F64:
        """Solution (or best configuration found), rad or m, within the limits; continuous joints in [-pi, pi]."""
    @property
    def success(self) -> bool | NDArray[np.bool_]:
        """status == "converged"."""
    @property
    def status(self) -> str | list[str]:
        """ "converged", "max_iterations", "stalled" or "timeout"."""
    @property
    def position_error(self) -> float | F64:
        """Norm of the selected position error components at q, m."""
    @property
    def rotation_error(self) -> float | F64:
        """Norm of the selected rotation error components at q, rad (the angle to the target for a full task)."""
    @property
    def iterations(self) -> int | NDArray[np.int64]: ...
    @property
    def restarts(self) -> int | NDArray[np.int64]: ...
    @property
    def elapsed(self) -> float | F64:
        """Solve time in the core, s."""
    @property
    def batched(self) -> bool: ...
    def __len__(self) -> int: ...
    def __getitem__(self, i: int) -> IkResult: ...

def ik(
    robot: Model,
    target: ArrayLike,
    q0: ArrayLike | None = None,
    *,
    method: str = "lm",
    frame: str | None = None,
    task: str | Sequence[float] | None = None,
    weights: Sequence[float] | None = None,
    axes: str = "base",
    tolerance: float | None = None,
    position_tolerance: float | None = None,
    rotation_tolerance: float | None = None,
    step_tolerance: float | None = None,
    max_iterations: int | None = None,
    max_restarts: int | None = None,
    max_time: float | None = 0.005,
    seed: int | None = None,
    prefer_nearest: bool = False,
    max_step: float | None = None,
    damping: float | None = None,
    damping_bias: float | None = None,
    stall_window: int | None = None,
    stall_ratio: float | None = None,
    polish: bool | None = None,
    limit_avoidance: float | None = None,
) -> IkResult:
    """Joint values placing `frame` (default: tip) at `target`: (4, 4) base-frame pose (m), or (N, 4, 4) for
    a batch (then q0 is (n,) shared or (N, n)). q0 must be within the limits (within 1e-9 it is clamped).
    method: lm | newton | transpose; task: full | position | orientation | six flags; max_time in s or None."""

def ik_all(
    robot: Model,
    target: ArrayLike,
    q0: ArrayLike | None = None,
    *,
    merge_tolerance: float = 1e-3,
    method: str = "lm",
    frame: str | None = None,
    task: str | Sequence[float] | None = None,
    weights: Sequence[float] | None = None,
    axes: str = "base",
    tolerance: float | None = None,
    position_tolerance: float | None = None,
    rotation_tolerance: float | None = None,
    step_tolerance: float | None = None,
    max_iterations: int | None = None,
    max_restarts: int | None = None,
    max_time: float | None = 0.005,
    seed: int | None = None,
    max_step: float | None = None,
    damping: float | None = None,
    damping_bias: float | None = None,
    stall_window: int | None = None,
    stall_ratio: float | None = None,
    polish: bool | None = None,
    limit_avoidance: float | None = None,
) -> list[IkResult]:
    """Distinct solutions of one (4, 4) target from max_restarts + 1 searches, merged when every joint differs by
    less than merge_tolerance (rad or m), sorted by distance from q0; [] when none converges."""

# linalg (documented in diffik/linalg.py); J is (m, n) or (N, m, n)
def _linalg_pinv(J: ArrayLike, rcond: float) -> F64: ...
def _linalg_singular_values(J: ArrayLike) -> F64: ...
def _linalg_dls(J: ArrayLike, damping: float) -> F64: ...
def _linalg_dls_adaptive(J: ArrayLike, threshold: float, lambda_max: float) -> tuple[F64, F64]: ...
def _linalg_right_inverse(J: ArrayLike) -> F64: ...
def _linalg_left_inverse(J: ArrayLike) -> F64: ...
def _linalg_inverse(J: ArrayLike) -> F64: ...
def _linalg_weighted_pinv(
    J: ArrayLike, joint_weights: ArrayLike | None, task_weights: ArrayLike | None, rcond: float
) -> F64: ...
def _linalg_nullspace_projector(J: ArrayLike, rcond: float) -> F64: ...
def _linalg_sdls(J: ArrayLike, x_dot: ArrayLike, gamma_max: float) -> F64: ...
def _linalg_solve_with_nullspace(J: ArrayLike, x_dot: ArrayLike, q_dot0: ArrayLike, rcond: float) -> F64: ...
def _linalg_solve_pinv(J: ArrayLike, x_dot: ArrayLike, rcond: float) -> F64: ...
def _linalg_solve_dls(J: ArrayLike, x_dot: ArrayLike, damping: float) -> F64: ...
def _linalg_solve_dls_adaptive(
    J: ArrayLike, x_dot: ArrayLike, threshold: float, lambda_max: float
) -> tuple[F64, F64]: ...
def orientation_error(R_current: ArrayLike, R_desired: ArrayLike, kind: str = "axis_angle", frame: str = "base") -> F64:
    """Orientation error from R_current to R_desired, (3,) or (N, 3), rad. R_* are (3, 3) or (N, 3, 3); a single
    matrix broadcasts against a batch. kind: "axis_angle" (log(R_d R_c^T) for frame="base", log(R_c^T R_d) for
    frame="current"; exact near 0 and pi), "quaternion" (vector part sin(theta/2) k, short way round), "zyz" or
    "rpy" (Euler-angle differences wrapped to (-pi, pi], a small-angle approximation; frame="base" only)."""

# analysis (documented in diffik/analysis.py); task: "full" | "position" | "orientation" | six flags
class Report:
    """Singularity analysis of one configuration; m_task task rows, k = min(m, n) singular values, d lost directions."""

    @property
    def q(self) -> F64: ...
    @property
    def task(self) -> str: ...
    @property
    def rows(self) -> list[int]: ...
    @property
    def singular_values(self) -> F64: ...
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
    def velocity_ellipsoid(self) -> tuple[F64, F64]: ...
    @property
    def force_ellipsoid(self) -> tuple[F64, F64]: ...
    @property
    def lost_directions(self) -> F64: ...
    @property
    def lost_singular_values(self) -> F64: ...
    @property
    def dependent_joints(self) -> F64: ...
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
    model: Model, q: ArrayLike, task: str | ArrayLike | None, rcond: float | None, near: float | None
) -> Report | dict: ...
def _analysis_find_singularities(
    model: Model,
    task: str | ArrayLike | None = None,
    starts: int = 64,
    seed: int = 0,
    max_iterations: int = 60,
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
def _statics_joint_torques(J: ArrayLike, wrench: ArrayLike) -> F64: ...
def _statics_tip_wrench(
    J: ArrayLike, tau: ArrayLike, method: str = "pinv", rcond: float = 1e-10, damping: float = 0.05, near: float = 1e-2
) -> dict: ...
def _statics_wrench_to_frame(wrench: ArrayLike, pose: ArrayLike) -> F64: ...
def _statics_twist_to_frame(twist: ArrayLike, pose: ArrayLike) -> F64: ...
def _statics_ellipsoid(J: ArrayLike, force: bool = True) -> tuple[F64, F64]: ...
