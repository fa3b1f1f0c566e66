"""Benchmark `ngsim build` against one bare DuckDB scan of the same CSVs.

Builds one 15-minute US-101-sized synthetic recording (about 1.2 M rows) and three of
them, each in a fresh process, and prints wall time as a ratio to a DuckDB
`count(*)` scan of the same files, the peak memory, and the growth from 1x to 3x.
Goals (issue 4): within 3x of the scan, under 4 GB, linear growth.

    python benchmarks/bench_build.py [--minutes 15] [--workdir bench-out/build]
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from _measure import in_child

from ngsim_pipeline.synth import SynthConfig, simulate, write_recording

SCAN = """
import time, duckdb
paths = {paths!r}
started = time.perf_counter()
con = duckdb.connect()
rows = con.execute("select count(*) from read_csv($p)", {{"p": paths}}).fetchall()[0][0]
_result = {{"seconds": time.perf_counter() - started, "rows": rows}}
"""

BUILD = """
import time
from ngsim_pipeline.build import build
started = time.perf_counter()
result = build({paths!r}, {out!r}, force=True, progress=False)
_result = {{"seconds": time.perf_counter() - started,
           "samples": result.manifest["counts"]["samples"]}}
"""


US101_RECORDINGS = ("0750am-0805am", "0805am-0820am", "0820am-0835am")


def make_inputs(workdir: Path, minutes: float, recordings: int) -> list[str]:
    """Synthetic per-segment CSVs of US-101 recordings 0..recordings-1 (cached)."""
    raw = workdir / f"raw-{minutes:g}min"
    raw.mkdir(parents=True, exist_ok=True)
    paths = []
    for recording in range(recordings):
        path = raw / f"trajectories-{US101_RECORDINGS[recording]}.csv"
        if not path.exists():
            config = SynthConfig(minutes=minutes, seed=recording, recording=recording)
            write_recording(simulate(config), path, fmt="csv")
        paths.append(str(path))
    return paths


def main() -> None:
    """Run the benchmark and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=15.0)
    parser.add_argument("--workdir", type=Path, default=Path("bench-out/build"))
    args = parser.parse_args()
    args.workdir.mkdir(parents=True, exist_ok=True)
    rows = []
    for n in (1, 3):
        paths = make_inputs(args.workdir, args.minutes, n)
        scan = in_child(SCAN.format(paths=paths))
        out = args.workdir / f"build-{n}x"
        built = in_child(BUILD.format(paths=paths, out=str(out)))
        shutil.rmtree(out, ignore_errors=True)
        rows.append((n, scan, built))
        print(
            f"{n}x: {scan.result['rows']:,} rows, scan {scan.seconds:.2f} s,"
            f" build {built.seconds:.2f} s ({built.result['samples']:,} samples),"
            f" ratio {built.seconds / scan.seconds:.2f}x, peak {built.peak_rss_mb:,.0f} MB"
        )
    (_, scan1, build1), (_, scan3, build3) = rows
    print()
    print(f"{'':18s}{'1x':>10s}{'3x':>10s}")
    print(f"{'rows':18s}{scan1.result['rows']:>10,}{scan3.result['rows']:>10,}")
    print(f"{'scan s':18s}{scan1.seconds:>10.2f}{scan3.seconds:>10.2f}")
    print(f"{'build s':18s}{build1.seconds:>10.2f}{build3.seconds:>10.2f}")
    print(
        f"{'build / scan':18s}{build1.seconds / scan1.seconds:>10.2f}"
        f"{build3.seconds / scan3.seconds:>10.2f}   (goal <= 3)"
    )
    print(
        f"{'peak MB':18s}{build1.peak_rss_mb:>10,.0f}{build3.peak_rss_mb:>10,.0f}   (goal < 4096)"
    )
    print(
        f"growth 1x -> 3x: time x{build3.seconds / build1.seconds:.2f},"
        f" memory x{build3.peak_rss_mb / build1.peak_rss_mb:.2f} (linear: x3)"
    )


if __name__ == "__main__":
    main()
