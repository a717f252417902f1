"""Plots (matplotlib is optional: ``pip install matplotlib``).

:func:`plot_felt_singularity` draws the curves of :func:`diffik.felt_singularity`: the joint-rate norm a
unit tip velocity needs near a singular pose, through the pseudo-inverse (about ``1 / d``) and through
damped least squares (bounded by ``1 / (2 lambda)``), against the distance ``d`` to the singularity.
"""

from __future__ import annotations

from collections.abc import Mapping


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("diffik.plots needs matplotlib: pip install matplotlib") from e
    return plt


def plot_felt_singularity(curves: Mapping[str, object], path: str | None = None, title: str | None = None):
    """Log-log plot of joint-rate norm (rad/s per unit tip velocity) against distance to the singularity.

    ``curves`` maps a label (e.g. ``"planar2, theta2"``) to a :class:`diffik.FeltSingularity`. Each gets
    its pseudo-inverse curve (solid), its DLS curve (dashed) and the DLS bound ``1 / (2 lambda)`` (dotted).
    Saves to ``path`` when given (PNG by extension) and returns the matplotlib figure.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.6), dpi=110)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (label, f) in enumerate(curves.items()):
        c = colors[i % len(colors)]
        ax.loglog(f.distance, f.pinv_rate, "-", color=c, lw=2, label=f"{label}: pseudo-inverse")
        ax.loglog(f.distance, f.dls_rate, "--", color=c, lw=2, label=f"{label}: DLS, lambda = {f.damping:g}")
        ax.axhline(f.dls_bound, color=c, ls=":", lw=1)
    d = next(iter(curves.values())).distance if curves else None
    if d is not None and len(d):
        ax.loglog(d, 1.0 / d, color="0.6", lw=1, label="1 / d")
    ax.set_xlabel("distance d from the singular pose (rad)")
    ax.set_ylabel("|q_dot| for a unit tip velocity along the lost direction")
    ax.set_title(title or "A singularity is felt nearby: pinv blows up like 1/d, DLS stays bounded")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path)
    return fig
