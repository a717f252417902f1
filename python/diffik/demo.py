"""``diffik demo``: the lecture notes' Cartesian-control scenarios on the built-in robots, with a table
and figures. Nothing is downloaded; every run is ``dk.control.track`` with one of the library's
controllers (there is no second control loop here).

1. The Panda follows a straight line through a wrist singularity: CLIK with the pseudo-inverse, DLS
   and adaptive damping, the Jacobian transpose law and the QP controller. The pseudo-inverse's rates
   spike; damped least squares keeps ``|q_dot| <= |v| / (2 lambda)``.
2. Resolved-rate control drifts off a circle; CLIK feeds the error back and does not.
3. A ball on the forearm's path: DLS goes through it, the QP with a collision limit goes round it.
4. The planar 3-link arm under 2-D position control, with its velocity ellipses along the path.
5. The singular values of the Panda's Jacobian along the line of 1: where the rates feel the singularity.

>>> from diffik import demo
>>> result = demo.run(quick=True, plots=False)          # doctest: +SKIP
>>> print(demo.table(result))                           # doctest: +SKIP

Figures need matplotlib (``pip install "diffik[demo]"``); without it the table is still printed.
"""

from __future__ import annotations

import pathlib
import signal
import sys
import textwrap
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _demo_figures, robots
from . import _demo_scenarios as sc

__all__ = ["Demo", "run", "table", "notes", "report", "command", "ROBOTS", "INSTALL_HINT"]

ROBOTS = sorted(sc.SETUPS)
INSTALL_HINT = 'figures need matplotlib: pip install "diffik[demo]"'


@dataclass
class Demo:
    """What :func:`run` did: the scenarios (in order), their time steps, the figures written."""

    robot: str
    quick: bool
    dt: dict[str, float]
    scenarios: dict[str, sc.Scenario]
    figures: list[tuple[pathlib.Path, str]] = field(default_factory=list)
    messages: list[str] = field(default_factory=list)
    seconds: float = 0.0


class _Progress:
    """A tqdm bar on stderr when tqdm is installed, else one line rewritten in place; silent when off or
    when stderr is not a terminal."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.done = total, 0
        self.enabled = enabled and sys.stderr.isatty()
        self.bar: Any = None
        if self.enabled:
            try:
                from tqdm import tqdm  # type: ignore[import-untyped,unused-ignore]
            except ImportError:
                tqdm = None
            if tqdm is not None:
                self.bar = tqdm(total=total, desc="diffik demo", unit="task", leave=False, file=sys.stderr)

    def tick(self, label: str) -> None:
        self.done += 1
        if self.bar is not None:
            self.bar.set_postfix_str(label, refresh=False)
            self.bar.update(1)
        elif self.enabled:
            sys.stderr.write(f"\rdiffik demo [{self.done}/{self.total}] {label:<48.48}")
            sys.stderr.flush()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            sys.stderr.write("\r" + " " * 72 + "\r")
            sys.stderr.flush()


class _Interrupt:
    """Ctrl-C during the demo: remembered and raised as KeyboardInterrupt at the next tick, so that it never
    lands inside matplotlib's callbacks (where Python would only print it); a second Ctrl-C raises at once."""

    def __init__(self) -> None:
        self.pending = False
        self.previous: Any = None
        if threading.current_thread() is threading.main_thread():
            self.previous = signal.signal(signal.SIGINT, self._handle)

    def _handle(self, signum: int, frame: Any) -> None:
        if self.pending:
            raise KeyboardInterrupt
        self.pending = True

    def check(self) -> None:
        if self.pending:
            raise KeyboardInterrupt

    def restore(self) -> None:
        if self.previous is not None:
            signal.signal(signal.SIGINT, self.previous)


RUNS = 11  # the track runs and analyses of the five scenarios (ticks of the progress bar)
FIGURES = 6


