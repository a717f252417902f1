"""Timing helpers shared by the benchmark scripts: medians of timed loops and the CPU's name."""

from __future__ import annotations

import platform
import statistics
import time


def per_call(fn, args_list, repeat: int) -> float:
    """Median seconds per call over `repeat` passes through `args_list` (after 100 warm-up calls)."""
    for a in args_list[:100]:
        fn(a)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for a in args_list:
            fn(a)
        times.append((time.perf_counter() - t0) / len(args_list))
    return statistics.median(times)


def once(fn, repeat: int) -> float:
    """Median seconds of `repeat` calls of `fn()` (after one warm-up call)."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def cpu_name() -> str:
    """The CPU model name from /proc/cpuinfo, as lscpu prints it."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"
