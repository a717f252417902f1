"""The hostile-input harness: run a snippet in a child process with a time limit and an address-space
limit, and read back what each call in it did.

A snippet runs after a prelude that imports ``numpy as np`` and ``diffik as dk`` and defines
``report(fn, label)``: it calls ``fn()``, catches every exception (``BaseException``, so a pyo3
``PanicException`` too) and prints one line ``@@OUTCOME {json}`` with the outcome: raised (class name,
whether it is a ``DiffikError`` or ``MemoryError``, the message), or returned (a summary of the value:
shape, dtype, finiteness for arrays), the call's duration and the child's peak RSS; and
``emit(name, value)``, which passes a value (e.g. an array, as lists) back to the test. A crash (signal),
an abort, a hang or an out-of-memory kill then fails one test, not the session.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import queue
import resource
import signal
import subprocess
import sys
import textwrap
import threading
import time

import pytest

HERE = pathlib.Path(__file__).parent
CORPUS = HERE / "corpus"
CRASHES = CORPUS / "crashes"

#: Seed and case counts of the randomised hostile tests.
SEED = int(os.environ.get("DIFFIK_TEST_SEED", "0"))
FUZZ_CASES = int(os.environ.get("DIFFIK_FUZZ_CASES", "300"))
HYPOTHESIS_EXAMPLES = int(os.environ.get("DIFFIK_HYPOTHESIS_EXAMPLES", "50"))

#: Default limits of a child: wall-clock seconds and address space (bytes).
CHILD_TIMEOUT = 20.0
CHILD_MEMORY = 2 << 30

MARK = "@@OUTCOME "
DATA = "@@DATA "

PRELUDE = '''
import json as _json, resource as _resource, sys as _sys, time as _time
import numpy as np
import diffik as dk


def _summary(value):
    if isinstance(value, np.ndarray):
        out = {"kind": "ndarray", "shape": list(value.shape), "dtype": str(value.dtype)}
        if value.dtype.kind in "fc":
            out["finite"] = bool(np.isfinite(value).all())
            out["nan"] = bool(np.isnan(value).any())
        return out
    if isinstance(value, dk.Model):
        return {"kind": "Model", "name": value.name, "nq": value.nq}
    if isinstance(value, (bool, np.bool_)):
        return {"kind": "bool", "value": bool(value)}
    if isinstance(value, float):
        return {"kind": "float", "finite": bool(np.isfinite(value))}
    return {"kind": type(value).__name__, "repr": repr(value)[:300]}


def report(fn, label=None):
    """Calls fn() and prints its outcome as one @@OUTCOME line; returns the value (None if it raised)."""
    start = _time.perf_counter()
    value = None
    try:
        value = fn()
    except BaseException as e:  # PanicException derives from BaseException
        message = str(e)
        rec = {
            "outcome": "raised",
            "type": type(e).__name__,
            "mro": [c.__name__ for c in type(e).__mro__],
            "diffik": isinstance(e, dk.DiffikError),
            "memory": isinstance(e, MemoryError),
            "message": message[:4000],
            "message_length": len(message),
        }
    else:
        rec = {"outcome": "returned", "value": _summary(value)}
    rec["seconds"] = _time.perf_counter() - start
    rec["peak_rss_mb"] = _resource.getrusage(_resource.RUSAGE_SELF).ru_maxrss / 1024
    rec["label"] = label
    print(_MARK + _json.dumps(rec), flush=True)
    return value


def emit(name, value):
    """Prints a named value (arrays as nested lists, non-finite floats as strings) as one @@DATA line."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    print(_DATA + _json.dumps({"name": name, "value": value}, default=str), flush=True)


