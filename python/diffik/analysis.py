"""Singularity analysis: what a Jacobian can and cannot do at a configuration.

>>> import numpy as np, diffik as dk
>>> arm = dk.robots.planar2()
>>> rep = dk.analyze(arm, [0.3, 0.0], task="position")   # stretched out
>>> rep.kind, rep.name, rep.rank
('boundary', 'elbow', 1)
>>> "cannot move along the arm" in rep.explain()
True
>>> wrist = dk.robots.spherical_wrist()
>>> dk.analyze(wrist, [0.3, 0.0, -0.8]).aligned_axes[0][:2]     # joints 1 and 3 (joint4, joint6)
(0, 2)

The task Jacobian is made of the rows of the world Jacobian ``J`` (6, n) that the task selects:
``"full"`` ``[vx, vy, vz, wx, wy, wz]`` (m/s and rad/s per unit joint rate, tip origin, base axes),
``"position"``, ``"orientation"``, or six flags. Rows the robot can never move (the z row of a planar
arm) are dropped; ``rep.rows`` lists the analysed ones (m of them), ``k = min(m, n)``.

:class:`Report` attributes (single configuration):

- ``q`` (n,); ``singular_values`` (k,), descending; ``rank``: singular values above
  ``rcond * sigma_max`` (``rcond`` = 1e-10, the cutoff of :func:`diffik.linalg.pinv`); ``generic_rank``;
  ``manipulability`` ``sqrt(det(J J^T))`` (the product of the singular values); ``condition_number``
  ``sigma_max / sigma_min``, ``inf`` when rank-deficient (never NaN);
- ``translational`` / ``rotational``: dicts with the same numbers for the linear / angular rows alone;
- ``velocity_ellipsoid`` / ``force_ellipsoid``: ``(axes (m_task, k), lengths (k,))``, lengths ``sigma``
  and ``1 / sigma``;
- ``lost_directions`` (m_task, d): unit task directions (left singular vectors) of the singular values
  ``<= near * sigma_max`` (``near`` = 1e-2); ``lost_singular_values`` (d,); ``dependent_joints`` (n, d):
  the joint-rate combinations (right singular vectors) that move the tip (almost) not at all;
- ``singular`` (rank below the generic rank), ``near_singular`` (d > 0), ``kind``: ``"regular"``,
  ``"boundary"`` (stretched or folded: the lost translation lies along the arm's reach, within 20 deg)
  or ``"internal"`` (aligned joint axes, or any other loss), ``posture`` (``"stretched"`` / ``"folded"``),
  ``name`` (``"wrist"``, ``"elbow"``, ``"shoulder"`` or None), ``aligned_axes`` [(i, j, angle)];
- ``explain()``: a few lines of plain words. See ``docs/analysis.md`` for the criteria.

For ``Q`` of shape (N, n), :func:`analyze` returns a :class:`BatchReport` whose fields are arrays with a
leading N (``kind``, ``name``, ``lost_directions`` and ``dependent_joints`` are lists, their sizes vary).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._diffik import Report
from ._diffik import _analysis_analyze as _analyze
from ._diffik import _analysis_felt_singularity as _felt
from ._diffik import _analysis_find_singularities as _find

__all__ = ["BatchReport", "FeltSingularity", "Report", "analyze", "felt_singularity", "find_singularities"]


class BatchReport:
    """Reports of N configurations, field by field.

    Arrays: ``q`` (N, n), ``singular_values`` (N, k), ``rank``, ``generic_rank``, ``manipulability``,
    ``condition_number``, ``singular``, ``near_singular`` (N,). Lists of N: ``kind``, ``name``,
    ``posture``, ``lost_directions`` ((m_task, d_i) arrays), ``lost_singular_values``,
    ``dependent_joints`` ((n, d_i) arrays), ``translational``, ``rotational`` (the lists whose items vary
    in size are built on first access). ``reports`` holds the single :class:`Report` objects;
    ``explain()`` gives one text per configuration.
    """

    def __init__(self, fields: dict):
        self.reports: list[Report] = fields["reports"]
        self.q = fields["q"]
        self.singular_values = fields["singular_values"]
        self.rank = np.asarray(fields["rank"], dtype=np.int64)
        self.generic_rank = np.asarray(fields["generic_rank"], dtype=np.int64)
        self.manipulability = fields["manipulability"]
        self.condition_number = fields["condition_number"]
        self.singular = np.asarray(fields["singular"], dtype=bool)
        self.near_singular = np.asarray(fields["near_singular"], dtype=bool)
        self.kind: list[str] = fields["kind"]
        self.name: list[str | None] = fields["name"]

    def _each(self, attr: str) -> list:
        return [getattr(r, attr) for r in self.reports]

    @property
    def posture(self) -> list[str | None]:
        return self._each("posture")

    @property
    def lost_directions(self) -> list[np.ndarray]:
        return self._each("lost_directions")

    @property
    def lost_singular_values(self) -> list[np.ndarray]:
        return self._each("lost_singular_values")

    @property
    def dependent_joints(self) -> list[np.ndarray]:
        return self._each("dependent_joints")

    @property
    def translational(self) -> list[dict | None]:
        return self._each("translational")

    @property
    def rotational(self) -> list[dict | None]:
        return self._each("rotational")

    def __len__(self) -> int:
        return len(self.reports)

    def __getitem__(self, i: int) -> Report:
        return self.reports[i]

    def explain(self) -> list[str]:
        """One plain-words explanation per configuration."""
        return [r.explain() for r in self.reports]

    def __repr__(self) -> str:
        counts = {k: self.kind.count(k) for k in ("regular", "boundary", "internal")}
        return f"BatchReport(N={len(self)}, {counts})"


def analyze(robot, q, task="full", rcond: float | None = None, near: float | None = None, *, frame: str | None = None):
    """Singularity analysis of ``robot`` at ``q`` (nq,) -> :class:`Report`, or ``Q`` (N, nq) -> :class:`BatchReport`.

    ``task``: ``"full"`` (default), ``"position"``, ``"orientation"`` or six flags
    ``[vx, vy, vz, wx, wy, wz]``. ``frame``: the analysed frame (default the tip; on a tree with several
    leaves, name one: a hand, a foot, a fingertip); its world Jacobian is (6, nv) and the columns of the
    joints that do not move it are zero. On a floating base the base's six columns alone span every
    twist, so no frame is ever singular: analyse a limb with ``robot.chain(base, frame)`` or a model loaded
    without the floating base. ``dependent_joints`` has nv rows, named by ``robot.velocity_names()``.
    ``rcond`` (default 1e-10) is the relative rank cutoff and ``near`` (default 1e-2) the relative
    threshold below which a direction counts as lost. Batches are spread over the cores with the GIL
    released. Bad input raises a :class:`~diffik.DiffikError` subclass.
    """
    out = _analyze(robot, q, task, rcond, near, frame)
    if isinstance(out, dict):
        return BatchReport(out)
    return out


def find_singularities(
    robot,
    task="full",
    starts: int = 64,
    seed: int = 0,
    max_iterations: int = 60,
    tolerance: float = 1e-12,
    near: float | None = None,
) -> list[Report]:
    """Distinct singular configurations of ``robot`` for ``task``: a list of :class:`Report`, each with ``.q``.

    From ``starts`` random configurations (seeded by ``seed``; joint limits ignored), a Newton iteration
    drives the weakest singular value to zero (``sigma <= tolerance * sigma_max``); converged poses on
    one connected singular set are merged. Each report has ``.name`` where recognisable (``"wrist"``,
    ``"elbow"``, ``"shoulder"``). The list is ordered by how many starts reached each result.

    >>> import diffik as dk
    >>> sorted(r.name for r in dk.find_singularities(dk.robots.puma560()))
    ['elbow', 'shoulder', 'wrist']
    """
    return _find(robot, task, starts, seed, max_iterations, tolerance, near)


@dataclass(frozen=True)
class FeltSingularity:
    """The curves of :func:`felt_singularity`, one entry per distance (all arrays (D,)).

    ``pinv_rate`` = ``|J^+ u|`` and ``dls_rate`` = ``|J_dls u|`` (rad/s per unit tip velocity along the
    direction ``u`` lost at the singular pose; ``u`` in the analysed task rows), ``worst_rate`` =
    ``1 / sigma_min``, ``sigma_min``; ``dls_bound`` = ``1 / (2 damping)``.
    """

    distance: np.ndarray
    sigma_min: np.ndarray
    pinv_rate: np.ndarray
    dls_rate: np.ndarray
    worst_rate: np.ndarray
    direction: np.ndarray
    damping: float
    dls_bound: float


def felt_singularity(robot, q_singular, joint: int, distances=None, damping: float = 0.05, task="full"):
    """How a singularity is felt nearby: joint-rate norms for a unit tip velocity vs. distance.

    Moves joint ``joint`` (0-based) by each of ``distances`` (rad or m; default 41 values from 1e-4 to 1,
    log-spaced) away from ``q_singular`` and returns a :class:`FeltSingularity`: the pseudo-inverse rate
    grows like ``1 / distance`` (infinite at the singularity), the DLS rate (damping ``lambda``) stays
    below ``1 / (2 lambda)``.

    >>> import diffik as dk
    >>> f = dk.felt_singularity(dk.robots.spherical_wrist(), [0.2, 0.0, 0.1], joint=1)
    >>> bool(f.pinv_rate[0] > 1e4), bool(f.dls_rate.max() <= f.dls_bound)
    (True, True)
    """
    d = _felt(robot, q_singular, joint, distances, damping, task)
    return FeltSingularity(**d)
