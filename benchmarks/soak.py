"""Soak of the control layer: random targets in and out of reach, moving obstacles, starts outside the
joint limits and in collision, stepped for a long time while every step is checked against what
docs/control.md says the controller guarantees.

Per step, at the next configuration ``q + dt q_dot`` (Euler):

- positions (QP and MPC, which have position limits): a joint inside its limits stays inside; a joint
  outside (a start or a disturbance) is back inside within ``distance / v_max + 2 dt`` and stays inside;
- speeds: ``|q_dot_i| <= v_i`` (exactly for the QP and the MPC; to ``1e-12`` relative for
  TaskPriority, whose limit is one uniform scale);
- accelerations (with an ``AccelerationLimit``): ``|q_dot - q_dot_prev| <= a dt`` (to ``1e-12``
  relative) for a joint neither listed as ``("acceleration", j)`` in ``active`` nor on an ``"infeasible"``
  step ("acceleration"); the docs let it give way only where both hold, so a joint over it on a step that
  lists it without reporting ``"infeasible"`` ("acceleration_status"), or reports ``"infeasible"`` without
  listing it ("acceleration_unlisted"), is counted apart;
- clearance, QP with a ``CollisionLimit``: on every step that is not ``"infeasible"``, every pair clear
  of ``d_s`` at ``q`` ends ``>= d_s - 1e-7`` ("clearance_safety"), and every pair within the influence
  distance ``d_i`` at ``q`` keeps the damper's promise ``d_next >= d - dt xi (d - d_s) / (d_i - d_s) - 1e-7``
  ("clearance_promise"; for a pair inside ``d_s``: it moves out), by an independent query of the controller's collision model at the new
  configuration with the obstacles where the controller saw them. The MPC's collision rows are
  linearised and not corrected to the true distance (docs: no guarantee on the true clearance), so for
  it the clearance is measured and reported, not checked;
- no NaN in any field of the result (and of the MPC's plan);
- memory: the resident set size (``/proc/self/statm``) after the run against after a warm-up.

Usage::

    python benchmarks/soak.py --steps 1000000 --seed 0
    python benchmarks/soak.py --steps 100000 --controllers qp,mpc_collision

Ctrl-C stops the run and prints the table of the steps done. ``python/tests/test_control_soak.py``
runs the same scenarios for a few thousand steps in the test suite.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import time
from collections.abc import Callable

import numpy as np

import diffik as dk

C = dk.control
DT = 0.01
#: The collision limit's parameters (docs/control.md): influence d_i, safety d_s, gain xi (m, m, m/s).
INFLUENCE, SAFETY, XI = 0.1, 0.02, 0.5
#: The tolerance of the QP's promise on the true distance (docs/control.md, "What is guaranteed").
PROMISE = 1e-7
#: Relative tolerance of the acceleration limit and of TaskPriority's uniform speed scale.
RELATIVE = 1e-12
ACCELERATION = 10.0  # rad/s^2
BALLS = (0.05, 0.08)  # radii of the two moving balls (m)
BOX = (0.04, 0.06, 0.1)  # half extents of the moving box (m)
FAR = np.array([5.0, 5.0, 5.0])  # where an obstacle out of play is parked


def rss_bytes() -> int:
    """The process's resident set size (bytes), from /proc/self/statm (0 where there is none)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):  # pragma: no cover - not Linux
        return 0


@dataclasses.dataclass
class Scenario:
    """A controller family and what its docs guarantee."""

    name: str
    make: Callable[[dk.Model, dk.collision.CollisionModel], C.Controller]
    position: bool  # has position limits (the QP and the MPC)
    acceleration: bool  # has an AccelerationLimit of ACCELERATION
    collision: str | None  # None, "qp" (checked) or "mpc" (measured)
    episode: int  # steps per episode (new start, new target, new obstacles)
    weight: int  # relative cost of a step, to split a step budget between scenarios
    speed_tolerance: float = 0.0


def _limits(acc: bool, cm=None) -> list:
    out = [C.PositionLimit(), C.VelocityLimit()]
    if acc:
        out.append(C.AccelerationLimit(np.full(7, ACCELERATION)))
    if cm is not None:
        out.append(C.CollisionLimit(cm, INFLUENCE, SAFETY, XI))
    return out


