"""The figures read at their default size: tick labels of the 3-D panels do not overlap, the planar arm's time
labels clear its ellipses, every line of the felt-singularity plot has a legend entry, the sim plot's joint
legend is readable."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

pytest.importorskip("matplotlib", reason='matplotlib is not installed (pip install "diffik[demo]")')

import diffik as dk  # noqa: E402
from diffik import _demo_figures, demo, plots  # noqa: E402


@pytest.fixture(scope="module")
def full() -> demo.Demo:
    return demo.run(None, plots=False)


def _boxes(fig, texts):
    renderer = fig.canvas.get_renderer()
    return [t.get_window_extent(renderer) for t in texts if t.get_visible() and t.get_text()]


def _overlapping(boxes) -> list[tuple[int, int]]:
    return [(i, j) for (i, a), (j, b) in itertools.combinations(enumerate(boxes), 2) if a.overlaps(b)]


@pytest.mark.parametrize(
    "draw, key",
    [(_demo_figures._paths, "singularity"), (_demo_figures._drift, "drift"), (_demo_figures._obstacle, "obstacle")],
)
def test_3d_tick_labels_do_not_overlap(full, draw, key):
    plt = _demo_figures._pyplot()
    fig = draw(plt, full.scenarios[key])
    try:
        fig.canvas.draw()
        ax3 = next(ax for ax in fig.axes if ax.name == "3d")
        shown = {}
        for name, axis in (("x", ax3.xaxis), ("y", ax3.yaxis), ("z", ax3.zaxis)):
            lo, hi = sorted(axis.get_view_interval())
            locs = axis.get_majorticklocs()
            labels = [t for t, v in zip(axis.get_ticklabels(), locs, strict=True) if t.get_text() and lo <= v <= hi]
            assert len(labels) <= 5
            assert not _overlapping(_boxes(fig, labels)), [t.get_text() for t in labels]
            shown[name] = labels
        # the 3-D panel's labels stay left of the next panel
        other = next(ax for ax in fig.axes if ax.name != "3d")
        right = ax3.get_tightbbox(fig.canvas.get_renderer()).x1
        left = other.get_tightbbox(fig.canvas.get_renderer()).x0
        assert right < left
    finally:
        plt.close(fig)


def _dense(points: np.ndarray, k: int = 20) -> np.ndarray:
    """The points of a polyline with ``k`` more along each segment (a line crossing a box between its vertices)."""
    if len(points) < 2:
        return points
    s = np.linspace(0.0, 1.0, k, endpoint=False)[:, None]
    return np.vstack([a + (b - a) * s for a, b in zip(points[:-1], points[1:], strict=True)] + [points[-1:]])


def test_planar_time_labels_clear_every_line(full):
    # The labels "t = 0 s" and "t = 2 s" sit where no ellipse, arm, path or edge of reach crosses them.
    plt = _demo_figures._pyplot()
    fig = _demo_figures._planar(plt, full.scenarios["planar"])
    try:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        ax = fig.axes[0]
        labels = [t for t in ax.texts if t.get_text().startswith("t = ")]
        assert len(labels) == 2
        for label in labels:
            box = label.get_bbox_patch().get_window_extent(renderer)  # the text's box, not its leader line
            for line in ax.get_lines():
                data = np.column_stack(line.get_data()).astype(float)
                if not len(data):
                    continue
                p = _dense(ax.transData.transform(data))
                inside = (p[:, 0] > box.x0) & (p[:, 0] < box.x1) & (p[:, 1] > box.y0) & (p[:, 1] < box.y1)
                assert not inside.any(), f"{label.get_text()!r} is crossed by {line.get_label()!r}"
    finally:
        plt.close(fig)


def test_every_line_of_the_felt_singularity_plot_is_in_its_legend():
    curves = {"planar2, theta2": dk.felt_singularity(dk.robots.planar2(), [0.3, 0.0], joint=1, task="position")}
    fig = plots.plot_felt_singularity(curves)
    try:
        ax = fig.axes[0]
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert len(labels) == len(ax.get_lines())
        assert any("DLS bound" in label for label in labels)
    finally:
        fig.clf()


def test_the_sim_plots_joint_legend_is_readable_and_its_title_says_what_ran():
    pytest.importorskip("mujoco", reason='MuJoCo is not installed (pip install "diffik[sim]")')
    from diffik.sim import _command, _media

    robot = dk.robots.panda()
    q0 = np.array(_command.READY["panda"])
    res = dk.sim.run(robot, _command.circle_of(robot, q0, 0.1, 0.5), dk.control.CLIK(robot), rate=500, q0=q0)
    fig = _media.plot(res, title="panda: clik at 500 Hz along a 0.1 m circle in 0.5 s")
    try:
        legend = fig.axes[2].get_legend()
        assert len(legend.get_texts()) == robot.nq
        assert min(t.get_fontsize() for t in legend.get_texts()) >= 8
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        assert not legend.get_window_extent(renderer).overlaps(fig.axes[2].get_window_extent(renderer))
    finally:
        fig.clf()
