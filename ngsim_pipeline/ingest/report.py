"""The ``ingest_report`` table: one row per segment, what was read, kept, dropped and found."""

from __future__ import annotations

import duckdb
import polars as pl

from ngsim_pipeline.ingest.tracks import TRACKS
from ngsim_pipeline.params import BuildParams

REPORT = "ingest_report"
REPORT_SCHEMA = {
    "segment": pl.Utf8,
    "location": pl.Utf8,
    "source_shape": pl.Utf8,
    "source_files": pl.List(pl.Utf8),
    "rows_read": pl.Int64,
    "rows": pl.Int64,
    "vehicles": pl.Int64,
    "first_frame": pl.Int32,
    "last_frame": pl.Int32,
    "lanes": pl.List(pl.Int32),
    "duplicate_rows_dropped": pl.Int64,
    "conflicting_rows": pl.Int64,
    "conflicting_keys": pl.Int64,
    # the traps of the shipped files (sources/integrity.py), and the settings they used
    "truncated_at_row_limit": pl.Boolean,
    "vehicles_cut": pl.List(pl.Int32),
    "ids_with_gaps": pl.Int64,
    "reused_id_max_gap_frames": pl.Int32,
    "split_reused_ids": pl.Boolean,
}
_SQL_TYPES = {
    pl.Utf8: "VARCHAR",
    pl.Int64: "BIGINT",
    pl.Int32: "INTEGER",
    pl.List(pl.Utf8): "VARCHAR[]",
    pl.List(pl.Int32): "INTEGER[]",
    pl.Boolean: "BOOLEAN",
}
_SEGMENT_STATS = f"""
    select segment, any_value(location), count(*), count(distinct vehicle_id),
        min(frame_id), max(frame_id), list_sort(list(distinct lane_id))
    from {TRACKS} group by segment order by segment
"""


def build_report(
    con: duckdb.DuckDBPyConnection,
    names: list[str],
    shapes: dict[str, str],
    read: dict[str, tuple[int, list[int]]],
    faults: dict[str, tuple[int, int, int]],
    findings: dict[str, dict],
    params: BuildParams,
) -> pl.DataFrame:
    """One report row per segment of ``tracks`` (rows read, kept, dropped; the traps found)."""
    rows = []
    for seg, loc, n, vehicles, first, last, lanes in con.execute(_SEGMENT_STATS).fetchall():
        rows_read, file_ids = read[seg]
        dup, conf, keys = faults.get(seg, (0, 0, 0))
        rows.append(
            {
                "segment": seg,
                "location": loc,
                "source_shape": shapes[seg],
                "source_files": [names[i] for i in sorted(file_ids)],
                "rows_read": rows_read,
                "rows": n,
                "vehicles": vehicles,
                "first_frame": first,
                "last_frame": last,
                "lanes": lanes,
                "duplicate_rows_dropped": dup,
                "conflicting_rows": conf,
                "conflicting_keys": keys,
                **findings[seg],
                "reused_id_max_gap_frames": params.reused_id_max_gap_frames,
                "split_reused_ids": params.split_reused_ids,
            }
        )
    return pl.DataFrame(rows, schema=REPORT_SCHEMA)


def store_report(con: duckdb.DuckDBPyConnection, report: pl.DataFrame) -> None:
    """Write the report as table ``ingest_report`` (values bound, not formatted)."""
    cols = ", ".join(f"{name} {_SQL_TYPES[dtype]}" for name, dtype in REPORT_SCHEMA.items())
    con.execute(f"create table {REPORT} ({cols})")
    marks = ", ".join("?" for _ in REPORT_SCHEMA)
    con.executemany(f"insert into {REPORT} values ({marks})", report.rows())