SCENARIOS = {
    s.name: s
    for s in [
        Scenario("qp", lambda r, cm: C.QP(r), True, False, None, 100, 1),
        Scenario("qp_acceleration", lambda r, cm: C.QP(r, limits=_limits(True)), True, True, None, 100, 1),
        Scenario("qp_collision", lambda r, cm: C.QP(r, limits=_limits(False, cm)), True, False, "qp", 100, 2),
        Scenario(
            "priority",
            lambda r, cm: C.TaskPriority(
                r,
                [C.FrameTask("panda_link8", 1.0, 1.0), C.FrameTask("panda_link4", 1.0, 0.0)],
            ),
            False,
            False,
            None,
            100,
            1,
            RELATIVE,
        ),
        Scenario("mpc", lambda r, cm: C.MPC(r, limits=_limits(True), horizon=10, dt=DT), True, True, None, 50, 8),
        Scenario(
            "mpc_collision",
            lambda r, cm: C.MPC(r, limits=_limits(True, cm), horizon=10, dt=DT, clearance_cost=0.1),
            True,
            True,
            "mpc",
            50,
            16,
        ),
    ]
}


@dataclasses.dataclass
class Stats:
    """What one scenario's run measured; ``violations`` holds the first messages (``violation_count`` all)."""

    name: str
    steps: int = 0
    worst_position_excess: float = 0.0  # rad beyond a limit where the guarantee says inside
    worst_outside_excess: float = 0.0  # rad beyond a limit of a joint still returning (informative)
    worst_speed_ratio: float = 0.0  # max |q_dot_i| / v_i
    acceleration_broken_ok: int = 0  # joints over the acceleration limit on steps it must hold
    acceleration_given_way: int = 0  # joints over it where the docs let it give way (listed, infeasible)
    acceleration_half_reported: int = 0  # over it, listed on a step not "infeasible", or unlisted on one
    smallest_clearance: float = math.inf  # smallest true distance at a next configuration (m)
    clearance_below_safety: int = 0  # pair-steps from >= d_s to below d_s - 1e-7 on steps it must hold
    clearance_below_promise: int = 0  # pair-steps below the damper's promise on steps it must hold
    worst_promise_shortfall: float = 0.0  # m below the damper's promise, on steps it must hold
    clearance_infeasible_below: int = 0  # pair-steps below d_s on infeasible steps (allowed)
    nans: int = 0
    statuses: dict = dataclasses.field(default_factory=dict)
    rss_warm: int = 0
    rss_end: int = 0
    seconds: float = 0.0
    acceleration_bound: int = 0  # steps with a joint at its acceleration limit
    returned: int = 0  # joints brought back inside from outside
    near_pairs: int = 0  # pair-steps within the influence distance (QP with a collision limit)
    violations: list = dataclasses.field(default_factory=list)  # (kind, message), the first 20 of each kind
    violation_count: dict = dataclasses.field(default_factory=dict)  # kind -> count

    @property
    def rss_growth_mb(self) -> float:
        return (self.rss_end - self.rss_warm) / 2**20

    def violate(self, kind: str, message: str) -> None:
        """Records a broken guarantee; ``kind``: "nan", "speed", "acceleration", "acceleration_status",
        "acceleration_unlisted", "position",
        "clearance_safety" (a pair clear of d_s ends inside), "clearance_promise" (the damper's promise)."""
        self.violation_count[kind] = self.violation_count.get(kind, 0) + 1
        if self.violation_count[kind] <= 20:
            self.violations.append((kind, message))

    def of_kind(self, kind: str) -> list[str]:
        return [m for k, m in self.violations if k == kind]


def _has_nan(result, controller, mpc: bool) -> bool:
    fields = [
        result.q_dot,
        result.error,
        result.pose,
        result.position_error,
        result.orientation_error,
        result.sigma_min,
        result.manipulability,
        result.scale,
        result.damping,
        controller.min_distance,
    ]
    if mpc:
        fields.extend(controller.plan[:3])
    return any(np.isnan(np.asarray(f, dtype=float)).any() for f in fields)


