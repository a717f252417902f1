"""dk.reach on Ray: the same maps as the local executor bit for bit, a killed worker, a resumed run,
joining a running cluster from the CLI. One local Ray session (2 CPUs, loopback only, no dashboard) is
shared by the module; the whole file takes about a minute, most of it Ray starting up.

Needs Ray (pip install "diffik[ray]"); without it the tests are skipped and say so.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import diffik as dk
from diffik.reach.executors import LOOPBACK_ONLY

# Before Ray is imported: the node it starts serves on 127.0.0.1 only (else Ray picks the machine's address).
os.environ.update(LOOPBACK_ONLY)
ray = pytest.importorskip("ray", reason='Ray is not installed: pip install "diffik[ray]" to run these tests')

PANDA = dk.robots.panda()
SLAB = ((-0.6, -0.6, 0.233), (0.6, 0.6, 0.433))
# Big enough that a run spans several chunks per worker: 20 x 20 x 20 voxels x 16 orientations, 40 chunks.
BIG = {"resolution": 0.1, "orientations": 16, "chunk_size": 3200, "progress": False}


@pytest.fixture(scope="module", autouse=True)
def ray_session():
    ray.init(num_cpus=2, _node_ip_address="127.0.0.1", include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


LOOPBACK_HEX = {"0100007F", "0000000000000000FFFF00000100007F", "00000000000000000000000001000000"}


def listening_addresses_of(names: tuple[str, ...]) -> list[str]:
    """The local addresses (hex, as in /proc/net/tcp) of the TCP sockets that processes whose command
    starts with one of ``names`` listen on."""
    inodes = set()
    for p in Path("/proc").iterdir():
        if not p.name.isdigit():
            continue
        try:
            if not Path(p / "cmdline").read_bytes().split(b"\0")[0].decode().split("/")[-1].startswith(names):
                continue
            for fd in (p / "fd").iterdir():
                target = os.readlink(fd)
                if target.startswith("socket:["):
                    inodes.add(target[8:-1])
        except OSError:
            continue
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            cols = line.split()
            if cols[3] == "0A" and cols[9] in inodes:  # 0A: LISTEN
                found.append(cols[1].split(":")[0])
    return found


def test_the_ray_node_serves_on_loopback_only():
    addresses = listening_addresses_of(("raylet", "gcs_server"))
    assert addresses and set(addresses) <= LOOPBACK_HEX, addresses
    assert ray.util.get_node_ip_address() == "127.0.0.1"


def assert_same_map(a, b):
    for field in ("reachable", "manipulability", "min_sigma", "best_q"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


def test_a_model_travels_to_a_worker_and_back_exactly():
    @ray.remote
    def fk(robot, q):
        return robot.fk(q), robot.to_bytes()

    q = PANDA.random_configurations(20, seed=3)
    T, b = ray.get(fk.remote(PANDA, q))
    np.testing.assert_array_equal(T, PANDA.fk(q))
    assert b == PANDA.to_bytes()


def test_ray_and_local_maps_are_equal_bit_for_bit():
    args = {"region": SLAB, "resolution": 0.1, "orientations": 8, "chunk_size": 400, "progress": False}
    local = dk.reach.map(PANDA, **args)
    remote = dk.reach.map(PANDA, executor="ray", **args)
    assert_same_map(local, remote)
    assert remote.meta["executor"] == "ray" and remote.meta["solved"] == local.meta["solved"] > 0
    approach = {**args, "approach": True}
    assert_same_map(dk.reach.map(PANDA, **approach), dk.reach.map(PANDA, executor="ray", **approach))


def worker_pids() -> list[int]:
    """Ray worker processes running a chunk now (their title is ray::run_chunk)."""
    pids = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                if (p / "cmdline").read_bytes().startswith(b"ray::run_chunk"):
                    pids.append(int(p.name))
            except OSError:
                continue
    return pids


def run_and_kill_a_worker(checkpoint: Path, **kw):
    """Runs a BIG map on Ray in a thread and SIGKILLs a worker once a chunk is on disk; returns
    (the map or the exception, the pid killed)."""
    out: dict = {}

    def work():
        try:
            out["map"] = dk.reach.map(PANDA, executor="ray", checkpoint=checkpoint, **BIG, **kw)
        except Exception as e:  # the run's own failure is what some tests look at
            out["error"] = e

    t = threading.Thread(target=work)
    t.start()
    killed = None
    deadline = time.monotonic() + 60
    while killed is None and t.is_alive() and time.monotonic() < deadline:
        if list(checkpoint.glob("chunk-*.npz")):
            pids = worker_pids()
            if pids:
                killed = pids[0]
                os.kill(killed, signal.SIGKILL)
        time.sleep(0.01)
    t.join(timeout=120)
    assert not t.is_alive()
    return out.get("map", out.get("error")), killed


def test_a_killed_worker_loses_nothing(tmp_path):
    ck = tmp_path / "ck"
    result, killed = run_and_kill_a_worker(ck)
    assert killed is not None, "no worker was running a chunk while the run went on"
    assert isinstance(result, dk.reach.ReachMap)
    assert not Path(f"/proc/{killed}").exists() or b"run_chunk" not in Path(f"/proc/{killed}/cmdline").read_bytes()
    whole = dk.reach.map(PANDA, **BIG)
    assert_same_map(result, whole)
    assert result.meta["queries"] == whole.meta["queries"] and result.meta["solved"] == whole.meta["solved"]
    assert len(list(ck.glob("chunk-*.npz"))) == 40


def test_a_run_that_loses_a_worker_without_retries_resumes_from_its_checkpoint(tmp_path):
    ck = tmp_path / "ck"
    result, killed = run_and_kill_a_worker(ck, max_retries=0)
    assert killed is not None
    assert isinstance(result, ray.exceptions.RayError), result
    done = len(list(ck.glob("chunk-*.npz")))
    assert 1 <= done < 40
    resumed = dk.reach.map(PANDA, executor="ray", checkpoint=ck, **BIG)
    assert resumed.meta["chunks_resumed"] == done
    assert_same_map(resumed, dk.reach.map(PANDA, **BIG))


def test_base_placement_on_ray_equals_local():
    base = dk.reach.placement.base_pose(0.4, 0.2, np.pi)  # on the candidate grid
    tasks = base @ PANDA.fk(PANDA.random_configurations(4, seed=5))
    args = {"region": ((0.0, -0.2), (0.6, 0.4)), "resolution": 0.2, "yaws": 4, "chunk_size": 40, "progress": False}
    local = dk.reach.base_placement(PANDA, tasks, **args)
    remote = dk.reach.base_placement(PANDA, tasks, executor="ray", **args)
    for field in ("candidates", "reached", "manipulability", "score"):
        np.testing.assert_array_equal(getattr(local, field), getattr(remote, field))
    assert local.score[0] == len(tasks)


def test_cli_joins_the_running_cluster(tmp_path):
    out = tmp_path / "m.npz"
    cmd = [sys.executable, "-m", "diffik", "reach", "panda", "--resolution", "0.2", "--orientations", "4"]
    r = subprocess.run([*cmd, "--ray", "auto", "--out", str(out), "--no-progress"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    joined = dk.reach.load(out)
    assert joined.meta["executor"] == "ray"
    local = dk.reach.map(PANDA, resolution=0.2, orientations=4, progress=False)
    assert_same_map(joined, local)
