"""Benchmark `ngsim build --task mtp` on a 15-minute US-101-sized synthetic recording.

The paper builds 667 k MTP samples from one 15-minute segment. Prints the time, the peak
memory, samples per second, seconds per phase and the slowest relations of the whole
build (ingest, SQL, the streamed shard writing, `inspect.duckdb`), in a fresh process.
Goal (issue 11): under 60 s at a peak under 4 GB.

    python benchmarks/bench_mtp_build.py [--minutes 15] [--workdir bench-out/mtp]
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from _goals import GoalRow, load_average, save_rows
from _measure import in_child
from bench_build import make_inputs, print_profile

from ngsim_pipeline.shards import shard_paths

BUILD = """
import time
from ngsim_pipeline.build import build
from ngsim_pipeline.params import PRESETS
started = time.perf_counter()
result = build({paths!r}, {out!r}, params=PRESETS["paper-mtp"], force=True, progress=False)
counts = result.manifest["counts"]
_result = {{"seconds": time.perf_counter() - started, "samples": counts["samples"],
           "by_split": counts["samples_by_split"], "shards": len(result.manifest["shards"]),
           "phases": result.phase_seconds,
           "relations": [(r.name, r.seconds) for r in result.relation_runs]}}
"""

GOAL_SECONDS = 60.0
GOAL_PEAK_MB = 4096.0


def main() -> None:
    """Run the benchmark and print its goal row."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=15.0)
    parser.add_argument("--workdir", type=Path, default=Path("bench-out/mtp"))
    args = parser.parse_args()
    args.workdir.mkdir(parents=True, exist_ok=True)
    paths = make_inputs(args.workdir.parent / "build", args.minutes, 1)
    out = args.workdir / "build-mtp"
    built = in_child(BUILD.format(paths=paths, out=str(out)))
    size_mb = sum(p.stat().st_size for p in shard_paths(out)) / 2**20
    shutil.rmtree(out, ignore_errors=True)
    result = built.result
    print(f"input: {paths[0]}")
    print(
        f"samples: {result['samples']:,} {result['by_split']} in {result['shards']} shards"
        f" ({size_mb:,.0f} MB)"
    )
    print(f"time: {built.seconds:,.1f} s, {result['samples'] / built.seconds:,.0f} samples/s")
    print(f"peak memory: {built.peak_rss_mb:,.0f} MB, CPU seconds: {built.cpu_seconds:,.1f}")
    print_profile(result)
    row = GoalRow(
        benchmark="mtp build",
        case=f"1 x {args.minutes:g} min ({result['samples'] / 1e3:,.0f} k samples)",
        floor_s=None,
        measured_s=built.seconds,
        peak_mb=built.peak_rss_mb,
        goal=f"< {GOAL_SECONDS:g} s, < {GOAL_PEAK_MB:g} MB",
        met=built.seconds < GOAL_SECONDS and built.peak_rss_mb < GOAL_PEAK_MB,
    )
    save_rows("mtp_build", [row], load_average())


if __name__ == "__main__":
    main()
