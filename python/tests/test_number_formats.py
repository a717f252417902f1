"""Numbers as people write them: one exponent style, Python's (6.390e-02, 0.000e+00, 1e-10), in every repr and
message; joints numbered from 1 as in their names ('panda_joint4' is joint 4); no negative zeros in the
examples' output."""

from __future__ import annotations

import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest

import diffik as dk

ROOT = pathlib.Path(__file__).parents[2]
# Rust's exponent style: no sign, or a single digit (6.390e-2, 0.000e0, 1e-10 is fine, 1e-6 is not).
RUST_EXPONENT = re.compile(r"\d[eE](?:[-+]?\d(?!\d)|\d{2,})")


def _reprs_and_messages() -> list[str]:
    panda = dk.robots.panda()
    q = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    wrist = dk.analyze(dk.robots.spherical_wrist(), [0.3, 0.0, -0.8])
    start = panda.fk(q)
    line = dk.Trajectory.line(start, start, duration=0.05)
    clik = dk.control.CLIK(panda)
    texts = [
        repr(wrist),
        wrist.explain(),
        repr(dk.analyze(panda, q)),
        repr(dk.control.track(panda, line, clik, dt=0.01, q0=q)),
        repr(dk.ik(panda, start, q)),
        repr(clik.solve(q, start, dt=0.01)),
    ]
    for call in (
        lambda: dk.linalg.pinv(np.eye(3), rcond=2.0),
        lambda: dk.analyze(panda, q, rcond=1.5),
        lambda: dk.spatial.log_so3(np.diag([1.0, 1.0, 2.0])),
    ):
        with pytest.raises(dk.DiffikError) as e:
            call()
        texts.append(str(e.value))
    return texts


def test_every_repr_and_message_writes_exponents_as_python_does():
    texts = _reprs_and_messages()
    for text in texts:
        assert not RUST_EXPONENT.search(text), f"Rust's exponent style in {text!r}"
    joined = "\n".join(texts)
    assert "position_error=0.000e+00 m, orientation_error=0.000e+00 rad" in joined
    assert "manipulability=0.0000e+00" in joined and "default 1e-10" in joined and "sigma <= 0.01 sigma_max" in joined


def test_joint_numbers_in_messages_match_the_names():
    panda = dk.robots.panda()
    q0 = panda.neutral()
    q0[3] = 1.5
    with pytest.raises(dk.InvalidParameterError, match=r"joint 4 'panda_joint4' is 1.5"):
        dk.ik(panda, panda.fk(panda.neutral()), q0)
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "diffik",
            "ik",
            "panda",
            "--xyz",
            "0.4",
            "0",
            "0.5",
            "--q0",
            "0",
            "0",
            "0",
            "1.5",
            "0",
            "0",
            "0",
        ],
        capture_output=True,
        text=True,
    )
    assert "joint 4 'panda_joint4'" in r.stderr


@pytest.mark.parametrize("example", sorted(p.name for p in (ROOT / "examples").glob("*.py")))
def test_examples_print_no_negative_zeros(example):
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / example)], capture_output=True, text=True, timeout=300, check=True
    ).stdout
    assert not re.search(r"(?<![\d.])-0\.0*(?![0-9])", out), out
