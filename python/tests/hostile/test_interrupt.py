"""Ctrl-C reaches a long batched call: KeyboardInterrupt within about two seconds."""

from __future__ import annotations

import signal
import time

import pytest

from .conftest import ChildProcess, python_argv, wait_until_ready

# 200k unreachable targets: every solve runs to its time budget, so the batch takes minutes
IK_BATCH = """
robot = dk.robots.panda()
targets = np.tile(np.eye(4), (200_000, 1, 1))
targets[:, :3, 3] = [3.0, 0.0, 0.5]
print("READY", flush=True)
start = _time.perf_counter()
try:
    dk.ik(robot, targets, max_time=0.01)
    print("FINISHED", _time.perf_counter() - start, flush=True)
except KeyboardInterrupt:
    print("INTERRUPTED", _time.perf_counter() - start, flush=True)
"""

FK_BATCH = """
robot = dk.robots.panda()
Q = robot.random_configurations(50_000, seed=0)
print("READY", flush=True)
start = _time.perf_counter()
try:
    for _ in range(100_000):
        robot.fk_jacobian(Q)
    print("FINISHED", _time.perf_counter() - start, flush=True)
except KeyboardInterrupt:
    print("INTERRUPTED", _time.perf_counter() - start, flush=True)
"""

GRACE = 3.0  # seconds from SIGINT to exit: the ~2 s asked for, plus slack for a loaded 2-core machine


def _interrupt(code: str) -> tuple[list[str], float, object]:
    child = ChildProcess(python_argv(code), memory=4 << 30)
    wait_until_ready(child, 30)
    time.sleep(1.0)
    child.proc.send_signal(signal.SIGINT)
    sent = time.monotonic()
    out = child.wait(GRACE)
    return out.stdout.splitlines(), time.monotonic() - sent, out


@pytest.mark.parametrize("code", [IK_BATCH, FK_BATCH], ids=["ik-200k", "fk_jacobian-loop"])
def test_sigint_interrupts_a_long_batch(code):
    lines, after, out = _interrupt(code)
    assert not out.timed_out, f"still running {GRACE} s after SIGINT\n{out.describe()}"
    assert any(line.startswith("INTERRUPTED") for line in lines), out.describe()
    assert out.returncode == 0, out.describe()
    assert after < GRACE
