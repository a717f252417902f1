"""The diffik command under hostile arguments and hostile output streams: one line on stderr, no
traceback, a meaningful exit status."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest

from .conftest import ChildProcess, assert_raised, run_child, run_command

HUGE_SEED = str(10**99 + 7)  # 100 digits

COMMANDS = {"python -m diffik": [sys.executable, "-m", "diffik"]}
if shutil.which("diffik"):
    COMMANDS["diffik"] = [shutil.which("diffik")]


@pytest.fixture(params=list(COMMANDS))
def diffik(request) -> list[str]:
    return COMMANDS[request.param]


def _one_line(stderr: str) -> str:
    text = stderr.strip()
    assert text, "nothing on stderr"
    assert "Traceback" not in text and "Exception ignored" not in text, text
    assert "\n" not in text, f"more than one line on stderr:\n{text}"
    return text


@pytest.mark.parametrize("seed", [HUGE_SEED, "-1", str(2**64)])
def test_ik_with_an_out_of_range_seed_exits_2_with_one_line(diffik, seed):
    out = run_command([*diffik, "ik", "panda", "--xyz", "0.4", "0.2", "0.5", "--seed", seed])
    assert not out.timed_out, out.describe()
    line = _one_line(out.stderr)
    assert out.returncode == 2, out.describe()
    assert "seed" in line, line


def test_ik_seed_out_of_range_in_python():
    code = """
    robot = dk.robots.panda()
    target = robot.fk(robot.random_configurations(1, seed=1)[0])
    report(lambda: dk.ik(robot, target, seed=10**100), 'ik 10**100')
    report(lambda: dk.ik(robot, target, seed=2**64), 'ik 2**64')
    report(lambda: dk.ik(robot, target, seed=-1), 'ik -1')
    report(lambda: dk.ik(robot, np.stack([target, target]), seed=10**100), 'batch ik 10**100')
    report(lambda: dk.ik_all(robot, target, seed=10**100), 'ik_all 10**100')
    """
    outs = run_child(code).ok()
    assert len(outs) == 5
    assert_raised(outs[0], "InvalidParameterError")
    for out in outs[1:]:
        assert out["outcome"] == "raised" and out["diffik"], f"{out['label']}: {out}"


def test_fk_json_into_a_pipe_closed_after_10_bytes(diffik):
    """`diffik fk panda --json | head -c 10`: the reader goes away; no traceback, status not 1."""
    read_end, write_end = os.pipe()
    child = ChildProcess([*diffik, "fk", "panda", "--json"], 2 << 30, stdout=write_end)
    os.close(write_end)
    head = os.read(read_end, 10)
    os.close(read_end)
    out = child.wait(20)
    assert not out.timed_out
    assert head.startswith(b"{"), head
    assert "Traceback" not in out.stderr and "Exception ignored" not in out.stderr, out.stderr
    assert out.returncode != 1, out.describe()


def test_fk_json_into_a_closed_pipe(diffik):
    """The same with the reader gone before the first write (deterministic)."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    out = run_command([*diffik, "fk", "panda", "--json"], stdout=write_end)
    os.close(write_end)
    assert not out.timed_out
    assert "Traceback" not in out.stderr and "Exception ignored" not in out.stderr, out.stderr
    assert out.returncode != 1, out.describe()


def test_fk_json_through_head_in_a_shell(diffik):
    cmd = " ".join(f"'{a}'" for a in diffik) + " fk panda --json | head -c 10 > /dev/null; exit ${PIPESTATUS[0]}"
    p = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=30)
    assert "Traceback" not in p.stderr and "Exception ignored" not in p.stderr, p.stderr
    assert p.returncode != 1, p.stderr


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
@pytest.mark.parametrize("args", [["fk", "panda"], ["fk", "panda", "--json"], ["robots"]])
def test_output_to_a_full_device_is_one_line_and_not_status_1(diffik, args):
    with open("/dev/full", "w") as full:
        out = run_command([*diffik, *args], stdout=full)
    assert not out.timed_out
    _one_line(out.stderr)
    assert out.returncode not in (0, 1), out.describe()
