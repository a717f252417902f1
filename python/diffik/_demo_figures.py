"""The figures of ``diffik demo`` (matplotlib, imported only when drawing). One colour per method in
every figure (:data:`COLORS`); the desired path is black and dashed.

Used by :mod:`diffik.demo`; not a public module.
"""

from __future__ import annotations

import pathlib
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ._demo_scenarios import Scenario
    from .demo import Demo

COLORS = {
    "CLIK pinv": "#d62728",
    "CLIK DLS": "#1f77b4",
    "CLIK adaptive": "#17becf",
    "transpose": "#8c564b",
    "QP": "#9467bd",
    "RMRC pinv": "#ff7f0e",
}
DESIRED = {"color": "black", "ls": "--", "lw": 1.2}


def available() -> bool:
    """True when matplotlib can be imported."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def draw_all(
    demo: Demo, directory: pathlib.Path, dpi: int, tick: Callable[[str], None]
) -> list[tuple[pathlib.Path, str]]:
    """Writes every figure into ``directory``; returns (path, what it shows) per figure written."""
    plt = _pyplot()
    s = demo.scenarios
    jobs: list[tuple[str, str, Scenario, Callable[[Any, Scenario], Figure]]] = [
        (
            "demo_singularity.png",
            "joint rates, sigma_min and error on the singular line",
            s["singularity"],
            _singularity,
        ),
        (
            "demo_paths.png",
            "desired vs actual tip paths on the singular line, 3-D and top view",
            s["singularity"],
            _paths,
        ),
        ("demo_sigma.png", "singular values along the line; joint rates against sigma_min", s["singularity"], _sigma),
        ("demo_drift.png", "RMRC drift vs CLIK on the circle", s["drift"], _drift),
        ("demo_obstacle.png", "the arm's point nearest the ball; clearance over time", s["obstacle"], _obstacle),
        ("demo_planar.png", "planar arm with its velocity ellipses", s["planar"], _planar),
    ]
    written = []
    for name, what, scenario, draw in jobs:
        if scenario.skipped or not scenario.runs:
            tick(f"figure {name}: skipped")
            continue
        fig = draw(plt, scenario)
        path = directory / name
        try:
            fig.savefig(path, dpi=dpi)
        finally:
            plt.close(fig)
        written.append((path, what))
        tick(f"figure {name}")
    return written


def _tidy_3d(ax: Any, nbins: dict[str, int] | None = None) -> None:
    """A 3-D panel that reads at its default size: at most four ticks per axis (``nbins`` for fewer) in a smaller
    font (more overlap, as in '-50-25 0'), and labels close to their ticks."""
    from matplotlib.ticker import MaxNLocator

    for name, axis in (("x", ax.xaxis), ("y", ax.yaxis), ("z", ax.zaxis)):
        axis.set_major_locator(MaxNLocator(nbins=(nbins or {}).get(name, 4)))
        axis.labelpad = 1
    ax.tick_params(labelsize=7, pad=0)


def _equal_3d(ax: Any, zoom: float) -> None:
    """Equal scales on the three axes (a ball stays round), the box shrunk by ``zoom`` so that the z label clears
    the next panel."""
    limits = np.array([ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d()])
    ax.set_box_aspect(np.ptp(limits, axis=1), zoom=zoom)


def _gap(fig: Any) -> None:
    """Room between the panels of a figure whose left panel is 3-D (its z label sits outside its box)."""
    fig.get_layout_engine().set(wspace=0.08)


def _legend(ax: Axes, **kw: Any) -> None:
    ax.legend(fontsize=8, framealpha=0.9, **kw)


def _singularity(plt: Any, sc: Scenario) -> Figure:
    fig, axes = plt.subplots(3, 1, figsize=(8.0, 8.6), sharex=True, layout="constrained")
    rate, sigma, err = axes
    for name, r in sc.runs.items():
        c = COLORS[name]
        rate.semilogy(r.log.t, np.maximum(r.rate_norm, 1e-6), color=c, lw=1.6, label=name)
        sigma.semilogy(r.log.t, r.log.sigma_min, color=c, lw=1.4, label=name)
        err.semilogy(r.log.t, 1e3 * np.maximum(r.log.position_error, 1e-6), color=c, lw=1.4, label=name)
    t = sc.runs["CLIK DLS"].log.t
    rate.semilogy(t, sc.data["dls_bound"], color=COLORS["CLIK DLS"], ls=":", lw=1.4, label="DLS bound |v|/(2 lambda)")
    rate.set(ylabel="joint-rate norm |q_dot| (rad/s)", ylim=(1e-2, None))
    rate.set_title("Panda on a line through a wrist singularity (pinv rates spike, damping bounds them)")
    sigma.set(ylabel="sigma_min of J along the run")
    err.set(xlabel="time (s)", ylabel="tip position error (mm)", ylim=(1e-3, None))
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    _legend(rate, loc="upper left", ncol=3)
    return fig  # type: ignore[no-any-return]


def _paths(plt: Any, sc: Scenario) -> Figure:
    fig = plt.figure(figsize=(11.0, 5.0), layout="constrained")
    grid = fig.add_gridspec(1, 2, width_ratios=[1.0, 1.2])
    ax3 = fig.add_subplot(grid[0], projection="3d")
    top = fig.add_subplot(grid[1])
    origin = sc.data["start"][:3, 3] * 0.5 + sc.data["end"][:3, 3] * 0.5  # the point nearest the singularity
    desired = 1e3 * (next(iter(sc.runs.values())).log.desired[:, :3, 3] - origin)
    ax3.plot(*desired.T, label="desired", **DESIRED)
    top.plot(desired[:, 1], desired[:, 0], label="desired", **DESIRED)
    for name, r in sc.runs.items():
        p = 1e3 * (r.log.pose[:, :3, 3] - origin)
        ax3.plot(*p.T, color=COLORS[name], lw=1.5, label=name)
        top.plot(p[:, 1], p[:, 0], color=COLORS[name], lw=1.5, label=name)
    ax3.plot(*desired[0], "o", color="black", ms=4)
    ax3.plot(*desired[-1], "s", color="black", ms=4)
    top.plot(desired[0, 1], desired[0, 0], "o", color="black", ms=4, label="start")
    top.plot(desired[-1, 1], desired[-1, 0], "s", color="black", ms=4, label="end")
    ax3.set(xlabel="x (mm)", ylabel="y (mm)", zlabel="z (mm)")
    ax3.set_title("3-D", fontsize=10)
    ax3.view_init(elev=20, azim=-30)
    ax3.set_box_aspect((1.0, 2.0, 1.0), zoom=0.88)
    _tidy_3d(ax3)
    _gap(fig)
    top.set(xlabel="y (mm)", ylabel="x (mm)")
    top.set_title("top view (x against y; the axes are not to the same scale)", fontsize=10)
    top.grid(True, alpha=0.3)
    handles, labels = top.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=8, fontsize=8)
    fig.suptitle("Panda, line through a wrist singularity: desired and actual tip paths (mm from the line's midpoint)")
    return fig  # type: ignore[no-any-return]


def _sigma(plt: Any, sc: Scenario) -> Figure:
    fig, (sv, felt) = plt.subplots(1, 2, figsize=(11.0, 4.8), layout="constrained")
    t = sc.runs["CLIK pinv"].log.t
    values = sc.data["singular_values"]
    k = values.shape[1]
    for i in range(k - 1):
        sv.semilogy(t, values[:, i], color=str(0.25 + 0.1 * i), lw=1.0, label=f"sigma_{i + 1}")
    sv.semilogy(t, values[:, -1], color="black", lw=2.0, label=f"sigma_{k} = sigma_min")
    sv.semilogy(t, sc.data["manipulability"], color="0.35", ls="-.", lw=1.4, label="manipulability sqrt(det J J^T)")
    sv.set(xlabel="time (s)", ylabel="singular value of J (m/s or rad/s per rad/s)")
    sv.set_title("singular values of J along the line (at CLIK pinv's configurations)", fontsize=10)
    sv.grid(True, which="both", alpha=0.3)
    _legend(sv, loc="lower left", ncol=2)
    # the rate per unit desired tip speed, away from the ends of the quintic where the speed is near 0
    speed = np.linalg.norm(sc.data["desired_twist"], axis=1)
    middle = speed > 0.3 * speed.max()
    for name, r in sc.runs.items():
        gain = r.rate_norm[middle] / speed[middle]
        felt.loglog(r.log.sigma_min[middle], gain, ".", ms=3, color=COLORS[name], label=name)
    s = np.geomspace(max(float(values[:, -1].min()), 1e-5), 0.12, 50)
    felt.loglog(s, 1.0 / s, color="0.4", lw=1, ls="--", label="slope of 1 / sigma_min")
    felt.set(xlabel="sigma_min of J at the step", ylabel="|q_dot| / |x_dot_d|  (rad/s per m/s or rad/s)")
    felt.set_title("the singularity is felt: pinv's rates grow as 1/sigma_min", fontsize=10)
    felt.grid(True, which="both", alpha=0.3)
    _legend(felt, loc="upper right", markerscale=3)
    fig.suptitle("Panda on the line through a wrist singularity: how close, and what it costs")
    return fig  # type: ignore[no-any-return]


def _drift(plt: Any, sc: Scenario) -> Figure:
    fig = plt.figure(figsize=(11.0, 4.8), layout="constrained")
    grid = fig.add_gridspec(1, 2, width_ratios=[1.0, 1.1])
    plane = fig.add_subplot(grid[0], projection="3d")
    err = fig.add_subplot(grid[1])
    magnify = 20.0
    centre, radius = sc.data["centre"], sc.data["radius"]
    a = np.linspace(0.0, 2.0 * np.pi, 200)
    circle = np.stack([np.zeros_like(a), radius * np.cos(a), radius * np.sin(a)], axis=1)  # about the base x axis
    plane.plot(*(1e3 * circle).T, label="desired circle", **DESIRED)
    for name, r in sc.runs.items():
        c = COLORS[name]
        d = r.log.pose[:, :3, 3] - centre
        rho, angle = np.hypot(d[:, 1], d[:, 2]), np.arctan2(d[:, 2], d[:, 1])
        # the distance from the circle (radial and along its axis) magnified, the position along it kept
        shown_r, shown_x = radius + magnify * (rho - radius), magnify * d[:, 0]
        path = np.stack([shown_x, shown_r * np.cos(angle), shown_r * np.sin(angle)], axis=1)
        plane.plot(*(1e3 * path).T, color=c, lw=1.5, label=name)
        plane.plot(*(1e3 * path[-1]), "s", color=c, ms=4)
        off_path = np.hypot(rho - radius, d[:, 0])
        t = r.log.t[1:]
        err.semilogy(
            t,
            1e3 * np.maximum(r.log.position_error[1:], 1e-6),
            color=c,
            lw=1.6,
            label=f"{name}: from the moving target",
        )
        err.semilogy(t, 1e3 * np.maximum(off_path[1:], 1e-6), color=c, lw=1.4, ls="--", label=f"{name}: off the circle")
    start = next(iter(sc.runs.values())).log.desired[0, :3, 3] - centre
    plane.plot(*(1e3 * start), "o", color="black", ms=4, label="start (squares: where each ends)")
    plane.set(xlabel="x (mm)", ylabel="y (mm)", zlabel="z (mm)")
    plane.set_title(f"tip path about the circle's centre; distance from the circle x{magnify:g}", fontsize=10)
    plane.view_init(elev=15, azim=-35)
    _equal_3d(plane, zoom=0.9)
    _tidy_3d(plane, nbins={"x": 2})
    _gap(fig)
    plane.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=2)
    err.set(xlabel="time (s)", ylabel="tip position error (mm)", ylim=(1e-2, None))
    err.set_title("RMRC drifts off the circle and stays off; CLIK lags, then catches up", fontsize=10)
    err.grid(True, which="both", alpha=0.3)
    _legend(err, loc="lower right")
    fig.suptitle("Panda, 0.1 m circle in 2 s: resolved rate (open loop) against CLIK (K = 10/s)")
    return fig  # type: ignore[no-any-return]


def _sphere(ax: Any, centre: np.ndarray, radius: float) -> None:
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
    ax.plot_surface(
        centre[0] + radius * np.cos(u) * np.sin(v),
        centre[1] + radius * np.sin(u) * np.sin(v),
        centre[2] + radius * np.cos(v),
        color="0.55",
        alpha=0.5,
        linewidth=0,
    )


def _obstacle(plt: Any, sc: Scenario) -> Figure:
    fig = plt.figure(figsize=(11.0, 5.0), layout="constrained")
    grid = fig.add_gridspec(1, 2, width_ratios=[1.0, 1.15])
    ax3 = fig.add_subplot(grid[0], projection="3d")
    clr = fig.add_subplot(grid[1])
    d = sc.data
    t = next(iter(sc.runs.values())).log.t
    k = d["closest"]
    _sphere(ax3, d["ball"], d["radius"])
    for name, r in sc.runs.items():
        assert r.clearance is not None
        near = r.clearance < d["influence"]  # the steps the ball's limit would see
        w = d["witness"][name]
        ax3.plot(*w[near, 0].T, color=COLORS[name], lw=2.0, label=f"{name}: the arm's point nearest the ball")
        ax3.plot(*w[k].T, color=COLORS[name], lw=1.0, ls=":")
        ax3.plot(*w[k, 0], "o", color=COLORS[name], ms=5)
    ax3.plot([], [], "o:", color="0.3", ms=5, lw=1.0, label=f"at t = {t[k]:.2f} s, with its segment to the ball")
    ax3.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
    ax3.set_title(f"the arm's surface passing the ball (r = {d['radius']:g} m)", fontsize=10)
    ax3.view_init(elev=20, azim=-60)
    _equal_3d(ax3, zoom=0.9)
    _tidy_3d(ax3)
    _gap(fig)
    ax3.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.04))
    for name, r in sc.runs.items():
        assert r.clearance is not None
        clr.plot(r.log.t, 1e3 * r.clearance, color=COLORS[name], lw=1.6, label=name)
    clr.axhline(0.0, color="black", lw=1.0)
    clr.axhline(1e3 * d["safety"], color="0.4", ls="--", lw=1.0, label=f"safety distance {1e3 * d['safety']:g} mm")
    clr.axhline(
        1e3 * d["influence"], color="0.4", ls=":", lw=1.0, label=f"influence distance {1e3 * d['influence']:g} mm"
    )
    clr.axvline(t[k], color="0.8", lw=1.0, zorder=0)
    low = min(clr.get_ylim()[0], -5.0)
    clr.axhspan(low, 0.0, color="red", alpha=0.08, label="inside the ball")
    clr.set_ylim(low, None)
    clr.set(xlabel="time (s)", ylabel="clearance between the arm's capsules and the ball (mm)")
    clr.set_title("clearance over time", fontsize=10)
    clr.grid(True, alpha=0.3)
    _legend(clr, loc="lower left")
    fig.suptitle("Panda, a ball on the forearm's path: DLS goes through it, the QP's collision limit goes round")
    return fig  # type: ignore[no-any-return]


def _ellipse(centre: np.ndarray, M: np.ndarray, scale: float) -> np.ndarray:
    """(2, 100) points of the ellipse {centre + scale M^(1/2) u : |u| = 1}."""
    w, V = np.linalg.eigh(M)
    a = np.linspace(0, 2 * np.pi, 100)
    return centre[:, None] + scale * V @ (np.sqrt(np.maximum(w, 0.0))[:, None] * np.vstack([np.cos(a), np.sin(a)]))


def _planar(plt: Any, sc: Scenario) -> Figure:
    fig, (ax, sv) = plt.subplots(1, 2, figsize=(11.0, 5.4), layout="constrained", width_ratios=[1.2, 1.0])
    d = sc.data
    r = sc.runs["CLIK DLS"]
    c = COLORS["CLIK DLS"]
    scale = 0.1
    a = np.linspace(-0.25, 1.2, 100)
    ax.plot(d["reach"] * np.cos(a), d["reach"] * np.sin(a), color="0.6", lw=1, ls=":", label="edge of reach (3 m)")
    n = len(d["picks"])
    for i, (k, joints, M) in enumerate(zip(d["picks"], d["joints"], d["ellipses"], strict=True)):
        shade = str(0.75 - 0.6 * i / max(n - 1, 1))
        ax.plot(
            joints[:, 0],
            joints[:, 1],
            "-o",
            color=shade,
            lw=2.2,
            ms=4,
            label="arm (darker: later)" if i == n - 1 else None,
        )
        e = _ellipse(joints[-1], M, scale)
        ax.plot(e[0], e[1], color=c, lw=1.3, label=f"velocity ellipse of J_xy J_xy^T (x{scale:g})" if i == 0 else None)
        if i in (0, n - 1):
            # below and left of the last pose, clear of its ellipse and of the edge of reach, with a leader line
            offset = (-10, 12) if i == 0 else (-46, -34)
            ax.annotate(
                f"t = {r.log.t[k]:g} s",
                joints[-1],
                textcoords="offset points",
                xytext=offset,
                fontsize=8,
                bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.85},
                arrowprops=None if i == 0 else {"arrowstyle": "-", "color": "0.4", "lw": 0.8},
            )
    ax.plot(0.0, 0.0, "ks", ms=6)
    ax.plot(*r.log.desired[:, :2, 3].T, label="desired tip path", **DESIRED)
    ax.plot(*r.log.pose[:, :2, 3].T, color=c, lw=3.0, alpha=0.35, label="CLIK DLS tip path")
    ax.set(xlabel="x (m)", ylabel="y (m)", aspect="equal")
    ax.set_title("planar 3-link arm (1 m links) under 2-D position CLIK", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3)
    s = d["singular_values"]
    sv.plot(r.log.t, s[:, 0], color=c, lw=1.6, label="sigma_1 (long semi-axis)")
    sv.plot(r.log.t, s[:, 1], color=c, lw=1.6, ls="--", label="sigma_2 (short semi-axis)")
    for k in d["picks"]:
        sv.axvline(r.log.t[k], color="0.85", lw=0.8, zorder=0)
    sv.set(xlabel="time (s)", ylabel="singular value of J_xy (m/s per rad/s)", ylim=(0, None))
    m = sv.twinx()
    m.plot(r.log.t, d["manipulability"], color="black", lw=1.4, ls="-.", label="manipulability sigma_1 sigma_2")
    m.set(ylabel="manipulability sqrt(det J_xy J_xy^T)", ylim=(0, None))
    sv.set_title("the ellipse's semi-axes along the path (grey lines: the poses drawn)", fontsize=10)
    sv.grid(True, alpha=0.3)
    lines = sv.get_legend_handles_labels()
    more = m.get_legend_handles_labels()
    sv.legend(lines[0] + more[0], lines[1] + more[1], fontsize=8, loc="lower left")
    fig.suptitle("The velocity (manipulability) ellipse flattens as the arm stretches: speed along the arm is lost")
    return fig  # type: ignore[no-any-return]