def run(
    out: str | pathlib.Path | None = "diffik-demo",
    robot: str = "panda",
    quick: bool = False,
    plots: bool = True,
    progress: bool = False,
) -> Demo:
    """Runs the five scenarios on the built-in ``robot`` and, with ``plots``, writes the figures into ``out``.

    ``quick`` doubles the time steps (0.01 s on the singular line, 0.02 s elsewhere; else 0.005 and
    0.01 s) and draws smaller figures. Without matplotlib the figures are skipped and ``messages`` says
    how to install it. ``progress`` shows a bar on stderr. Ctrl-C raises KeyboardInterrupt.
    """
    if robot not in sc.SETUPS:
        from ._errors import UnknownNameError

        raise UnknownNameError(f"the demo has no scenarios for robot '{robot}'; valid names: {', '.join(ROBOTS)}")
    t0 = time.perf_counter()
    model = robots.load(robot)
    setup = sc.SETUPS[robot]
    dt = {"singularity": 0.01, "other": 0.02} if quick else {"singularity": 0.005, "other": 0.01}
    messages: list[str] = []
    draw = plots and out is not None
    if draw and not _demo_figures.available():
        draw = False
        messages.append(INSTALL_HINT)
    bar = _Progress(RUNS + (FIGURES if draw else 0), progress)
    stop = _Interrupt()

    def tick(label: str) -> None:
        stop.check()
        bar.tick(label)

    try:
        scenarios = {
            "singularity": sc.singularity(model, setup, dt["singularity"], tick),
            "drift": sc.drift(model, setup, dt["other"], tick),
            "obstacle": sc.obstacle(model, setup, dt["other"], tick),
            "planar": sc.planar(dt["other"], tick),
        }
        demo = Demo(robot, quick, dt, scenarios, messages=messages)
        if draw:
            assert out is not None
            directory = pathlib.Path(out)
            directory.mkdir(parents=True, exist_ok=True)
            demo.figures = _demo_figures.draw_all(demo, directory, dpi=80 if quick else 110, tick=tick)
        stop.check()
    finally:
        stop.restore()
        bar.close()
    demo.seconds = time.perf_counter() - t0
    return demo


_COLUMNS = [
    ("max err", "mm"),
    ("RMS err", "mm"),
    ("final err", "mm"),
    ("max ori", "deg"),
    ("max rate", "rad/s"),
    ("min sigma", ""),
    ("collisions", "steps"),
    ("time/step", "us"),
]
_NUMBER = ["1", "2", "3", "4"]


def _cells(r: sc.Run) -> list[str]:
    s = r.summary
    ori = "-" if r.position_only else f"{np.rad2deg(s['max_orientation_error']):.2f}"
    collisions = "-" if r.collisions is None else f"{r.collisions}/{len(r.log)}"
    return [
        f"{1e3 * s['max_position_error']:.3f}",
        f"{1e3 * s['rms_position_error']:.3f}",
        f"{1e3 * r.log.position_error[-1]:.3f}",
        ori,
        f"{s['max_joint_rate']:.2f}",
        f"{s['min_sigma']:.2e}",
        collisions,
        f"{1e6 * s['seconds_per_step']:.1f}",
    ]


def table(demo: Demo) -> str:
    """The table of every run: errors (mm, deg), rates (rad/s), the smallest singular value met, steps
    inside the obstacle, controller time per step (us)."""
    method_width = 16
    widths = [max(len(c), len(u)) + 2 for c, u in _COLUMNS]
    head = " " * (method_width + 4) + "".join(f"{c:>{w}}" for (c, _), w in zip(_COLUMNS, widths, strict=True))
    unit = " " * (method_width + 4) + "".join(
        f"{f'({u})' if u else '':>{w}}" for (_, u), w in zip(_COLUMNS, widths, strict=True)
    )
    lines = [head, unit]
    for number, s in zip(_NUMBER, demo.scenarios.values(), strict=True):
        dt = demo.dt["singularity" if s.key == "singularity" else "other"]
        lines.append(f"{number}  {s.title}, dt {1e3 * dt:g} ms")
        if s.skipped:
            lines.append(f"    ({s.skipped})")
        for name, r in s.runs.items():
            cells = "".join(f"{c:>{w}}" for c, w in zip(_cells(r), widths, strict=True))
            lines.append(f"    {name:<{method_width}}{cells}")
    lines.append("5  singular values of J along the line of 1: no runs of their own (below, and demo_sigma.png)")
    return "\n".join(lines)


METHODS = (
    "CLIK: q_dot = J# (x_dot_d + K e), K = 10/s, J# = pinv, DLS (lambda 0.05) or adaptive DLS; RMRC: q_dot = J^+ x_dot_d "
    "(open loop); transpose: q_dot = alpha J^T (x_dot_d + K e); these have no speed limits. QP: dk.control.QP, the "
    "tip's pose and a light posture task, within the Panda's position and speed limits (and the ball's limit in 3). "
    "max rate: the fastest joint's rate (the notes below also speak of |q_dot|, the norm of all rates); errors are "
    "from the moving target."
)


