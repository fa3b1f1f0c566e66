"""Runs the SQL pipeline on an in-memory tracks table, for tests that skip the files."""

from __future__ import annotations

import duckdb
import polars as pl

from ngsim_pipeline.columns import TRACKS_TYPES
from ngsim_pipeline.params import PAPER_PRESET, BuildParams
from ngsim_pipeline.pipeline import run_pipeline


def run_sql_pipeline(
    tracks: pl.DataFrame, params: BuildParams = PAPER_PRESET, source_shape: str = "txt"
) -> duckdb.DuckDBPyConnection:
    """A connection holding every relation of sql/ computed from `tracks`."""
    con = duckdb.connect()
    con.register("tracks_input", tracks.to_arrow())
    columns = ", ".join(f"{name}::{kind} as {name}" for name, kind in TRACKS_TYPES.items())
    con.execute(f"create table tracks as select {columns} from tracks_input")
    con.execute(
        "create table ingest_report as select segment, any_value(location) as location,"
        " $shape as source_shape from tracks group by segment",
        {"shape": source_shape},
    )
    run_pipeline(con, params)
    return con
