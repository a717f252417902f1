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
    fig, ax = plt.subplots(figsize=(7.6, 6.0), dpi=110, layout="constrained")
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (label, f) in enumerate(curves.items()):
        c = colors[i % len(colors)]
        ax.loglog(f.distance, f.pinv_rate, "-", color=c, lw=2, label=f"{label}: pseudo-inverse")
        ax.loglog(f.distance, f.dls_rate, "--", color=c, lw=2, label=f"{label}: DLS, lambda = {f.damping:g}")
        ax.axhline(f.dls_bound, color=c, ls=":", lw=1, label=f"{label}: DLS bound 1 / (2 lambda) = {f.dls_bound:g}")
    d = next(iter(curves.values())).distance if curves else None
    if d is not None and len(d):
        ax.loglog(d, 1.0 / d, color="0.6", lw=1, label="1 / d")
    ax.set_xlabel("distance d from the singular pose (rad)")
    ax.set_ylabel("|q_dot| for a unit tip velocity along the lost direction")
    ax.set_title(title or "A singularity is felt nearby: pinv blows up like 1/d, DLS stays bounded")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.13))  # under the axes: no curve hidden
    if path is not None:
        fig.savefig(path)
    return fig


def plot_reach_slice(
    reach_map,
    axis: str = "y",
    value: float = 0.0,
    robot=None,
    path: str | None = None,
    q=None,
    quantity: str = "reachability",
):
    """The reachability index (or, with ``quantity="manipulability"``, the best manipulability) of a
    :class:`diffik.reach.ReachMap` on one plane, as a colour map.

    The plane is the voxel layer across ``axis`` nearest ``value`` (m, see :meth:`ReachMap.slice`); white
    where no orientation is reached. With ``robot``, its outline at ``q`` (default: the neutral
    configuration) is drawn over it: the frame origins joined base to tip, projected onto the plane, and
    the circle where the plane cuts the reach sphere. Saves to ``path`` when given; returns the figure.
    """
    import numpy as np

    plt = _pyplot()
    labels = {
        "reachability": "reachability index (fraction of orientations solved)",
        "manipulability": "best manipulability sqrt(det(J J^T))",
    }
    if quantity not in labels:
        from ._errors import UnknownNameError

        raise UnknownNameError(f"unknown quantity '{quantity}'; valid names: {', '.join(labels)}")
    s = reach_map.slice(axis, value)
    h = reach_map.resolution
    fig, ax = plt.subplots(figsize=(6.4, 5.4), dpi=110)
    values = getattr(s, quantity)
    image = np.ma.masked_where(s.reachability <= 0, values)
    extent = (s.u[0] - h / 2, s.u[-1] + h / 2, s.v[0] - h / 2, s.v[-1] + h / 2)
    cmap = plt.get_cmap("viridis" if quantity == "reachability" else "magma").copy()
    cmap.set_bad("white")
    top = 1.0 if quantity == "reachability" else max(float(np.max(reach_map.manipulability)), 1e-12)
    im = ax.imshow(image, origin="lower", extent=extent, cmap=cmap, vmin=0.0, vmax=top, interpolation="nearest")
    fig.colorbar(im, ax=ax, label=labels[quantity])
    a = "xyz".index(axis)
    others = [i for i in range(3) if i != a]
    if robot is not None:
        points = robot.fk_all(robot.neutral() if q is None else q)[:, :3, 3]
        ax.plot(
            points[:, others[0]], points[:, others[1]], "-o", color="crimson", lw=2.5, ms=4, label="robot (neutral)"
        )
        centre, radius = robot.reach()
        d = s.value - centre[a]
        if abs(d) < radius:
            t = np.linspace(0, 2 * np.pi, 200)
            rr = np.sqrt(radius**2 - d**2)
            ax.plot(
                centre[others[0]] + rr * np.cos(t),
                centre[others[1]] + rr * np.sin(t),
                ":",
                color="0.3",
                label="reach sphere",
            )
        ax.legend(loc="upper right", fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel(f"{s.axes[0]} (m)")
    ax.set_ylabel(f"{s.axes[1]} (m)")
    meta = reach_map.meta
    ax.set_title(
        f"{meta.get('robot', '')}: {axis} = {s.value:.3f} m, {reach_map.resolution:g} m voxels, "
        f"{len(reach_map.rotations)} {meta.get('orientation_set', '')} orientations",
        fontsize=9,
    )
    fig.tight_layout()
    if path is not None:
        fig.savefig(path)
    return fig