class Soak:
    """One scenario, stepped episode after episode from a seeded generator."""

    def __init__(self, scenario: Scenario, seed: int):
        self.s = scenario
        self.rng = np.random.default_rng([seed, sorted(SCENARIOS).index(scenario.name)])
        self.robot = dk.robots.panda()
        r = self.robot
        self.lo, self.hi, self.vmax = np.asarray(r.lower), np.asarray(r.upper), np.asarray(r.velocity_limit)
        self.cm = None
        self.obstacles: dict[str, np.ndarray] = {}
        if scenario.collision:
            self.cm = dk.collision.CollisionModel.builtin(r)
            for i, radius in enumerate(BALLS):
                self.cm.add_obstacle(f"ball{i}", dk.collision.Sphere(radius), self._at(FAR + i))
            self.cm.add_obstacle("box", dk.collision.Box(list(BOX)), self._at(FAR - 1))
            self.obstacles = {name: np.zeros(3) for name in self.cm.obstacle_names}
        self.controller = scenario.make(r, self.cm)
        self.stats = Stats(scenario.name)
        self.q = r.neutral().copy()
        self.prev = np.zeros(r.nq)
        self.deadline = np.full(r.nq, -1.0)  # time by which a joint outside must be back (-1: inside)
        self.t = 0.0
        self.k = 0  # step within the episode
        self.poses: dict[str, np.ndarray] = {}

    @staticmethod
    def _at(p) -> np.ndarray:
        P = np.eye(4)
        P[:3, 3] = p
        return P

    # -- episodes ---------------------------------------------------------------------------------------

    def _new_episode(self) -> None:
        rng, r = self.rng, self.robot
        q = r.random_configurations(1, seed=int(rng.integers(2**32)))[0]
        start = rng.choice(["inside", "inside", "outside", "collision"] if self.cm else ["inside", "outside"])
        if start == "outside":
            for j in rng.choice(r.nq, size=int(rng.integers(1, 4)), replace=False):
                beyond = rng.uniform(1e-9, 0.15)
                q[j] = self.hi[j] + beyond if rng.random() < 0.5 else self.lo[j] - beyond
        self.q = q
        inside = (q >= self.lo) & (q <= self.hi)
        distance = np.maximum(self.lo - q, q - self.hi)
        self.deadline = np.where(inside, -1.0, self.t + distance / self.vmax + 2 * DT)
        # the target: a reachable pose, or one pushed out of reach; fixed or along a line from the start
        goal = r.fk(r.random_configurations(1, seed=int(rng.integers(2**32)))[0])
        if rng.random() < 0.5:
            goal[:3, 3] += rng.normal(size=3) * rng.choice([0.3, 1.0, 2.0])
        self.path = None
        if rng.random() < 0.4:
            self.path = dk.Trajectory.line(r.fk(q), goal, duration=float(rng.uniform(0.2, 1.5)))
        self.goal = goal
        self.t0 = self.t
        if self.cm is not None:
            frames = r.frame_names[2:]
            for name in self.obstacles:
                if rng.random() < 0.25:
                    centre = FAR + rng.normal(size=3)
                    velocity = np.zeros(3)
                else:
                    at = r.fk(q, frames[int(rng.integers(len(frames)))])[:3, 3]
                    reach = 0.0 if start == "collision" and name == "ball0" else rng.uniform(0.05, 0.35)
                    centre = at + reach * _unit(rng)
                    velocity = rng.normal(size=3) * rng.choice([0.0, 0.1, 0.3])
                self.poses[name] = self._at(centre)
                self.obstacles[name] = velocity
                self._move(name)
                if self.s.collision == "mpc":
                    self.controller.set_obstacle_velocity(name, velocity)
        self.k = 0

    def _move(self, name: str) -> None:
        self.cm.set_obstacle_pose(name, self.poses[name])
        self.controller.set_obstacle_pose(name, self.poses[name])

    def _target(self):
        if self.path is None:
            return self.goal, np.zeros(6)
        pose, twist, _ = self.path.sample(self.t - self.t0)
        return pose, twist

    # -- one step -----------------------------------------------------------------------------------------

    def step(self) -> None:
        s, st = self.s, self.stats
        if self.k == 0 or self.k >= s.episode:
            self._new_episode()
        if self.cm is not None and self.k > 0:
            for name, v in self.obstacles.items():
                if v.any():
                    self.poses[name][:3, 3] += DT * v
                    self._move(name)
        q = self.q
        before = self.cm.distances(q) if s.collision == "qp" else None
        pose, twist = self._target()
        result = self.controller.solve(q, pose, twist, dt=DT)
        status = result.status
        st.statuses[status] = st.statuses.get(status, 0) + 1
        where = f"{s.name} step {st.steps} (episode step {self.k}, {status})"
        if _has_nan(result, self.controller, isinstance(self.controller, C.MPC)):
            st.nans += 1
            st.violate("nan", f"{where}: NaN in the result")
        q_dot = np.asarray(result.q_dot, dtype=float)
        q_next = q + DT * q_dot
        with np.errstate(invalid="ignore"):
            # speeds
            ratio = float(np.max(np.abs(q_dot) / self.vmax))
            st.worst_speed_ratio = max(st.worst_speed_ratio, ratio)
            if not ratio <= 1.0 + s.speed_tolerance:
                st.violate("speed", f"{where}: speed {ratio:.17g} of the limit")
            # accelerations
            if s.acceleration:
                change = np.abs(q_dot - self.prev)
                st.acceleration_bound += int(bool(np.any(change >= 0.999 * ACCELERATION * DT)))
                over = change > ACCELERATION * DT * (1 + RELATIVE)
                if over.any():
                    listed = {j for kind, j in result.active if kind == "acceleration"}
                    for j in np.flatnonzero(over):
                        if status == "infeasible" and j in listed:
                            st.acceleration_given_way += 1
                            continue
                        if status != "infeasible" and j not in listed:
                            kind = "acceleration"  # neither listed nor reported: must hold
                            st.acceleration_broken_ok += 1
                        else:
                            kind = "acceleration_unlisted" if status == "infeasible" else "acceleration_status"
                            st.acceleration_half_reported += 1
                        a = (q_dot[j] - self.prev[j]) / DT
                        st.violate(kind, f"{where}: joint {j + 1} acceleration {a:.6g} rad/s^2, active {result.active}")
            # positions
            if s.position:
                excess = np.maximum(self.lo - q_next, q_next - self.hi)
                must = (self.deadline < 0) | (self.t + DT > self.deadline + 1e-9)
                bad = must & (excess > 0)
                if must.any():
                    st.worst_position_excess = max(st.worst_position_excess, float(np.max(excess[must], initial=0)))
                if (~must).any():
                    st.worst_outside_excess = max(st.worst_outside_excess, float(np.max(excess[~must])))
                for j in np.flatnonzero(bad):
                    why = "left its limit" if self.deadline[j] < 0 else "not back in time"
                    st.violate(
                        "position",
                        f"{where}: joint {j + 1} {why}: {q_next[j]:.17g} not in [{self.lo[j]}, {self.hi[j]}]",
                    )
                back = (self.deadline >= 0) & (excess <= 0)
                st.returned += int(np.count_nonzero(back))
                self.deadline[back] = -1.0
        # clearance
        if self.cm is not None:
            after = self.cm.distances(q_next)
            d_next = np.asarray(after.distance)
            st.smallest_clearance = min(st.smallest_clearance, float(np.min(d_next, initial=math.inf)))
            if before is not None:
                d = np.asarray(before.distance)
                near = before.computed & (d <= INFLUENCE)
                st.near_pairs += int(np.count_nonzero(near))
                clear = d >= SAFETY  # a pair not computed is farther than the query's distance, so clear
                promise = np.where(near, d - DT * XI * (d - SAFETY) / (INFLUENCE - SAFETY), -math.inf)
                below_safety = clear & (d_next < SAFETY - PROMISE)
                below_promise = d_next < promise - PROMISE
                if status == "infeasible":
                    st.clearance_infeasible_below += int(np.count_nonzero(below_safety))
                else:
                    st.clearance_below_safety += int(np.count_nonzero(below_safety))
                    st.clearance_below_promise += int(np.count_nonzero(below_promise))
                    if below_promise.any():
                        short = float(np.max((promise - d_next)[below_promise]))
                        st.worst_promise_shortfall = max(st.worst_promise_shortfall, short)
                    for kind, broken, bound in (
                        ("clearance_safety", below_safety, np.full_like(d, SAFETY)),
                        ("clearance_promise", below_promise, promise),
                    ):
                        for p in np.flatnonzero(broken)[:3]:
                            st.violate(
                                kind,
                                f"{where}: pair {before.names[p]} from {d[p]:.9f} m to {d_next[p]:.9f} m "
                                f"(promised >= {bound[p]:.9f} m - 1e-7)",
                            )
        self.prev = q_dot
        self.q = q_next
        self.t += DT
        self.k += 1
        st.steps += 1

    def run(self, steps: int, warmup: int, progress: Callable[[int], None] | None = None) -> Stats:
        """``steps`` steps; the RSS is read after the first ``warmup`` and at the end."""
        start = time.perf_counter()
        try:
            for i in range(steps):
                if i == warmup:
                    self.stats.rss_warm = rss_bytes()
                self.step()
                if progress is not None:
                    progress(1)
        finally:
            self.stats.rss_end = rss_bytes()
            if self.stats.rss_warm == 0:
                self.stats.rss_warm = self.stats.rss_end
            self.stats.seconds += time.perf_counter() - start
        return self.stats


