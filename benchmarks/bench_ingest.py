"""Ingest speed and memory against a bare DuckDB ``count(*)`` scan of the same file.

Makes a 15-minute US-101-sized file (about 1.2 M rows: vehicles on consecutive frames, ids
shifted per copy) in each shape asked for, then times in fresh child processes, best of
``--repeat``:

- scan:   ``select count(*) from read_csv(file)`` (DuckDB's own reader, nothing kept);
- load:   ``create table t as select * from read_csv(file)`` in a new database file, the
  least that any ingest into DuckDB does (for scale: it converts and stores every value);
- ingest: ``ngsim_pipeline.ingest.ingest(file, db)`` (detect, read, check, segment, dedup,
  order, write the database file).

Prints the ingest time as a ratio to the scan and to the typed load (goal, issue 11:
within 1.2x the load) and the peak resident memory of each child (``VmHWM``).
Run: ``python benchmarks/bench_ingest.py [--rows N] [--shape csv|txt|all]``.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import duckdb
from _goals import GoalRow, load_average, save_rows

ROWS_PER_VEHICLE = 600
US101_T0 = 1118846978500

# One row per (vehicle, frame); values move along like a car would, ids shift per vehicle.
_ROWS_SQL = """
    select
        v as vehicle_id, v * 3 + k as frame_id, {per} as total_frames,
        {t0} + 100 * (v * 3 + k) as global_time,
        round(6 + 12 * (v % 5) + 0.3 * sin(k / 7.0), 3)::DOUBLE as local_x,
        round(0.5 + 3.25 * k, 3)::DOUBLE as local_y,
        round(6451000 + 2.4 * k, 3)::DOUBLE as global_x,
        round(1873000 - 2.2 * k, 3)::DOUBLE as global_y,
        15.5::DOUBLE as v_length, 6.0::DOUBLE as v_width, 2 as v_class,
        round(32.5 + (k % 9) * 0.25, 2)::DOUBLE as v_vel, 0.0::DOUBLE as v_acc,
        1 + v % 5 as lane_id, greatest(v - 5, 0) as preceding, v + 5 as following,
        (55 + (k % 13))::DOUBLE as space_headway, 1.75::DOUBLE as time_headway
    from range(1, $vehicles + 1) as vs(v), range(0, {per}) as ks(k)
"""
_TXT_FORMAT = (
    "'%5d %5d %5d %14d %9.3f %9.3f %12.3f %12.3f %5.1f %4.1f %3d %6.2f %6.2f %4d %5d %5d "
    "%7.2f %8.2f '"
)
_CSV_HEADER = (
    "Vehicle_ID,Frame_ID,Total_Frames,Global_Time,Local_X,Local_Y,Global_X,Global_Y,v_Length,"
    "v_Width,v_Class,v_Vel,v_Acc,Lane_ID,Preceeding,Following,Space_Hdwy,Time_Hdwy"
)


def make_file(folder: Path, shape: str, rows: int) -> Path:
    """Write a per-segment file of about ``rows`` rows in ``shape`` ("csv" or "txt")."""
    vehicles = max(1, rows // ROWS_PER_VEHICLE)
    sql = _ROWS_SQL.format(per=ROWS_PER_VEHICLE, t0=US101_T0)
    path = folder / f"trajectories-0750am-0805am.{shape}"
    con = duckdb.connect()
    con.execute(f"create table r as {sql} order by vehicle_id, frame_id", {"vehicles": vehicles})
    if shape == "csv":
        con.execute("copy (select * from r) to '" + str(path) + "' (header false, delimiter ',')")
        body = path.read_bytes()
        path.write_bytes(_CSV_HEADER.encode() + b"\n" + body)
    else:
        cols = ", ".join([d[0] for d in con.execute("select * from r limit 0").description])
        con.execute(
            f"copy (select printf({_TXT_FORMAT}, {cols}) from r) to '{path}'"
            " (header false, quote '', delimiter '\x01')"
        )
    con.close()
    return path


def _peak_mib() -> float:
    """Peak resident memory of this process (VmHWM: ru_maxrss survives exec on Linux)."""
    status = Path("/proc/self/status")
    if status.exists():
        for line in status.read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _child(kind: str, path: str, db: str) -> None:
    from ngsim_pipeline.ingest import ingest  # imported before the clock starts, like duckdb

    start = time.perf_counter()
    if kind == "scan":
        con = duckdb.connect()
        con.execute("select count(*) from read_csv($p)", {"p": path}).fetchone()
        con.close()
    elif kind == "load":
        Path(db).unlink(missing_ok=True)
        con = duckdb.connect(db)
        con.execute("create table t as select * from read_csv($p)", {"p": path})
        con.close()
    else:
        ingest([path], db)
    seconds = time.perf_counter() - start
    print(json.dumps({"seconds": seconds, "peak_mib": _peak_mib()}))


def _measure(kind: str, path: Path, db: Path, repeat: int) -> dict:
    best: dict | None = None
    for _ in range(repeat):
        out = subprocess.run(
            [sys.executable, __file__, "--child", kind, str(path), str(db)],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        got = json.loads(out.strip().splitlines()[-1])
        if best is None or got["seconds"] < best["seconds"]:
            best = got
    assert best is not None
    return best


def main() -> None:
    """Build the files, time scan and ingest, print the ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=1_200_000)
    parser.add_argument("--shape", choices=("csv", "txt", "all"), default="all")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _child(*args.child)
        return
    shapes = ("csv", "txt") if args.shape == "all" else (args.shape,)
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-ingest-") as tmp:
        folder = Path(tmp)
        for shape in shapes:
            path = make_file(folder, shape, args.rows)
            db = folder / f"{shape}.duckdb"
            scan = _measure("scan", path, db, args.repeat)
            load = _measure("load", path, folder / "load.duckdb", args.repeat)
            ing = _measure("ingest", path, db, args.repeat)
            with duckdb.connect(str(db), read_only=True) as con:
                n = con.execute("select count(*) from tracks").fetchone()[0]
            size_mib = path.stat().st_size / 2**20
            print(
                f"{shape}: {n:,} rows, {size_mib:,.0f} MiB\n"
                f"  scan   {scan['seconds']:6.2f} s  peak {scan['peak_mib']:6,.0f} MiB\n"
                f"  load   {load['seconds']:6.2f} s  peak {load['peak_mib']:6,.0f} MiB\n"
                f"  ingest {ing['seconds']:6.2f} s  peak {ing['peak_mib']:6,.0f} MiB"
                f"  {n / ing['seconds']:,.0f} rows/s\n"
                f"  ingest / scan = {ing['seconds'] / scan['seconds']:.2f}x (goal <= 2x),"
                f" ingest / load = {ing['seconds'] / load['seconds']:.2f}x (goal <= 1.2x)"
            )
            rows.append(
                GoalRow(
                    benchmark="ingest",
                    case=f"{shape} ({n / 1e6:.2f} M rows) vs typed load",
                    floor_s=load["seconds"],
                    measured_s=ing["seconds"],
                    peak_mb=ing["peak_mib"],
                    goal="<= 1.2x typed load",
                    met=ing["seconds"] <= 1.2 * load["seconds"],
                )
            )
    save_rows("ingest", rows, load_average())


if __name__ == "__main__":
    main()
