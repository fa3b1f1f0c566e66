"""The build's manifest.json: parameters, inputs, funnel and counts, byte-reproducible."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import duckdb

from ngsim_pipeline import quality
from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.shards import (
    SCHEMA_VERSION,
    ShardFile,
    cslstm_tracks_schema,
    params_fingerprint,
    shard_schema,
)
from ngsim_pipeline.sources.integrity import RUNS

MANIFEST_NAME = "manifest.json"
FUNNEL_CRITERIA = ("T1", "T2", "T3", "T4", "T5")


def _rows(con: duckdb.DuckDBPyConnection, query: str) -> list[tuple]:
    return con.execute(query).fetchall()


def funnel_from(con: duckdb.DuckDBPyConnection) -> dict[str, dict[str, int]]:
    """segment -> vehicles, then the vehicles still selected after T1 .. T5."""
    funnel = {}
    for segment, vehicles, *after in _rows(
        con,
        "select segment, vehicles, t1_vehicles, t2_vehicles, t3_vehicles, t4_vehicles,"
        " t5_vehicles from int_funnel order by segment",
    ):
        funnel[segment] = {"vehicles": int(vehicles)} | {
            criterion: int(n) for criterion, n in zip(FUNNEL_CRITERIA, after, strict=True)
        }
    return funnel


def _ingest_faults(con: duckdb.DuckDBPyConnection) -> dict[str, int]:
    """Duplicates and conflicts that ingest dropped, over the built segments."""
    ingest_columns = {row[0] for row in _rows(con, "describe ingest_report")}
    faults = {}
    for column in ("duplicate_rows_dropped", "conflicting_rows"):
        if column in ingest_columns:
            ((total,),) = _rows(
                con,
                f"select coalesce(sum(r.{column}), 0) from ingest_report r"
                " semi join stg_segments s on r.segment = s.segment and s.is_built",
            )
            faults[column] = int(total)
    return faults


_FINDINGS = ("source_files", "truncated_at_row_limit", "vehicles_cut", "ids_with_gaps")


def segment_findings_from(con: duckdb.DuckDBPyConnection) -> dict[str, dict[str, Any]]:
    """segment -> the traps ingest found (sources/integrity.py) and the targets they touch.

    ``targets_with_reused_ids``: the targets (ids as in ``tracks``) whose NGSIM id has more
    than one run. A key is None where the ingested database predates the check.
    """
    present = {row[0] for row in _rows(con, "describe ingest_report")}
    tables = {row[0] for row in _rows(con, "show tables")}
    picked = ", ".join(c if c in present else f"null as {c}" for c in _FINDINGS)
    findings = {
        seg: dict(zip(_FINDINGS, values, strict=True))
        for seg, *values in _rows(con, f"select segment, {picked} from ingest_report")
    }
    targets: dict[str, list[int]] = {}
    if RUNS in tables:
        for seg, ids in _rows(
            con,
            f"""
            select t.segment, list_sort(list(t.vehicle_id))
            from int_targets_selected as t
            semi join (
                select r.segment, r.track_id from {RUNS} as r
                semi join (
                    select segment, vehicle_id from {RUNS} where id_run > 1
                ) as reused using (segment, vehicle_id)
            ) as runs on t.segment = runs.segment and t.vehicle_id = runs.track_id
            where t.is_target
            group by t.segment
            """,
        ):
            targets[seg] = [int(i) for i in ids]
    for seg, found in findings.items():
        if found["vehicles_cut"] is not None:
            found["vehicles_cut"] = [int(i) for i in found["vehicles_cut"]]
        found["targets_with_reused_ids"] = targets.get(seg, []) if RUNS in tables else None
    return findings


def _by_split(con: duckdb.DuckDBPyConnection) -> dict[str, int]:
    rows = _rows(con, "select split, count(*) from int_sample_splits group by 1 order by 1")
    return {split: int(n) for split, n in rows}


def mtp_counts_from(con: duckdb.DuckDBPyConnection) -> dict[str, Any]:
    """Sample, split, node and data-fault counts of a finished MTP pipeline."""
    ((n_samples, targets, surrounding, dropped),) = _rows(
        con,
        "select count(*), coalesce(sum(n_targets), 0), coalesce(sum(n_surrounding), 0),"
        " coalesce(sum(surrounding_dropped), 0) from int_mtp_samples",
    )
    ((n_egos,),) = _rows(con, "select count(*) from int_mtp_egos")
    not_targets = _rows(
        con,
        "select not_target_reason, count(*) from int_mtp_targets"
        " where not is_target group by 1 order by 1",
    )
    return {
        "samples": int(n_samples),
        "samples_by_split": _by_split(con),
        "ego_frames": int(n_egos),
        "targets": int(targets),
        "surrounding": int(surrounding),
        "surrounding_dropped": int(dropped),
        "ego_slots_not_targets": {reason: int(n) for reason, n in not_targets},
        **_ingest_faults(con),
    }


def counts_from(con: duckdb.DuckDBPyConnection) -> dict[str, Any]:
    """Sample, split, rejection, slot and data-fault counts of a finished pipeline."""
    ((n_samples, empty_slots, missing_ids),) = _rows(
        con,
        "select count(*), coalesce(sum(8 - n_neighbours), 0),"
        " (select coalesce(sum(n_neighbours_missing_at_t), 0) from int_candidates_judged)"
        " from int_samples",
    )
    rejected = dict(
        _rows(
            con,
            "select reject_reason, count(*) from int_candidates_judged"
            " where not is_sample group by 1 order by 1",
        )
    )
    ((n_candidates,),) = _rows(con, "select count(*) from int_candidates")
    return {
        "samples": int(n_samples),
        "samples_by_split": _by_split(con),
        "candidates": int(n_candidates),
        "candidates_rejected": {k: int(v) for k, v in rejected.items()},
        "empty_slots": int(empty_slots),
        "neighbour_ids_missing_at_t": int(missing_ids),
        **_ingest_faults(con),
    }


def split_from(con: duckdb.DuckDBPyConnection, params: BuildParams) -> dict[str, Any]:
    """How the split was drawn, including whether validation fell back to the paper's share."""
    ((n_val, n_test, fell_back),) = _rows(
        con, "select n_val, n_test, is_val_fallback from int_split_sizes"
    )
    return {
        "method": params.split,
        "seed": params.seed,
        "requested_val_size": params.val_size,
        "requested_test_size": params.test_size,
        "n_val": int(n_val),
        "n_test": int(n_test),
        "val_fell_back_to_paper_share": bool(fell_back),
    }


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
    for segment, split, *values in _rows(
        con, f"select segment, split, {columns} from cslstm_counts order by ds_id, split"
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
        **_ingest_faults(con),
    }


