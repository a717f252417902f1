"""diffik demo: the claims its table makes hold in the quick run, the figures are written, and the command
behaves as the rest of the CLI (exit status, Ctrl-C, no matplotlib)."""

from __future__ import annotations

import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from diffik import demo
from diffik._demo_scenarios import collision_available
from diffik._errors import UnknownNameError
from diffik.cli import main

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def quick(tmp_path_factory: pytest.TempPathFactory) -> demo.Demo:
    return demo.run(tmp_path_factory.mktemp("demo"), quick=True)


def test_clik_drifts_less_than_resolved_rate(quick: demo.Demo) -> None:
    runs = quick.scenarios["drift"].runs
    rmrc, clik = runs["RMRC pinv"].log.position_error[-1], runs["CLIK pinv"].log.position_error[-1]
    assert clik < 0.2 * rmrc, (clik, rmrc)
    assert rmrc > 1e-3  # the open loop really drifts (mm)


def test_dls_rates_stay_within_their_bound_while_pinv_spikes(quick: demo.Demo) -> None:
    line = quick.scenarios["singularity"]
    pinv, dls = line.runs["CLIK pinv"], line.runs["CLIK DLS"]
    # |q_dot| <= |v| / (2 lambda) at every step, v = x_dot_d + K e the command DLS inverts
    assert np.all(dls.rate_norm <= line.data["dls_bound"] * (1 + 1e-9))
    assert dls.rate_norm.max() < line.data["dls_command"].max() / (2 * line.data["damping"])
    assert pinv.summary["max_joint_rate"] > 20 * dls.summary["max_joint_rate"]
    assert pinv.summary["min_sigma"] < 0.01  # the line passes near the singularity
    assert line.data["sigma_singular"] < 1e-3
    # the table prints these numbers
    text = demo.table(quick)
    assert f"{pinv.summary['max_joint_rate']:.2f}" in text and f"{dls.summary['max_joint_rate']:.2f}" in text


def test_qp_keeps_its_safety_distance_from_the_ball(quick: demo.Demo) -> None:
    ball = quick.scenarios["obstacle"]
    if not collision_available():
        assert ball.skipped == "collision limits not available in this build"
        pytest.skip(ball.skipped)
    qp, dls = ball.runs["QP"], ball.runs["CLIK DLS"]
    assert qp.clearance is not None and dls.clearance is not None
    # the damper holds d >= safety in continuous time; Euler steps of 20 ms may undershoot by a hair
    assert qp.clearance.min() >= ball.data["safety"] - 1e-3, qp.clearance.min()
    assert qp.collisions == 0
    assert dls.collisions is not None and dls.collisions > 0  # without the limit the arm goes through


def test_planar_ellipses_are_those_of_the_position_rows(quick: demo.Demo) -> None:
    arm = quick.scenarios["planar"]
    M = arm.data["ellipses"]
    s = arm.data["singular_values"][arm.data["picks"]]
    np.testing.assert_allclose(np.sqrt(np.linalg.eigvalsh(M))[:, ::-1], s, rtol=1e-9)
    assert arm.runs["CLIK DLS"].summary["max_position_error"] < 0.01


def test_figures_are_written(quick: demo.Demo) -> None:
    names = {p.name for p, _ in quick.figures}
    expected = {"demo_singularity.png", "demo_paths.png", "demo_sigma.png", "demo_drift.png", "demo_planar.png"}
    if collision_available():
        expected.add("demo_obstacle.png")
    assert names == expected
    for path, _ in quick.figures:
        data = path.read_bytes()
        assert data.startswith(PNG) and len(data) > 10_000, path


def test_command_line_quick_run(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "figures"
    r = subprocess.run(
        [sys.executable, "-m", "diffik", "demo", "--quick", "--out", str(out)], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    for method in ("CLIK pinv", "CLIK DLS", "CLIK adaptive", "transpose", "QP", "RMRC pinv"):
        assert method in r.stdout
    figures = [line.split()[1] for line in r.stdout.splitlines() if line.startswith("figure: ")]
    assert figures and all(pathlib.Path(f).parent == out and pathlib.Path(f).stat().st_size > 0 for f in figures)


def test_no_plots_writes_nothing(tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "none"
    assert main(["demo", "--quick", "--no-plots", "--out", str(out)]) == 0
    assert not out.exists()
    text = capsys.readouterr().out
    assert "max err" in text and "figure:" not in text


def test_without_matplotlib_the_table_is_printed_with_the_install_hint(
    tmp_path: pathlib.Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib now raises ImportError
    out = tmp_path / "figures"
    assert main(["demo", "--quick", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "CLIK DLS" in text and 'pip install "diffik[demo]"' in text
    assert not out.exists()


def test_unknown_robot_is_refused() -> None:
    with pytest.raises(UnknownNameError, match="valid names: panda"):
        demo.run(None, robot="ur5", plots=False)
    r = subprocess.run([sys.executable, "-m", "diffik", "demo", "--robot", "ur5"], capture_output=True, text=True)
    assert r.returncode == 2 and "invalid choice" in r.stderr


def test_ctrl_c_exits_with_130(tmp_path: pathlib.Path) -> None:
    p = subprocess.Popen(
        [sys.executable, "-m", "diffik", "demo", "--out", str(tmp_path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(1.0)  # the full run takes a few seconds
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert err.strip().endswith("diffik: interrupted") and "Traceback" not in err