_prelude_done = True  # an indented snippet now fails to compile instead of joining the function above
'''.replace("_MARK", repr(MARK)).replace("_DATA", repr(DATA))


@dataclasses.dataclass
class Child:
    """What a child process did: its exit status (negative: killed by that signal; None: timed out)."""

    returncode: int | None
    stdout: str
    stderr: str
    seconds: float
    timed_out: bool
    code: str = ""

    @property
    def outcomes(self) -> list[dict]:
        return [json.loads(line[len(MARK) :]) for line in self.stdout.splitlines() if line.startswith(MARK)]

    def describe(self) -> str:
        if self.timed_out:
            status = f"timed out after {self.seconds:.1f} s"
        elif self.returncode is not None and self.returncode < 0:
            status = f"killed by signal {signal.Signals(-self.returncode).name} after {self.seconds:.1f} s"
        else:
            status = f"exited with status {self.returncode} after {self.seconds:.1f} s"
        err = self.stderr.strip()
        if len(err) > 3000:
            err = err[:1500] + "\n[...]\n" + err[-1500:]
        return f"child {status}\n--- stdout (tail)\n{self.stdout[-1500:]}\n--- stderr\n{err}"

    @property
    def data(self) -> dict:
        """The values the snippet passed to ``emit(name, value)``, by name."""
        out = {}
        for line in self.stdout.splitlines():
            if line.startswith(DATA):
                rec = json.loads(line[len(DATA) :])
                out[rec["name"]] = rec["value"]
        return out

    def __repr__(self) -> str:
        return f"Child(returncode={self.returncode}, timed_out={self.timed_out}, seconds={self.seconds:.2f})"

    def ok(self) -> list[dict]:
        """The outcomes, after checking that the child ended normally (status 0, in time)."""
        if self.timed_out or self.returncode != 0:
            pytest.fail(self.describe(), pytrace=False)
        return self.outcomes

    def single(self) -> dict:
        outs = self.ok()
        if len(outs) != 1:
            pytest.fail(f"expected one outcome, got {len(outs)}\n{self.describe()}", pytrace=False)
        return outs[0]


def _limits(memory: int | None):
    def apply():
        os.setsid()  # its own process group, so a timeout ends the rayon threads' process as a whole
        if memory is not None:
            resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))

    return apply


class ChildProcess:
    """A running child whose stdout lines arrive through a queue (for progress and interrupts)."""

    def __init__(
        self,
        argv: list[str],
        memory: int | None,
        env: dict | None = None,
        stdin: bytes | None = None,
        stdout=None,
    ):
        """``stdout``: where the child writes (a file descriptor or file); None captures it."""
        full_env = dict(os.environ if env is None else env)
        full_env.setdefault("PYTHONUNBUFFERED", "1")
        self.start = time.monotonic()
        self.proc = subprocess.Popen(
            argv,
            stdin=subprocess.PIPE if stdin is not None else subprocess.DEVNULL,
            stdout=subprocess.PIPE if stdout is None else stdout,
            stderr=subprocess.PIPE,
            env=full_env,
            preexec_fn=_limits(memory),
        )
        self.lines: queue.Queue[str | None] = queue.Queue()
        self._stdout: list[str] = []
        self._stderr: list[bytes] = []
        if stdout is None:
            threading.Thread(target=self._read_stdout, daemon=True).start()
        else:
            self.lines.put(None)
        self._err_thread = threading.Thread(target=self._read_stderr, daemon=True)
        self._err_thread.start()
        if stdin is not None:
            assert self.proc.stdin is not None
            try:
                self.proc.stdin.write(stdin)
                self.proc.stdin.close()
            except BrokenPipeError:
                pass
        self.timed_out = False

    def _read_stdout(self):
        assert self.proc.stdout is not None
        for raw in self.proc.stdout:
            line = raw.decode("utf-8", "replace")
            self._stdout.append(line)
            self.lines.put(line.rstrip("\n"))
        self.lines.put(None)

    def _read_stderr(self):
        assert self.proc.stderr is not None
        # keep the head and the tail: a Rust backtrace can be long
        total = 0
        for chunk in iter(lambda: self.proc.stderr.read(65536), b""):
            total += len(chunk)
            if total < 1 << 20:
                self._stderr.append(chunk)

    def next_line(self, timeout: float) -> str | None:
        """The next stdout line; None at the end of the output; raises queue.Empty after `timeout`."""
        return self.lines.get(timeout=max(timeout, 0.0))

    def elapsed(self) -> float:
        return time.monotonic() - self.start

    def kill(self):
        self.timed_out = True
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass

    def wait(self, timeout: float) -> Child:
        try:
            self.proc.wait(timeout=max(timeout, 0.0))
        except subprocess.TimeoutExpired:
            self.kill()
            self.proc.wait()
        self._err_thread.join(timeout=5)
        seconds = self.elapsed()
        return Child(
            returncode=None if self.timed_out else self.proc.returncode,
            stdout="".join(self._stdout),
            stderr=b"".join(self._stderr).decode("utf-8", "replace"),
            seconds=seconds,
            timed_out=self.timed_out,
        )


def wait_until_ready(child: ChildProcess, timeout: float) -> list[str]:
    """The child's lines up to and including its "READY" line; fails the test when it never comes."""
    lines = []
    deadline = time.monotonic() + timeout
    while True:
        try:
            line = child.next_line(deadline - time.monotonic())
        except queue.Empty:
            child.kill()
            pytest.fail("the child never got ready")
        if line is None:
            pytest.fail(f"the child ended before it was interrupted\n{child.wait(5).describe()}")
        lines.append(line)
        if line == "READY":
            return lines


def python_argv(code: str, prelude: bool = True) -> list[str]:
    source = (PRELUDE if prelude else "") + "\n" + textwrap.dedent(code)
    return [sys.executable, "-c", source]


def run_child(
    code: str,
    *,
    timeout: float = CHILD_TIMEOUT,
    memory: int | None = CHILD_MEMORY,
    prelude: bool = True,
    env: dict | None = None,
) -> Child:
    """Runs `code` (after the prelude) in a fresh Python with RLIMIT_AS = `memory` bytes, killed after
    `timeout` seconds; returns its exit status, output and duration."""
    child = ChildProcess(python_argv(code, prelude), memory, env)
    out = child.wait(timeout)
    out.code = code
    return out


def run_command(
    argv: list[str],
    *,
    timeout: float = CHILD_TIMEOUT,
    memory: int | None = CHILD_MEMORY,
    stdin: bytes | None = None,
    env: dict | None = None,
    stdout=None,
) -> Child:
    """Runs a command (e.g. the CLI) under the same limits; ``stdout`` as for :class:`ChildProcess`."""
    child = ChildProcess(argv, memory, env, stdin, stdout)
    return child.wait(timeout)


def assert_raised(out: dict, *classes: str, diffik_or_memory: bool = False) -> None:
    """The outcome is an exception of one of `classes` (by name); with ``diffik_or_memory`` any
    DiffikError or MemoryError also passes."""
    assert out["outcome"] == "raised", f"expected {classes or 'an error'}, the call returned {out['value']}"
    if diffik_or_memory and (out["diffik"] or out["memory"]):
        return
    assert out["type"] in classes, f"expected {classes}, got {out['type']}: {out['message'][:500]}"


def assert_diffik_error(out: dict) -> None:
    """The outcome is some DiffikError subclass."""
    assert out["outcome"] == "raised", f"expected a DiffikError, the call returned {out['value']}"
    assert out["diffik"], f"expected a DiffikError, got {out['type']}: {out['message'][:500]}"


def reference_file(name: str) -> pathlib.Path:
    """The real Panda, UR5 or iiwa URDF, located as the suite's top-level conftest does."""
    from conftest import reference_urdf  # python/tests/conftest.py

    return reference_urdf(name)[0]


@pytest.fixture
def panda_urdf() -> str:
    return reference_file("panda").read_text()
