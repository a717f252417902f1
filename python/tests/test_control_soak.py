"""A soak of the control layer's guarantees (docs/control.md, "What is guaranteed" and "What the MPC
guarantees"): the scenarios of ``benchmarks/soak.py`` — random targets in and out of reach, fixed or
along a line, balls and a box moving through the workspace, starts outside the joint limits and in
collision — stepped for ``DIFFIK_TEST_CASES`` times a few dozen steps per controller from the fixed seed
``DIFFIK_TEST_SEED``, every step checked at the Euler-integrated next configuration:

- QP (default limits), QP with an ``AccelerationLimit``, QP with a ``CollisionLimit``, MPC (position,
  speed, acceleration limits), MPC with a ``CollisionLimit``: a joint inside its limits stays inside, a
  joint outside is back within ``distance / v_max + 2 dt`` and stays inside;
- every controller: ``|q_dot_i| <= v_i`` (TaskPriority, whose speed limit is one uniform scale, to
  ``1e-12`` relative), no NaN in any field of the result (nor in the MPC's plan);
- with an ``AccelerationLimit``: ``|q_dot - q_dot_prev| <= a dt`` for every joint that the step neither
  lists as ``("acceleration", j)`` nor reports ``"infeasible"``; and apart, that a joint over it is both
  listed and on an ``"infeasible"`` step, the one case the docs let it give way;
- QP with a ``CollisionLimit``: on every step not ``"infeasible"``, each pair clear of ``d_s`` ends
  ``>= d_s - 1e-7`` at the true distance of the next configuration, and each pair within the influence
  distance keeps the damper's promise ``d - dt xi (d - d_s) / (d_i - d_s)
  - 1e-7``, which for a pair inside ``d_s`` means moving out.
  The MPC's collision rows are linearised and not corrected to the true distance: its docs promise no
  clearance, so none is checked (its smallest clearance is printed by the soak script);
- the resident set size after the run within 4 MB of the one after a warm-up (a fifth of the steps).

``python benchmarks/soak.py --steps 1000000`` runs the same for a million steps (docs/reliability.md).
"""

from __future__ import annotations

import pytest
from conftest import CASES, SEED
from soak import SCENARIOS, Soak  # benchmarks/, on sys.path through conftest

#: Steps per scenario per DIFFIK_TEST_CASES (CI: 200 cases, a few seconds per scenario on one core).
STEPS_PER_CASE = {"qp": 50, "qp_acceleration": 50, "qp_collision": 25, "priority": 50, "mpc": 10, "mpc_collision": 5}
RSS_GROWTH_MB = 4.0

#: Every kind of check (benchmarks/soak.py, ``Stats.violate``).
KINDS = [
    "nan",
    "position",
    "speed",
    "acceleration",
    "acceleration_status",
    "acceleration_unlisted",
    "clearance_safety",
    "clearance_promise",
]


@pytest.fixture(scope="module")
def soaked():
    cache: dict[str, object] = {}

    def get(name: str):
        if name not in cache:
            steps = max(50, CASES * STEPS_PER_CASE[name])
            cache[name] = Soak(SCENARIOS[name], SEED).run(steps, warmup=steps // 5)
        return cache[name]

    return get


def _assert_none(stats, kind: str) -> None:
    found = stats.of_kind(kind)
    assert not found, f"{stats.violation_count[kind]} {kind} violations, the first:\n" + "\n".join(found[:10])


@pytest.mark.parametrize("name", sorted(STEPS_PER_CASE))
def test_every_step_keeps_the_stated_guarantees(soaked, name):
    stats = soaked(name)
    for kind in KINDS:
        _assert_none(stats, kind)
    assert stats.nans == 0


@pytest.mark.parametrize("name", sorted(STEPS_PER_CASE))
def test_memory_stays_flat(soaked, name):
    stats = soaked(name)
    assert stats.rss_growth_mb <= RSS_GROWTH_MB, (
        f"{name}: RSS grew {stats.rss_growth_mb:.1f} MB over {stats.steps} steps after the warm-up"
    )


@pytest.mark.parametrize("name", sorted(STEPS_PER_CASE))
def test_the_soak_reaches_the_hard_cases(soaked, name):
    """Not vacuous: joints started outside came back, the collision scenes came within the influence
    distance, the acceleration limits bound somewhere."""
    stats = soaked(name)
    scenario = SCENARIOS[name]
    if scenario.position:
        assert stats.returned > 0, "no joint started outside its limits and came back"
    if scenario.collision == "qp":
        assert stats.near_pairs > 0, "no pair came within the influence distance"
    if scenario.acceleration:
        assert stats.acceleration_bound > 0, "no joint reached its acceleration limit"
    assert stats.worst_speed_ratio > 0.99, "the speed limits never bound"
