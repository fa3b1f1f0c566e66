"""Benchmark `ngsim build --task mtp` on a 15-minute US-101-sized synthetic recording.

The paper builds 667 k MTP samples from one 15-minute segment; this prints the time,
the peak memory (goal: under 8 GB) and samples per second of the whole build (ingest,
SQL and the streamed shard writing), in a fresh process.

    python benchmarks/bench_mtp_build.py [--minutes 15] [--workdir bench-out/mtp]
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from _measure import in_child
from bench_build import make_inputs

from ngsim_pipeline.shards import shard_paths

BUILD = """
import time
from ngsim_pipeline.build import build
from ngsim_pipeline.params import PRESETS
started = time.perf_counter()
result = build({paths!r}, {out!r}, params=PRESETS["paper-mtp"], force=True, progress=True)
counts = result.manifest["counts"]
_result = {{"seconds": time.perf_counter() - started, "samples": counts["samples"],
           "by_split": counts["samples_by_split"], "shards": len(result.manifest["shards"]),
           "relations": {{r.name: round(r.seconds, 2) for r in result.relation_runs}}}}
"""


def main() -> None:
    """Run the benchmark and print its figures."""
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
    print(f"peak memory: {built.peak_rss_mb:,.0f} MB (goal < 8192)")
    slowest = sorted(result["relations"].items(), key=lambda kv: -kv[1])[:5]
    print("slowest relations: " + ", ".join(f"{k} {v:.1f} s" for k, v in slowest))


if __name__ == "__main__":
    main()
