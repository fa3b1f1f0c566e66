"""Benchmark `ngsim build` (STP) against the floor: parsing the columns it needs, once.

For 1, 3 and 6 synthetic 15-minute NGSIM-sized recordings (three US-101, three I-80 from
`ngsim synth`), each in a fresh process and back to back, times

- the floor: a fresh Python process that parses only the columns the selection needs
  (`create table as select <those columns> from read_csv(...)` in an in-memory DuckDB);
- the build: `ngsim_pipeline.build.build` of the same files (ingest, SQL, shards,
  manifest, `inspect.duckdb`, atomic publish);

and prints the ratio, the build's peak resident memory and, for one recording, seconds
per phase and the slowest relations. With `--baseline SRC` (a source tree of an earlier
commit, e.g. `git archive <commit> | tar -x -C bench-out/before-src`), the same build
with that code runs between the two, so before and after meet the same machine load.
Goals (issue 11): 1 recording within 3x its floor, six within 3x their floor, peak under
4 GB, cost linear in rows.

    python benchmarks/bench_build.py [--minutes 15] [--counts 1,3,6] [--baseline SRC]
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from _goals import GoalRow, load_average, save_rows
from _measure import in_child

from ngsim_pipeline.synth import SynthConfig, simulate, write_recording

# The columns the selection and the arrays read (int_tracks_ordered), as the CSV names them.
NEEDED_COLUMNS = (
    "Vehicle_ID, Frame_ID, Lane_ID, Local_X, Local_Y, Preceeding, Following, v_Length, v_Width"
)

FLOOR = """
import time, duckdb
paths = {paths!r}
started = time.perf_counter()
con = duckdb.connect()
con.execute("create table t as select {columns} from read_csv($p)", {{"p": paths}})
rows = con.execute("select count(*) from t").fetchall()[0][0]
_result = {{"seconds": time.perf_counter() - started, "rows": rows}}
"""

BUILD = """
import sys, time
sys.path.insert(0, {src!r})
from ngsim_pipeline.build import build
started = time.perf_counter()
result = build({paths!r}, {out!r}, force=True, progress=False)
_result = {{"seconds": time.perf_counter() - started,
           "samples": result.manifest["counts"]["samples"],
           "phases": getattr(result, "phase_seconds", ()),
           "relations": [(r.name, r.seconds) for r in result.relation_runs]}}
"""

# (location, recording) of the six NGSIM recordings, in the order the counts take them.
RECORDINGS = (
    ("us-101", 0),
    ("us-101", 1),
    ("us-101", 2),
    ("i-80", 0),
    ("i-80", 1),
    ("i-80", 2),
)


def make_inputs(workdir: Path, minutes: float, recordings: int) -> list[str]:
    """Synthetic per-segment CSVs of the first `recordings` NGSIM recordings (cached)."""
    from ngsim_pipeline.synth.api import default_file_name

    raw = workdir / f"raw-{minutes:g}min"
    raw.mkdir(parents=True, exist_ok=True)
    paths = []
    for location, recording in RECORDINGS[:recordings]:
        path = raw / default_file_name(location, recording, "csv")
        if not path.exists():
            config = SynthConfig(
                location=location, minutes=minutes, seed=recording, recording=recording
            )
            write_recording(simulate(config), path, fmt="csv")
        paths.append(str(path))
    return paths


def print_profile(result: dict) -> None:
    """Seconds per phase and the slowest relations of one build."""
    phases = ", ".join(f"{name} {seconds:.2f}" for name, seconds in result["phases"])
    print(f"  phases (s): {phases}")
    slowest = sorted(result["relations"], key=lambda kv: -kv[1])[:6]
    print("  slowest relations (s): " + ", ".join(f"{k} {v:.2f}" for k, v in slowest))


def main() -> None:
    """Run the benchmark and print its goal table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=15.0)
    parser.add_argument("--counts", default="1,3,6", help="numbers of recordings to build")
    parser.add_argument("--workdir", type=Path, default=Path("bench-out/build"))
    parser.add_argument("--baseline", type=Path, help="source tree of the code to compare with")
    args = parser.parse_args()
    here = str(Path(__file__).resolve().parent.parent)
    args.workdir.mkdir(parents=True, exist_ok=True)
    rows, measured = [], []
    for n in (int(c) for c in args.counts.split(",")):
        paths = make_inputs(args.workdir, args.minutes, n)
        floor = in_child(FLOOR.format(paths=paths, columns=NEEDED_COLUMNS))
        out = args.workdir / f"build-{n}x"
        before = None
        if args.baseline is not None:
            src = str(args.baseline.resolve())
            before = in_child(BUILD.format(src=src, paths=paths, out=str(out)))
            shutil.rmtree(out, ignore_errors=True)
        built = in_child(BUILD.format(src=here, paths=paths, out=str(out)))
        shutil.rmtree(out, ignore_errors=True)
        measured.append((n, floor, built))
        ratio = built.seconds / floor.seconds
        print(
            f"{n} recording(s): {floor.result['rows']:,} rows, floor {floor.seconds:.2f} s,"
            f" build {built.seconds:.2f} s ({built.result['samples']:,} samples),"
            f" ratio {ratio:.2f}x, peak {built.peak_rss_mb:,.0f} MB, load {load_average()}"
        )
        print(
            f"  CPU seconds: floor {floor.cpu_seconds:.2f}, build {built.cpu_seconds:.2f}"
            f" ({built.cpu_seconds / floor.cpu_seconds:.2f}x)"
        )
        if before is not None:
            print(
                f"  baseline: build {before.seconds:.2f} s ({before.seconds / floor.seconds:.2f}x"
                f" the floor), peak {before.peak_rss_mb:,.0f} MB;"
                f" now {before.seconds / built.seconds:.2f}x faster;"
                f" CPU seconds {before.cpu_seconds:.2f} before, {built.cpu_seconds:.2f} now"
            )
            rows.append(
                GoalRow(
                    benchmark="stp before",
                    case=f"{n} x {args.minutes:g} min, baseline code",
                    floor_s=floor.seconds,
                    measured_s=before.seconds,
                    peak_mb=before.peak_rss_mb,
                    goal="(for comparison)",
                    met=before.seconds <= 3 * floor.seconds,
                )
            )
        print_profile(built.result)
        rows.append(
            GoalRow(
                benchmark="stp build",
                case=f"{n} x {args.minutes:g} min ({floor.result['rows'] / 1e6:.2f} M rows)",
                floor_s=floor.seconds,
                measured_s=built.seconds,
                peak_mb=built.peak_rss_mb,
                goal="<= 3x floor, < 4096 MB",
                met=ratio <= 3 and built.peak_rss_mb < 4096,
            )
        )
    if len(measured) > 1:
        (n0, _, first), (n1, _, last) = measured[0], measured[-1]
        print(
            f"growth {n0} -> {n1} recordings: time x{last.seconds / first.seconds:.2f},"
            f" memory x{last.peak_rss_mb / first.peak_rss_mb:.2f} (linear: x{n1 / n0:g})"
        )
    save_rows("stp_build", rows, load_average())


if __name__ == "__main__":
    main()
