"""Singularity analysis from Python: reports, batches, kinds and names, the search, the felt singularity."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import CASES, SEED

import diffik as dk


def wrapped(x):
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


def test_planar2_regular_closed_forms(rng):
    l1, l2 = 1.0, 0.7
    arm = dk.robots.planar2(l1, l2)
    for _ in range(CASES):
        q = np.array([rng.uniform(-3, 3), rng.uniform(0.2, 2.9)])
        rep = dk.analyze(arm, q, task="position")
        assert rep.rows == [0, 1]
        assert rep.rank == 2 and rep.kind == "regular"
        assert rep.manipulability == pytest.approx(l1 * l2 * abs(math.sin(q[1])), abs=1e-12)
        s = rep.singular_values
        assert rep.condition_number == pytest.approx(s[0] / s[1])
        assert rep.lost_directions.shape == (3, 0)
        assert rep.dependent_joints.shape == (2, 0)


def test_planar2_stretched_explains_the_lost_direction():
    arm = dk.robots.planar2()
    rep = dk.analyze(arm, [0.3, 0.0], task="position")
    assert rep.kind == "boundary" and rep.posture == "stretched" and rep.name == "elbow"
    assert rep.rank == 1 and rep.singular and rep.condition_number == math.inf
    u = rep.lost_directions[:, 0]
    assert abs(u @ [math.cos(0.3), math.sin(0.3), 0.0]) == pytest.approx(1.0)
    J = arm.jacobian([0.3, 0.0])[:2]
    assert np.linalg.norm(J @ rep.dependent_joints[:, 0]) < 1e-12
    text = rep.explain()
    assert "cannot move along the arm" in text and "stretched" in text


def test_planar2_folded():
    rep = dk.analyze(dk.robots.planar2(1.0, 0.6), [0.1, np.pi], task="position")
    assert rep.kind == "boundary" and rep.posture == "folded"
    # with l1 = l2 the folded tip is on the base, inside the reachable disc
    rep = dk.analyze(dk.robots.planar2(1.0, 1.0), [0.1, np.pi], task="position")
    assert rep.singular and rep.kind == "internal"


def test_spherical_wrist_says_the_roll_axes_are_aligned():
    wrist = dk.robots.spherical_wrist()
    rep = dk.analyze(wrist, [0.3, 0.0, -0.8])
    assert rep.kind == "internal" and rep.name == "wrist" and rep.singular
    assert [a[:2] for a in rep.aligned_axes] == [(0, 2)]
    text = rep.explain()
    assert "1st and 3rd joint axes" in text and "aligned" in text
    assert "joint4" in text and "joint6" in text
    assert "first and third roll axes" in text
    v = rep.dependent_joints[:, 0]
    assert abs(v[0] + v[2]) < 1e-12 and abs(v[1]) < 1e-12
    # det J_rot = -sin(theta5)
    for t5 in np.linspace(0.1, 3.0, 7):
        assert dk.analyze(wrist, [0.2, t5, 0.4]).manipulability == pytest.approx(abs(math.sin(t5)))


def test_puma_kinds():
    puma = dk.robots.puma560()
    rep = dk.analyze(puma, [0.1, 0.4, 0.3, 0.2, 0.0, 0.1])
    assert rep.name == "wrist" and rep.kind == "internal"
    t3 = -math.atan2(0.4318, 0.0203)  # stretched elbow
    rep = dk.analyze(puma, [0.3, 0.5, t3, 0.2, 0.7, -0.4])
    assert rep.name == "elbow" and rep.kind == "boundary" and rep.posture == "stretched"


def test_parts_and_ellipsoids_match_numpy():
    panda = dk.robots.panda()
    Q = panda.random_configurations(CASES, seed=SEED)
    for q in Q:
        rep = dk.analyze(panda, q)
        J = panda.jacobian(q)
        np.testing.assert_allclose(rep.singular_values, np.linalg.svd(J, compute_uv=False), atol=1e-10)
        assert rep.manipulability == pytest.approx(math.sqrt(np.linalg.det(J @ J.T)), rel=1e-8)
        np.testing.assert_allclose(
            rep.translational["singular_values"], np.linalg.svd(J[:3], compute_uv=False), atol=1e-10
        )
        np.testing.assert_allclose(
            rep.rotational["singular_values"], np.linalg.svd(J[3:], compute_uv=False), atol=1e-10
        )
        axes, lengths = rep.velocity_ellipsoid
        faxes, flengths = rep.force_ellipsoid
        np.testing.assert_allclose(axes.T @ axes, np.eye(6), atol=1e-9)
        np.testing.assert_allclose(lengths * flengths, 1.0)
        np.testing.assert_allclose(J @ J.T @ axes, axes * lengths**2, atol=1e-9)


def test_batch_report_has_a_leading_axis():
    puma = dk.robots.puma560()
    Q = puma.random_configurations(40, seed=SEED)
    Q[3, 4] = 0.0  # one wrist singularity
    b = dk.analyze(puma, Q, task="full")
    assert isinstance(b, dk.BatchReport) and len(b) == 40
    assert b.q.shape == (40, 6) and b.singular_values.shape == (40, 6)
    assert b.rank.shape == b.manipulability.shape == b.condition_number.shape == (40,)
    assert isinstance(b.kind, list) and b.kind[3] == "internal" and b.name[3] == "wrist"
    assert b.lost_directions[3].shape[0] == 6
    for i in (0, 3, 39):
        single = dk.analyze(puma, Q[i])
        np.testing.assert_array_equal(single.singular_values, b.singular_values[i])
        assert single.kind == b.kind[i]
    assert len(b.explain()) == 40
    empty = dk.analyze(puma, np.zeros((0, 6)))
    assert len(empty) == 0


def test_masks_and_inputs():
    panda = dk.robots.panda()
    q = panda.neutral()
    rep = dk.analyze(panda, q, task=[1, 1, 1, 0, 0, 1])
    assert rep.rows == [0, 1, 2, 5] and rep.singular_values.shape == (4,)
    rep = dk.analyze(panda, list(q), task=np.array([True] * 6))
    assert rep.rows == [0, 1, 2, 3, 4, 5]
    rep = dk.analyze(panda, np.asarray(q, dtype=np.float32), task="orientation")
    assert rep.translational is None and rep.rotational is not None


def test_bad_input():
    puma = dk.robots.puma560()
    with pytest.raises(dk.ShapeError, match="expected 6"):
        dk.analyze(puma, np.zeros(5))
    with pytest.raises(dk.NonFiniteError):
        dk.analyze(puma, [0, np.nan, 0, 0, 0, 0])
    with pytest.raises(dk.UnknownNameError, match="position"):
        dk.analyze(puma, np.zeros(6), task="elbow")
    with pytest.raises(dk.InvalidParameterError, match="selects no rows"):
        dk.analyze(puma, np.zeros(6), task=[0] * 6)
    with pytest.raises(dk.ShapeError):
        dk.analyze(puma, np.zeros(6), task=[1, 1, 1])
    with pytest.raises(dk.InvalidParameterError, match="near"):
        dk.analyze(puma, np.zeros(6), near=2.0)
    with pytest.raises(dk.InvalidParameterError, match="cannot move its tip"):
        dk.analyze(dk.robots.spherical_wrist(), np.zeros(3), task="position")
    with pytest.raises(dk.InvalidParameterError, match="start"):
        dk.find_singularities(puma, starts=0)
    with pytest.raises(dk.InvalidParameterError, match="joint index"):
        dk.felt_singularity(puma, np.zeros(6), joint=8)


def test_find_singularities_planar_wrist_puma():
    arm = dk.robots.planar2(1.0, 0.6)
    found = dk.find_singularities(arm, task="position")
    t2 = sorted(abs(float(wrapped(r.q[1]))) for r in found)
    assert len(found) == 2 and t2[0] < 1e-6 and abs(t2[1] - np.pi) < 1e-6
    wrist = dk.find_singularities(dk.robots.spherical_wrist(), seed=1)
    assert any(abs(wrapped(r.q[1])) < 1e-6 for r in wrist)
    assert all(r.name == "wrist" for r in wrist)
    names = {r.name for r in dk.find_singularities(dk.robots.puma560())}
    assert {"wrist", "elbow", "shoulder"} <= names


def test_felt_singularity():
    arm = dk.robots.planar2()
    f = dk.felt_singularity(arm, [0.3, 0.0], joint=1, task="position")
    assert f.distance.shape == f.pinv_rate.shape == f.dls_rate.shape == (41,)
    small = f.distance < 1e-2
    # pinv ~ sqrt(5) / d for l1 = l2 = 1; DLS bounded by 1 / (2 lambda)
    np.testing.assert_allclose(f.pinv_rate[small] * f.distance[small], math.sqrt(5), rtol=1e-2)
    assert np.all(f.dls_rate <= f.dls_bound + 1e-12)
    f = dk.felt_singularity(arm, [0.3, 0.0], joint=1, distances=[0.0, 0.1], damping=0.1, task="position")
    assert f.pinv_rate[0] == math.inf and np.isfinite(f.dls_rate).all()
    assert f.dls_bound == pytest.approx(5.0)


def test_plot_felt_singularity(tmp_path):
    pytest.importorskip("matplotlib")
    from diffik.plots import plot_felt_singularity

    arm = dk.robots.planar2()
    f = dk.felt_singularity(arm, [0.3, 0.0], joint=1, task="position")
    out = tmp_path / "felt.png"
    fig = plot_felt_singularity({"planar2": f}, path=str(out))
    assert out.stat().st_size > 1000
    assert len(fig.axes[0].lines) == 4  # pinv, DLS, the DLS bound and 1/d


def test_example_04_writes_its_figure_into_the_folder_asked(tmp_path):
    pytest.importorskip("matplotlib")
    import pathlib
    import subprocess
    import sys

    script = pathlib.Path(__file__).parents[2] / "examples" / "04_singularities.py"
    r = subprocess.run(
        [sys.executable, str(script), "--plot", "--out", str(tmp_path / "figs")], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "figs" / "felt_singularity.png").stat().st_size > 1000


def test_felt_singularity_away_from_any_singularity_is_an_error():
    arm = dk.robots.planar2()
    with pytest.raises(dk.InvalidParameterError, match="not near a singularity of this task"):
        dk.felt_singularity(arm, [0.3, 1.2], joint=1, task="position")
