"""Where chunks run: ``"local"`` (in this process: one chunk per core at a time, each chunk's IK batch
over the shared rayon pool) or ``"ray"``
(one Ray task per chunk; the model travels to the workers pickled as its bytes, ``Model.to_bytes``).

Both call the same function on the same chunks, so they give the same results bit for bit. Results are
handed to ``on_result(i, arrays)`` as chunks finish (any order for Ray), so nothing but one chunk per
worker is held at once. Ray tasks that lose their worker are retried by Ray (``max_retries``); a run that
stops anyway resumes from its checkpoint. With ``address=None`` and Ray not yet imported, the local Ray
started for the run serves on the loopback interface only (:data:`LOOPBACK_ONLY`).
"""

from __future__ import annotations

import concurrent.futures
import os
import sys
from collections.abc import Callable

from .._errors import UnknownNameError

#: The executor names.
EXECUTORS = ("local", "ray")


def run_chunk(spec, robot, first: int, stop: int) -> dict:
    """One chunk of any job: ``spec.solve(robot, first, stop)`` (the function Ray ships to workers)."""
    return spec.solve(robot, first, stop)


def check_executor(executor: str) -> str:
    if executor not in EXECUTORS:
        raise UnknownNameError(f"unknown executor '{executor}'; valid names: {', '.join(EXECUTORS)}")
    return executor


#: Ray's switch that makes a node it starts use the loopback address instead of the machine's own (read
#: when Ray is imported): a local Ray started for a run then serves on 127.0.0.1 only.
LOOPBACK_ONLY = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}


def _ray(local: bool):
    if local and "ray" not in sys.modules:
        for key, value in LOOPBACK_ONLY.items():
            os.environ.setdefault(key, value)
    try:
        import ray
    except ImportError as e:
        raise ImportError('executor="ray" needs Ray: pip install "diffik[ray]"') from e
    return ray


def _run_local(robot, spec, chunks, todo, on_result) -> None:
    """One chunk per core at a time on Python threads (the IK and analysis batches release the GIL and
    share one rayon pool, so one chunk's slow tail overlaps another's work); results are handed over on
    this thread. On Ctrl-C the chunks not started are dropped, those running are let finish (each is a
    fraction of a second) and discarded, and KeyboardInterrupt is raised."""
    workers = max(1, os.cpu_count() or 1)
    if workers == 1 or len(todo) <= 1:
        for i in todo:
            first, stop = chunks[i]
            on_result(i, run_chunk(spec, robot, first, stop))
        return
    queue = list(todo)
    pending: dict = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=workers, thread_name_prefix="diffik-reach") as pool:
        try:
            while queue or pending:
                while queue and len(pending) < workers:
                    i = queue.pop(0)
                    first, stop = chunks[i]
                    pending[pool.submit(run_chunk, spec, robot, first, stop)] = i
                ready, _ = concurrent.futures.wait(pending, return_when=concurrent.futures.FIRST_COMPLETED)
                for future in ready:
                    on_result(pending.pop(future), future.result())
        except BaseException:
            for future in pending:
                future.cancel()
            raise


def run(
    robot,
    spec,
    chunks: list[tuple[int, int]],
    todo: list[int],
    on_result: Callable[[int, dict], None],
    executor: str = "local",
    address: str | None = None,
    max_retries: int = 3,
) -> None:
    """Runs chunks ``todo`` (indices into ``chunks``) and passes each result to ``on_result``."""
    check_executor(executor)
    if executor == "local":
        _run_local(robot, spec, chunks, todo, on_result)
        return
    ray = _ray(local=address is None)
    started = False
    if not ray.is_initialized():
        if address is None:  # a local Ray for this run, on the loopback interface only
            ray.init(_node_ip_address="127.0.0.1", include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
        started = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=max_retries)(run_chunk).options(
            runtime_env={"env_vars": {"RAYON_NUM_THREADS": "1"}}
        )
        spec_ref, robot_ref = ray.put(spec), ray.put(robot)
        window = max(2, 2 * int(ray.cluster_resources().get("CPU", 1)))
        pending: dict = {}
        queue = list(todo)
        while queue or pending:
            while queue and len(pending) < window:
                i = queue.pop(0)
                first, stop = chunks[i]
                pending[remote.remote(spec_ref, robot_ref, first, stop)] = i
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                i = pending.pop(ref)
                on_result(i, ray.get(ref))
    except BaseException:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()


__all__ = ["EXECUTORS", "check_executor", "run", "run_chunk"]
