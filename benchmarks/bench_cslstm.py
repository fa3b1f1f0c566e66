"""Benchmark the CS-LSTM protocol: build, `.mat` export and the native loader.

Synthesises the protocol's six recordings (three US-101, three I-80; 15 minutes each by
default, about 8 M rows, as per-segment CSVs, cached), then, each in a fresh process:
a bare DuckDB `count(*)` parse of the same files, `build --preset cslstm`, the
`cslstm-mat` export, and the native loader (model/cslstm/data.py) against the plain
per-row port of docs/cslstm.md §8 (tests/support/cslstm_loader_port.py) on the exported ValSet.mat.
Goals (issue 10): build < 60 s at a peak < 6 GB, export < 30 s, loader >= 20x the port.

    python benchmarks/bench_cslstm.py [--minutes 15] [--workdir bench-out/cslstm]
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from _goals import GoalRow, load_average, save_rows
from _measure import in_child

from ngsim_pipeline.synth import SynthConfig, simulate, write_recording

RECORDINGS = (
    ("us-101", 0, "0750am-0805am"),
    ("us-101", 1, "0805am-0820am"),
    ("us-101", 2, "0820am-0835am"),
    ("i-80", 0, "0400-0415"),
    ("i-80", 1, "0500-0515"),
    ("i-80", 2, "0515-0530"),
)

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
from ngsim_pipeline.params import CSLSTM_PRESET
started = time.perf_counter()
result = build({paths!r}, {out!r}, params=CSLSTM_PRESET, force=True, progress=False)
_result = {{"seconds": time.perf_counter() - started,
           "samples": result.manifest["counts"]["samples"]}}
"""

EXPORT = """
import time
from ngsim_pipeline.tasks.cslstm.export import export_cslstm_mat
started = time.perf_counter()
export_cslstm_mat({build!r}, {out!r}, force=True)
_result = {{"seconds": time.perf_counter() - started}}
"""

LOADER = """
import sys, time
import numpy as np, scipy.io
sys.path.insert(0, {root!r})
from model.cslstm.data import CslstmSplit
from tests.support.cslstm_loader_port import MatSplit
split = CslstmSplit({build!r}, "val")
rows = np.random.default_rng(0).permutation(len(split))
native_rows = rows[: min(len(rows), 200_000)]
started = time.perf_counter()
for k in range(0, len(native_rows), 512):
    split.batch(native_rows[k : k + 512])
native = len(native_rows) / (time.perf_counter() - started)
port = MatSplit(scipy.io.loadmat({mat!r}))
port_rows = rows[: min(len(rows), {port_rows})]
started = time.perf_counter()
for k in port_rows:
    port.item(int(k))
ported = len(port_rows) / (time.perf_counter() - started)
_result = {{"seconds": 0.0, "native": native, "port": ported}}
"""


GOAL_BUILD_S, GOAL_BUILD_PEAK_MB, GOAL_EXPORT_S = 60.0, 6144.0, 30.0  # issue 10, point 6


def make_inputs(workdir: Path, minutes: float) -> list[str]:
    """The six recordings as per-segment CSVs named as NGSIM names them (cached)."""
    raw = workdir / f"raw-{minutes:g}min"
    raw.mkdir(parents=True, exist_ok=True)
    paths = []
    for seed, (location, recording, name) in enumerate(RECORDINGS):
        path = raw / f"trajectories-{name}.csv"
        if not path.exists():
            config = SynthConfig(location=location, minutes=minutes, seed=seed, recording=recording)
            write_recording(simulate(config), path, fmt="csv")
        paths.append(str(path))
    return paths


def main() -> None:
    """Run the benchmark and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=15.0)
    parser.add_argument("--workdir", type=Path, default=Path("bench-out/cslstm"))
    parser.add_argument("--port-rows", type=int, default=3000)
    args = parser.parse_args()
    args.workdir.mkdir(parents=True, exist_ok=True)
    paths = make_inputs(args.workdir, args.minutes)
    out, mats = args.workdir / "build", args.workdir / "mat"
    scan = in_child(SCAN.format(paths=paths))
    built = in_child(BUILD.format(paths=paths, out=str(out)))
    exported = in_child(EXPORT.format(build=str(out), out=str(mats)))
    root = str(Path(__file__).resolve().parent.parent)
    loader = in_child(
        LOADER.format(
            root=root, build=str(out), mat=str(mats / "ValSet.mat"), port_rows=args.port_rows
        )
    )
    shutil.rmtree(mats, ignore_errors=True)
    shutil.rmtree(out, ignore_errors=True)
    native, port = loader.result["native"], loader.result["port"]
    print(f"six recordings, {scan.result['rows']:,} rows, {built.result['samples']:,} samples")
    print()
    print(f"{'':22s}{'seconds':>10s}{'/ scan':>10s}{'peak MB':>10s}")
    print(f"{'DuckDB parse (scan)':22s}{scan.seconds:>10.2f}{1:>10.2f}{scan.peak_rss_mb:>10,.0f}")
    print(
        f"{'build --preset cslstm':22s}{built.seconds:>10.2f}"
        f"{built.seconds / scan.seconds:>10.2f}{built.peak_rss_mb:>10,.0f}"
        f"   (goal < {GOAL_BUILD_S:g} s, < {GOAL_BUILD_PEAK_MB:g} MB)"
    )
    print(
        f"{'export cslstm-mat':22s}{exported.seconds:>10.2f}"
        f"{exported.seconds / scan.seconds:>10.2f}{exported.peak_rss_mb:>10,.0f}"
        f"   (goal < {GOAL_EXPORT_S:g} s)"
    )
    print()
    print(
        f"loader: native {native:,.0f} samples/s, per-row port {port:,.0f} samples/s,"
        f" ratio {native / port:.1f}x   (goal >= 20x)"
    )
    print()
    rows_m = scan.result["rows"] / 1e6
    save_rows(
        "cslstm",
        [
            GoalRow(
                benchmark="cslstm build",
                case=f"6 recordings ({rows_m:.2f} M rows) vs parse",
                floor_s=scan.seconds,
                measured_s=built.seconds,
                peak_mb=built.peak_rss_mb,
                goal=f"< {GOAL_BUILD_S:g} s, < {GOAL_BUILD_PEAK_MB:g} MB",
                met=built.seconds < GOAL_BUILD_S and built.peak_rss_mb < GOAL_BUILD_PEAK_MB,
            ),
            GoalRow(
                benchmark="cslstm export",
                case="cslstm-mat, three .mat files",
                floor_s=scan.seconds,
                measured_s=exported.seconds,
                peak_mb=exported.peak_rss_mb,
                goal=f"< {GOAL_EXPORT_S:g} s",
                met=exported.seconds < GOAL_EXPORT_S,
            ),
        ],
        load_average(),
    )


if __name__ == "__main__":
    main()
