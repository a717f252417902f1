"""diffik: Jacobian-based robot kinematics and Cartesian control.

>>> import diffik as dk
>>> robot = dk.robots.panda()
>>> T = robot.fk(robot.neutral())        # (4, 4) pose of the tip in the base frame
>>> J = robot.jacobian(robot.neutral())  # (6, 7), rows [v; w], base axes
>>> T.shape, J.shape
((4, 4), (6, 7))
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from . import collision, control, linalg, robots, spatial, statics
from ._diffik import Model, ModelBuilder, Trajectory, __version__, orientation_error
from ._diffik import from_dh as _from_dh
from ._diffik import from_screws as _from_screws
from ._errors import (
    DiffikError,
    InvalidParameterError,
    NonFiniteError,
    ShapeError,
    SingularError,
    UnknownNameError,
    UrdfError,
)
from ._mjcf_model import from_mjcf, from_mjcf_string
from .analysis import BatchReport, FeltSingularity, Report, analyze, felt_singularity, find_singularities
from .ik import IkBatchResult, IkOptions, IkResult, IkSolver, MultiIkResult, ik, ik_all


def from_dh(table, convention="standard", kinds=None, lower=None, upper=None, tool=None, name="dh") -> Model:
    """A model from a Denavit-Hartenberg table.

    ``table`` is (n, 4) with columns ``a`` (m), ``alpha`` (rad), ``d`` (m), ``theta`` (rad); the joint
    variable adds to ``theta`` (revolute) or ``d`` (prismatic), so they double as offsets.
    ``convention`` is ``"standard"`` or ``"modified"`` (Craig: row i holds a_{i-1}, alpha_{i-1}, d_i,
    theta_i). ``kinds`` lists ``"revolute"``/``"prismatic"``/``"continuous"`` per row (default revolute,
    limits [-pi, pi]). ``tool`` is an optional (4, 4) transform after the last frame.
    """
    return _from_dh(table, convention, kinds, lower, upper, tool, name)


def from_screws(home, screws, body=False, name="screws") -> Model:
    """A model from screw axes, as in Modern Robotics: ``screws`` is (n, 6), rows (omega, v) in the space
    frame (or the tip frame with ``body=True``) at the home pose; ``home`` is the (4, 4) tip pose at q = 0.
    """
    return _from_screws(home, screws, body, name)


if TYPE_CHECKING:  # at run time these are imported on first use (below)
    from . import reach


def __getattr__(name: str):
    """``diffik.sim`` (MuJoCo), ``diffik.viewer`` (viser) and ``diffik.reach`` (which may bring Ray) are
    imported when first used, so that ``import diffik`` needs none of them."""
    if name in ("sim", "viewer", "reach"):
        import importlib

        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'diffik' has no attribute '{name}'")


Model.from_dh = staticmethod(from_dh)
Model.from_screws = staticmethod(from_screws)
Model.from_mjcf = staticmethod(from_mjcf)
Model.from_mjcf_string = staticmethod(from_mjcf_string)

__all__ = [
    "BatchReport",
    "control",
    "collision",
    "FeltSingularity",
    "Report",
    "analyze",
    "felt_singularity",
    "find_singularities",
    "spatial",
    "statics",
    "Trajectory",
    "DiffikError",
    "IkBatchResult",
    "IkOptions",
    "IkResult",
    "IkSolver",
    "InvalidParameterError",
    "Model",
    "ModelBuilder",
    "MultiIkResult",
    "NonFiniteError",
    "ShapeError",
    "SingularError",
    "UnknownNameError",
    "UrdfError",
    "__version__",
    "from_dh",
    "from_mjcf",
    "from_mjcf_string",
    "from_screws",
    "linalg",
    "orientation_error",
    "ik",
    "ik_all",
    "reach",
    "robots",
]