def notes(demo: Demo) -> list[str]:
    """The table's claims in words, one line per scenario."""
    out = []
    line = demo.scenarios["singularity"]
    if line.runs:
        pinv, dls = line.runs["CLIK pinv"], line.runs["CLIK DLS"]
        k = int(np.argmax(pinv.rate_norm))
        ratio = float(np.max(dls.rate_norm / line.data["dls_bound"]))
        out.append(
            f"1  sigma_min = {line.data['sigma_singular']:.1e} at the singular pose; at t = {pinv.log.t[k]:.2f} s "
            f"(sigma_min {pinv.log.sigma_min[k]:.1e}) CLIK pinv's |q_dot| reaches {pinv.rate_norm[k]:.0f} rad/s; "
            f"CLIK DLS's stays within |v|/(2 lambda) at every step (at most {100 * ratio:.0f}% of it), "
            f"and pays in tracking error near the singularity"
        )
    if line.runs and "transpose" in line.runs:
        tr = line.runs["transpose"].log
        out.append(
            f"1  transpose: the line runs along the direction the arm loses, where J^T shrinks what it feeds back by "
            f"sigma_min (J^T u_min = sigma_min v_min): it falls behind by up to {1e3 * tr.position_error.max():.0f} mm "
            f"and the 2 s run ends {1e3 * tr.position_error[-1]:.0f} mm behind (no time to settle); near the "
            f"singularity its step alpha grows as 1/sigma_min^2 and the rates jump from step to step"
        )
    circle = demo.scenarios["drift"]
    if circle.runs:
        rr, clik = circle.runs["RMRC pinv"], circle.runs["CLIK pinv"]
        out.append(
            f"2  final drift: RMRC {1e3 * rr.log.position_error[-1]:.2f} mm, CLIK {1e3 * clik.log.position_error[-1]:.2f} mm: "
            "open loop, every Euler step cuts the curve's chord and the error stays; CLIK feeds it back"
        )
    ball = demo.scenarios["obstacle"]
    if ball.skipped:
        out.append(f"3  skipped: {ball.skipped}")
    elif ball.runs:
        dls, qp = ball.runs["CLIK DLS"], ball.runs["QP"]
        assert dls.clearance is not None and qp.clearance is not None
        out.append(
            f"3  clearance to the ball: QP at least {1e3 * qp.clearance.min():.1f} mm (safety distance "
            f"{1e3 * ball.data['safety']:.0f} mm); DLS down to {1e3 * dls.clearance.min():.1f} mm, inside the ball for "
            f"{dls.collisions} steps"
        )
    arm = demo.scenarios["planar"]
    if arm.runs:
        m, s = arm.data["manipulability"], arm.data["singular_values"]
        out.append(
            f"4  planar arm: manipulability {m[0]:.2f} -> {m[-1]:.2f}, sigma_min {s[0, -1]:.2f} -> {s[-1, -1]:.2f} "
            f"as the tip nears the edge of its {arm.data['reach']:g} m reach"
        )
    if line.runs:
        sv, w = line.data["singular_values"], line.data["manipulability"]
        j = int(np.argmin(sv[:, -1]))
        out.append(
            f"5  along the line of 1, sigma_min falls from {sv[0, -1]:.1e} to {sv[j, -1]:.1e} (t = {line.runs['CLIK pinv'].log.t[j]:.2f} s) "
            f"and the manipulability from {w[0]:.1e} to {w[j]:.1e}, while the other five singular values stay above "
            f"{sv[:, :-1].min():.2f}: one direction is lost"
        )
    return out


def report(demo: Demo) -> str:
    """The table, its legend and its notes as ``diffik demo`` prints them (and the README shows them)."""
    lines = [table(demo), "", textwrap.fill(METHODS, width=110), ""]
    lines += [textwrap.fill(line, width=110, subsequent_indent="   ") for line in notes(demo)]
    return "\n".join(lines)


def command(
    out: str | pathlib.Path = "diffik-demo", robot: str = "panda", quick: bool = False, plots: bool = True
) -> int:
    """``diffik demo``: runs, prints the table, the notes and one line per figure. Returns the exit status."""
    demo = run(out, robot=robot, quick=quick, plots=plots, progress=True)
    print(f"diffik demo: {robot} (built in, nothing downloaded){', quick' if quick else ''}")
    print()
    print(report(demo))
    for message in demo.messages:
        print(f"note: {message}")
    if demo.figures:
        print()
        for path, what in demo.figures:
            print(f"figure: {path}  {what}")
    print(f"\ndone in {demo.seconds:.2f} s")
    return 0
