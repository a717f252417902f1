"""Speed of dk.reach.map on the Panda: queries per second locally and on a local Ray cluster of 2 workers.

Run:  python benchmarks/reach.py [--repeat 3] [--json out.json] [--no-ray] [--coverage]

A query is one (voxel, orientation) pair of the map; "IK solves/s" counts only those the exact
pre-filter sent to the solver. Tables (medians of --repeat runs, after one warm-up run):

1. map size: 10, 7.5 and 5 cm maps of the Panda's whole reach cube, 32 orientations, locally;
2. chunk size: the 5 cm map with chunks of about 1k, 10k and 100k queries (rounded to whole lines of 40
   voxels x 32 orientations = 1280 queries), locally and on Ray (ray.init(num_cpus=2) on loopback, one
   task per chunk, each on one thread), and the ratio Ray / local;
3. with --coverage: how many of the (voxel, orientation) pairs a thorough search (30 restarts, 60
   iterations) solves on the 10 cm map are missed by the map's lean defaults (a lower bound).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time

import numpy as np

import diffik as dk

sys.path.insert(0, os.path.dirname(__file__))
from _timing import cpu_name  # noqa: E402

PANDA = dk.robots.panda()


def timed_map(repeat: int, **kw) -> tuple[float, dict]:
    """Median wall time of `repeat` maps (after a warm-up) and the last map's meta."""
    dk.reach.map(PANDA, progress=False, **kw)
    times, meta = [], {}
    for _ in range(repeat):
        t0 = time.perf_counter()
        m = dk.reach.map(PANDA, progress=False, **kw)
        times.append(time.perf_counter() - t0)
        meta = m.meta
    return statistics.median(times), meta


def row(label: str, seconds: float, meta: dict) -> dict:
    q, ik = meta["queries"], meta["queries"] - meta["filtered"]
    return {
        "case": label,
        "seconds": seconds,
        "queries": q,
        "ik_solves": ik,
        "solved": meta["solved"],
        "queries_per_s": q / seconds,
        "ik_solves_per_s": ik / seconds,
    }


def print_rows(rows: list[dict]) -> None:
    print("| case | queries | sent to IK | solved | s (median) | queries/s | IK solves/s |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(
            f"| {r['case']} | {r['queries']:,} | {r['ik_solves']:,} | {r['solved']:,} | {r['seconds']:.2f} | "
            f"{r['queries_per_s']:,.0f} | {r['ik_solves_per_s']:,.0f} |"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", help="write the figures here")
    ap.add_argument("--no-ray", action="store_true", help="local figures only")
    ap.add_argument("--coverage", action="store_true", help="also compare with a thorough search (about a minute)")
    args = ap.parse_args()
    print(
        f"diffik {dk.__version__}, Python {platform.python_version()}, {cpu_name()}, {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.1f}; map IK options {dk.reach.MAP_IK_OPTIONS}"
    )
    out: dict = {"sizes": [], "chunks": [], "coverage": None}

    print("\n## Map size (local, 32 orientations, whole reach cube)\n")
    for res in (0.1, 0.075, 0.05):
        s, meta = timed_map(args.repeat, resolution=res)
        out["sizes"].append(row(f"{res * 100:g} cm", s, meta))
    print_rows(out["sizes"])

    print("\n## Chunk size (5 cm map)\n")
    ray = None
    if not args.no_ray:
        os.environ.update(dk.reach.executors.LOOPBACK_ONLY)  # the local Ray serves on 127.0.0.1 only
        import ray

        ray.init(num_cpus=2, _node_ip_address="127.0.0.1", include_dashboard=False, log_to_driver=False)
    rows = []
    for chunk in (1_000, 10_000, 100_000):
        s_local, meta = timed_map(args.repeat, resolution=0.05, chunk_size=chunk)
        lines = meta["lines_per_chunk"]
        r = row(f"local, chunk {chunk:,} ({lines} lines = {lines * 1280:,} queries)", s_local, meta)
        rows.append(r)
        if ray is not None:
            s_ray, meta_r = timed_map(args.repeat, resolution=0.05, chunk_size=chunk, executor="ray")
            rr = row(f"ray (2 workers), chunk {chunk:,}", s_ray, meta_r)
            rr["ray_over_local"] = s_ray / s_local
            rows.append(rr)
    out["chunks"] = rows
    print_rows(rows)
    for r in rows:
        if "ray_over_local" in r:
            print(f"{r['case']}: Ray time / local time = {r['ray_over_local']:.3f}")
    if ray is not None:
        ray.shutdown()

    if args.coverage:
        lean = dk.reach.map(PANDA, resolution=0.1, progress=False)
        t0 = time.perf_counter()
        thorough = dk.reach.map(PANDA, resolution=0.1, progress=False, max_restarts=30, max_iterations=60)
        t = time.perf_counter() - t0
        missed = int((thorough.reachable & ~lean.reachable).sum())
        extra = int((lean.reachable & ~thorough.reachable).sum())
        total = int(thorough.reachable.sum())
        index_gap = float(np.abs(thorough.reachability - lean.reachability).max())
        out["coverage"] = {
            "thorough_solved": total,
            "lean_solved": int(lean.reachable.sum()),
            "missed": missed,
            "extra": extra,
            "thorough_seconds": t,
            "max_index_gap": index_gap,
        }
        print(
            f"\n## Coverage (10 cm map): thorough search solves {total:,} pairs in {t:.1f} s; the defaults miss "
            f"{missed:,} ({missed / max(total, 1):.2%}) and find {extra} it does not; largest gap of a voxel's "
            f"index {index_gap:.3f}"
        )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()
