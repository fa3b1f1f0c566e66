"""Runs the SQL pipeline on an in-memory tracks table, for tests that skip the files."""

from __future__ import annotations

import duckdb
import polars as pl

from ngsim_pipeline.params import PAPER_PRESET, BuildParams
from ngsim_pipeline.pipeline import run_pipeline

CANONICAL_TYPES = {
    "segment": "varchar",
    "location": "varchar",
    "vehicle_id": "integer",
    "frame_id": "integer",
    "total_frames": "integer",
    "global_time": "bigint",
    "local_x": "double",
    "local_y": "double",
    "global_x": "double",
    "global_y": "double",
    "v_length": "double",
    "v_width": "double",
    "v_class": "integer",
    "v_vel": "double",
    "v_acc": "double",
    "lane_id": "integer",
    "preceding": "integer",
    "following": "integer",
    "space_headway": "double",
    "time_headway": "double",
}


def run_sql_pipeline(
    tracks: pl.DataFrame, params: BuildParams = PAPER_PRESET, source_shape: str = "txt"
) -> duckdb.DuckDBPyConnection:
    """A connection holding every relation of sql/ computed from `tracks`."""
    con = duckdb.connect()
    con.register("tracks_input", tracks.to_arrow())
    columns = ", ".join(f"{name}::{kind} as {name}" for name, kind in CANONICAL_TYPES.items())
    con.execute(f"create table tracks as select {columns} from tracks_input")
    con.execute(
        "create table ingest_report as select segment, any_value(location) as location,"
        " $shape as source_shape from tracks group by segment",
        {"shape": source_shape},
    )
    run_pipeline(con, params)
    return con
