"""Manifest sections more than one task writes: segments, funnel, ingest faults, the split."""

from __future__ import annotations

from typing import Any

import duckdb

from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.sources.integrity import RUNS

FUNNEL_CRITERIA = ("T1", "T2", "T3", "T4", "T5")


def rows_of(con: duckdb.DuckDBPyConnection, query: str) -> list[tuple]:
    return con.execute(query).fetchall()


def funnel_from(con: duckdb.DuckDBPyConnection) -> dict[str, dict[str, int]]:
    """segment -> vehicles, then the vehicles still selected after T1 .. T5."""
    funnel = {}
    for segment, vehicles, *after in rows_of(
        con,
        "select segment, vehicles, t1_vehicles, t2_vehicles, t3_vehicles, t4_vehicles,"
        " t5_vehicles from int_funnel order by segment",
    ):
        funnel[segment] = {"vehicles": int(vehicles)} | {
            criterion: int(n) for criterion, n in zip(FUNNEL_CRITERIA, after, strict=True)
        }
    return funnel


def ingest_faults(con: duckdb.DuckDBPyConnection) -> dict[str, int]:
    """Duplicates and conflicts that ingest dropped, over the built segments."""
    ingest_columns = {row[0] for row in rows_of(con, "describe ingest_report")}
    faults = {}
    for column in ("duplicate_rows_dropped", "conflicting_rows"):
        if column in ingest_columns:
            ((total,),) = rows_of(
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
    present = {row[0] for row in rows_of(con, "describe ingest_report")}
    tables = {row[0] for row in rows_of(con, "show tables")}
    picked = ", ".join(c if c in present else f"null as {c}" for c in _FINDINGS)
    findings = {
        seg: dict(zip(_FINDINGS, values, strict=True))
        for seg, *values in rows_of(con, f"select segment, {picked} from ingest_report")
    }
    targets: dict[str, list[int]] = {}
    if RUNS in tables:
        for seg, ids in rows_of(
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


def one_row_counts(con: duckdb.DuckDBPyConnection, relation: str) -> dict[str, Any]:
    """A task's one-row counts relation as a dict (map columns as dicts), plus ingest faults."""
    result = con.execute(f"select * from {relation}")
    names = [column[0] for column in result.description]
    (values,) = result.fetchall()
    return dict(zip(names, values, strict=True)) | ingest_faults(con)


def selection_segments(con: duckdb.DuckDBPyConnection) -> list[dict[str, Any]]:
    """The segments of an STP or MTP build: source, whether built, and what ingest found."""
    findings = segment_findings_from(con)
    return [
        {"segment": s, "location": loc, "source_shape": shape, "is_built": bool(built)}
        | findings.get(s, {})
        for s, loc, shape, built in rows_of(
            con,
            "select segment, location, source_shape, is_built from stg_segments order by 1",
        )
    ]


def split_from(con: duckdb.DuckDBPyConnection, params: BuildParams) -> dict[str, Any]:
    """How the split was drawn, including whether validation fell back to the paper's share."""
    ((n_val, n_test, fell_back),) = rows_of(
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
