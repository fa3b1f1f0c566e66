"""What ingest's checks of the shipped files cost: cut files, cut vehicles, reused ids.

Makes bench_ingest's 15-minute US-101-sized file (about 1.2 M rows) in each shape, plus a
copy of the CSV in which every 50th vehicle takes the id of another (its rows moved 70 s
later and listed first, so the id steps back in time in the file), then times in fresh
child processes, best of ``--repeat``: ``ingest`` with the checks
(``sources/integrity.py``), and ``ingest`` with them replaced by no-ops. Prints the ratio
and the peak memory of each child.
Run: ``python benchmarks/bench_integrity.py [--rows N] [--repeat N]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import duckdb

HERE = str(Path(__file__).resolve().parent)
sys.path.insert(0, HERE)
from _measure import in_child  # noqa: E402
from bench_ingest import make_file  # noqa: E402

# `without`: the checks replaced by no-ops that leave what the rest of ingest reads. The
# child reports its own peak (VmHWM): ru_maxrss would carry the parent's over the exec.
INGEST = """
import sys, time
sys.path.insert(0, {here!r})
from bench_ingest import _peak_mib
import ngsim_pipeline.ingest.load as ingest_module
from ngsim_pipeline.ingest import ingest
if {without!r}:
    ingest_module.find_runs = lambda con, *a, **k: con.execute(
        "create or replace table id_runs as select 1 as id_run"
    )
    ingest_module.segment_findings = lambda con, rows, files, limit: {{
        seg: {{"truncated_at_row_limit": False, "vehicles_cut": [], "ids_with_gaps": 0}}
        for seg in files
    }}
started = time.perf_counter()
ingest([{path!r}], {db!r})
_result = {{"seconds": time.perf_counter() - started, "peak_mib": _peak_mib()}}
"""


def _reused_copy(path: Path) -> Path:
    """The CSV with every 50th vehicle under the id of another, 70 s later, listed first."""
    out = path.with_name("reused") / path.name
    out.parent.mkdir()
    con = duckdb.connect()
    con.execute(
        f"""
        copy (
            select * replace (
                case when reused then vehicle_id - 25 else vehicle_id end as vehicle_id,
                case when reused then frame_id + 700 else frame_id end as frame_id,
                case when reused then global_time + 70000 else global_time end as global_time
            )
            from (select *, vehicle_id % 50 = 0 as reused from read_csv($p, header = true))
            order by not reused, vehicle_id, frame_id
        ) to '{out}' (header true, delimiter ',')
        """,
        {"p": str(path)},
    )
    con.close()
    return out


def _best(path: Path, db: Path, *, without: bool, repeat: int):
    runs = [
        in_child(INGEST.format(here=HERE, without=without, path=str(path), db=str(db)))
        for _ in range(repeat)
    ]
    return min(runs, key=lambda m: m.seconds)


def main() -> None:
    """Build the files, time ingest with and without the checks, print the ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=1_200_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-integrity-") as tmp:
        folder = Path(tmp)
        csv = make_file(folder, "csv", args.rows)
        files = {"csv": csv, "txt": make_file(folder, "txt", args.rows)}
        files["csv, ids reused"] = _reused_copy(csv)
        for label, path in files.items():
            db = folder / "out.duckdb"
            without = _best(path, db, without=True, repeat=args.repeat)
            with_checks = _best(path, db, without=False, repeat=args.repeat)
            with duckdb.connect(str(db), read_only=True) as con:
                n, gaps = con.execute(
                    "select sum(rows), sum(ids_with_gaps) from ingest_report"
                ).fetchone()
            print(
                f"{label}: {n:,} rows, {gaps:,} ids with gaps\n"
                f"  ingest without checks {without.seconds:6.2f} s"
                f"  peak {without.result['peak_mib']:6,.0f} MiB\n"
                f"  ingest with checks    {with_checks.seconds:6.2f} s"
                f"  peak {with_checks.result['peak_mib']:6,.0f} MiB\n"
                f"  with / without = {with_checks.seconds / without.seconds:.2f}x"
            )


if __name__ == "__main__":
    main()
