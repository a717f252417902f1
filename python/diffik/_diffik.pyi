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
    def within_limits(self, q: ArrayLike) -> bool: ...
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
        axis: tuple[float, float, float] = (0.0, 0.0, 1.0),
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