def cslstm_split_from(con: duckdb.DuckDBPyConnection, params: BuildParams) -> dict[str, Any]:
    """The protocol's split bounds per recording (top id, ul1, ul2)."""
    bounds = {
        segment: {"ds_id": int(ds), "top_id": int(top), "ul1": int(ul1), "ul2": int(ul2)}
        for segment, ds, top, ul1, ul2 in _rows(
            con,
            "select distinct s.segment, v.ds_id, v.top_id, v.ul1, v.ul2"
            " from int_cslstm_vehicle_splits v join int_cslstm_segments s using (ds_id)"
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
        for s, loc, shape, built, ds, reason in _rows(
            con,
            "select segment, location, source_shape, is_built, ds_id, skip_reason"
            " from int_cslstm_segments order by 1",
        )
    ]


def build_manifest(
    *,
    con: duckdb.DuckDBPyConnection,
    params: BuildParams,
    inputs: Sequence[dict[str, Any]],
    shards: Sequence[ShardFile],
    package_version: str,
    tracks: Sequence[ShardFile] = (),
) -> dict[str, Any]:
    """Everything a reader of the shards needs to know about how they were made."""
    if params.task == "cslstm":
        return _cslstm_manifest(con, params, inputs, shards, package_version, tracks)
    findings = segment_findings_from(con)
    segments = [
        {"segment": s, "location": loc, "source_shape": shape, "is_built": bool(built)}
        | findings.get(s, {})
        for s, loc, shape, built in _rows(
            con,
            "select segment, location, source_shape, is_built from stg_segments order by 1",
        )
    ]
    schema = shard_schema(params)
    return {
        "schema_version": SCHEMA_VERSION,
        "task": params.task,
        "package": {"name": "ngsim-pipeline", "version": package_version},
        "params": quality.fingerprint_fields(params)
        | {"history_points": params.history_points, "future_points": params.future_points},
        "params_sha256": params_fingerprint(params),
        "inputs": sorted(inputs, key=lambda item: item["name"]),
        "segments": segments,
        "funnel": funnel_from(con),
        "counts": counts_from(con) if params.task == "stp" else mtp_counts_from(con),
        "split": split_from(con, params),
        "shards": [{"name": f.name, "rows": f.rows, "sha256": f.sha256} for f in shards],
        "columns": {field.name: str(field.type) for field in schema},
    }


def _cslstm_manifest(
    con: duckdb.DuckDBPyConnection,
    params: BuildParams,
    inputs: Sequence[dict[str, Any]],
    shards: Sequence[ShardFile],
    package_version: str,
    tracks: Sequence[ShardFile],
) -> dict[str, Any]:
    """The manifest of a CS-LSTM build: as the others, plus ds_ids, bounds and tracks files."""
    schema = shard_schema(params)
    return {
        "schema_version": SCHEMA_VERSION,
        "task": params.task,
        "package": {"name": "ngsim-pipeline", "version": package_version},
        "params": quality.fingerprint_fields(params)
        | {
            "history_points": params.history_points,
            "future_points": params.future_points,
            "grid_cells": 3 * params.cslstm_grid_cells_per_lane,
        },
        "inputs": sorted(inputs, key=lambda item: item["name"]),
        "segments": _cslstm_segments(con),
        "counts": cslstm_counts_from(con),
        "split": cslstm_split_from(con, params),
        "shards": [{"name": f.name, "rows": f.rows, "sha256": f.sha256} for f in shards],
        "tracks": [{"name": f.name, "rows": f.rows, "sha256": f.sha256} for f in tracks],
        "columns": {field.name: str(field.type) for field in schema},
        "tracks_columns": {field.name: str(field.type) for field in cslstm_tracks_schema()},
    }


def write_manifest(manifest: dict[str, Any], out_dir: Path) -> Path:
    """Write manifest.json with sorted keys and a trailing newline."""
    path = out_dir / MANIFEST_NAME
    # allow_nan=False: a NaN or infinity would make the file invalid JSON; fail instead.
    text = json.dumps(manifest, indent=2, sort_keys=True, allow_nan=False)
    path.write_text(text + "\n", encoding="utf-8")
    return path


def read_manifest(build_dir: Path) -> dict[str, Any]:
    """Load a build's manifest.json."""
    path = build_dir / MANIFEST_NAME
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise NgsimError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise NgsimError(f"{path}: not valid JSON, the build is damaged ({exc})") from None
    if not isinstance(manifest, dict) or "params" not in manifest:
        raise NgsimError(f"{path}: not an ngsim build manifest (no params)")
    return manifest