def _unit(rng) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def split(total: int, names: list[str]) -> dict[str, int]:
    """Steps per scenario: ``total`` shared so that each scenario gets about the same time."""
    inverse = {n: 1.0 / SCENARIOS[n].weight for n in names}
    norm = sum(inverse.values())
    return {n: max(1, int(round(total * w / norm))) for n, w in inverse.items()}


def table(stats: list[Stats]) -> str:
    head = (
        "| controller | steps | worst position excess (rad) | worst speed ratio | accelerations broken: unlisted "
        "on steps not infeasible / listed or infeasible, not both (both: allowed) | smallest clearance (m) | clear pairs ending below "
        "d_s (on infeasible steps) / below the damper's promise | NaNs | RSS growth (MB) | statuses | s |"
    )
    rows = [head, "|" + "---|" * 11]
    for s in stats:
        clearance = f"{s.smallest_clearance:.4f}" if math.isfinite(s.smallest_clearance) else "-"
        promise = (
            f"{s.clearance_below_safety} ({s.clearance_infeasible_below}) / {s.clearance_below_promise} "
            f"(worst {s.worst_promise_shortfall:.2g} m)"
            if SCENARIOS[s.name].collision == "qp"
            else "-"
        )
        acc = (
            f"{s.acceleration_broken_ok} / {s.acceleration_half_reported} ({s.acceleration_given_way})"
            if SCENARIOS[s.name].acceleration
            else "-"
        )
        position = f"{s.worst_position_excess:.3g}" if SCENARIOS[s.name].position else "- (none promised)"
        statuses = ", ".join(f"{k} {v}" for k, v in sorted(s.statuses.items()))
        rows.append(
            f"| {s.name} | {s.steps} | {position} | {s.worst_speed_ratio:.15g} | {acc} | {clearance} | {promise} | "
            f"{s.nans} | {s.rss_growth_mb:+.1f} | {statuses} | {s.seconds:.0f} |"
        )
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=1_000_000, help="steps in total, over all controllers")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--controllers", default=",".join(SCENARIOS), help="comma-separated: " + ", ".join(SCENARIOS))
    parser.add_argument("--warmup", type=float, default=0.05, help="share of each run before the first RSS reading")
    args = parser.parse_args(argv)
    names = [n.strip() for n in args.controllers.split(",") if n.strip()]
    unknown = [n for n in names if n not in SCENARIOS]
    if unknown or args.steps < 1:
        parser.error(
            f"unknown controllers {unknown}; choose from {', '.join(SCENARIOS)}" if unknown else "--steps >= 1"
        )
    budget = split(args.steps, names)
    try:
        from tqdm import tqdm  # type: ignore[import-untyped]
    except ImportError:
        tqdm = None
    bar = tqdm(total=sum(budget.values()), unit="step", smoothing=0.05) if tqdm is not None else None
    done: list[Stats] = []
    interrupted = False
    soak = None
    try:
        for name in names:
            if bar is not None:
                bar.set_description(name)
            soak = Soak(SCENARIOS[name], args.seed)
            soak.run(budget[name], max(1, int(args.warmup * budget[name])), bar.update if bar is not None else None)
            done.append(soak.stats)
            soak = None
    except KeyboardInterrupt:
        interrupted = True
        if soak is not None and soak.stats.steps:
            done.append(soak.stats)
    finally:
        if bar is not None:
            bar.close()
    print(f"\n{'interrupted: ' if interrupted else ''}seed {args.seed}, {sum(s.steps for s in done)} steps\n")
    print(table(done))
    failures = [(s.name, k, m) for s in done for k, m in s.violations]
    if failures:
        counts = ", ".join(f"{s.name} {k} {c}" for s in done for k, c in sorted(s.violation_count.items()))
        print(f"\nviolations: {counts}; the first ones:")
        for _, _, m in failures[:60]:
            print("  " + m)
    return 130 if interrupted else (1 if failures else 0)


if __name__ == "__main__":
    sys.exit(main())
