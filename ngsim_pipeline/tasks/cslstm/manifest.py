"""The CS-LSTM manifest's sections: recordings and their ds_id, counts, split bounds, tracks."""

from __future__ import annotations

from typing import Any

import duckdb

from ngsim_pipeline.manifest_sections import ingest_faults, rows_of
from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.tasks.cslstm.shards import cslstm_tracks_schema

COUNTS_RELATION = "cslstm_counts"

_CSLSTM_COUNT_COLUMNS = (
    "n_rows",
    "n_vehicles",
    "n_samples",
    "dropped_track_too_short",
    "dropped_history_too_short",
    "dropped_future_too_short",
    "lat_keep",
    "lat_left",
    "lat_right",
    "lon_normal",
    "lon_braking",
    "occupied_cells",
    "samples_without_neighbours",
)


def cslstm_counts_from(con: duckdb.DuckDBPyConnection) -> dict[str, Any]:
    """Rows, samples, labels and grid occupancy per recording and split, and in total."""
    by_recording: dict[str, dict[str, dict[str, int]]] = {}
    totals = dict.fromkeys(_CSLSTM_COUNT_COLUMNS, 0)
    by_split: dict[str, int] = {}
    columns = ", ".join(_CSLSTM_COUNT_COLUMNS)
    for segment, split, *values in rows_of(
        con, f"select segment, split, {columns} from {COUNTS_RELATION} order by ds_id, split"
    ):
        counts = {k: int(v) for k, v in zip(_CSLSTM_COUNT_COLUMNS, values, strict=True)}
        by_recording.setdefault(segment, {})[split] = counts
        by_split[split] = by_split.get(split, 0) + counts["n_samples"]
        totals = {k: totals[k] + counts[k] for k in totals}
    return {
        "samples": totals["n_samples"],
        "samples_by_split": dict(sorted(by_split.items())),
        "totals": totals,
        "by_recording": by_recording,
        **ingest_faults(con),
    }


def cslstm_split_from(con: duckdb.DuckDBPyConnection, params: BuildParams) -> dict[str, Any]:
    """The protocol's split bounds per recording (top id, ul1, ul2)."""
    bounds = {
        segment: {"ds_id": int(ds), "top_id": int(top), "ul1": int(ul1), "ul2": int(ul2)}
        for segment, ds, top, ul1, ul2 in rows_of(
            con,
            "select distinct s.segment, v.ds_id, v.top_id, v.ul1, v.ul2"
            " from int_cslstm_vehicle_splits v join stg_cslstm_segments s using (ds_id)"
            " order by v.ds_id",
        )
    }
    return {
        "method": "cslstm",
        "train_upto": params.cslstm_train_upto,
        "val_upto": params.cslstm_val_upto,
        "bounds": bounds,
    }


def _cslstm_segments(con: duckdb.DuckDBPyConnection) -> list[dict[str, Any]]:
    return [
        {
            "segment": s,
            "location": loc,
            "source_shape": shape,
            "is_built": bool(built),
            "ds_id": None if ds is None else int(ds),
            "skip_reason": reason,
        }
        for s, loc, shape, built, ds, reason in rows_of(
            con,
            "select segment, location, source_shape, is_built, ds_id, skip_reason"
            " from stg_cslstm_segments order by 1",
        )
    ]


def cslstm_sections(con: duckdb.DuckDBPyConnection, params: BuildParams) -> dict[str, Any]:
    """Segments with their ds_id, counts, split bounds and the tracks files' columns."""
    return {
        "segments": _cslstm_segments(con),
        "counts": cslstm_counts_from(con),
        "split": cslstm_split_from(con, params),
        "tracks_columns": {field.name: str(field.type) for field in cslstm_tracks_schema()},
    }


def cslstm_derived_params(params: BuildParams) -> dict[str, Any]:
    """What the manifest's params add for a CS-LSTM build: the grid's cells."""
    return {"grid_cells": 3 * params.cslstm_grid_cells_per_lane}
