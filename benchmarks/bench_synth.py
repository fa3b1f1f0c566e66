"""Benchmark of `ngsim synth`: simulation and writing time of a full 15-minute recording.

Claim: a 15-minute US-101 recording (about 1.2 M rows, about 2,000 vehicles) is simulated and
written in well under a minute on 2 cores. Run:

    python benchmarks/bench_synth.py [--location us-101] [--minutes 15] [--seed 0]

Prints the time of each stage, rows per second and the recording's key figures.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from ngsim_pipeline.synth import SynthConfig, simulate, write_recording


def main() -> None:
    """Time one simulation and the three writers."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--location", default="us-101", choices=["us-101", "i-80"])
    ap.add_argument("--minutes", type=float, default=15.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    print(f"cpus available: {len(os.sched_getaffinity(0))}")
    t = time.perf_counter()
    rec = simulate(SynthConfig(args.location, args.minutes, args.seed))
    sim_s = time.perf_counter() - t
    st = rec.stats
    print(
        f"simulate {args.location} {args.minutes:g} min: {sim_s:6.2f} s  "
        f"{st['rows']:,} rows  {st['vehicles']:,} vehicles  "
        f"{st['rows'] / sim_s:,.0f} rows/s"
    )
    with tempfile.TemporaryDirectory() as tmp:
        for fmt, quirks in (
            ("txt", {}),
            ("csv", {}),
            ("combined", {"bom": True, "crlf": True, "thousands": True, "shuffle": True}),
        ):
            path = Path(tmp) / f"bench.{fmt}"
            t = time.perf_counter()
            write_recording(rec, path, fmt, **quirks)
            w_s = time.perf_counter() - t
            size = path.stat().st_size / 2**20
            label = fmt + (" +quirks" if quirks else "")
            print(
                f"write {label:<16} {w_s:6.2f} s  {size:7.1f} MiB  {st['rows'] / w_s:,.0f} rows/s"
            )
    print(
        f"lane changes/vehicle {st['lane_changes_per_vehicle']:.2f}, mean speed "
        f"{st['mean_speed_fps']:.1f} ft/s, on-ramp {st['on_ramp_vehicles']}, "
        f"off-ramp {st['off_ramp_vehicles']}"
    )


if __name__ == "__main__":
    main()
