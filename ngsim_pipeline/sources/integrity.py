"""What the shipped files hide: CSVs cut at a spreadsheet's row limit, and reused vehicle ids.

Two traps of the real data (``docs/data.md`` §1e):

* NGSIM's per-segment CSVs of US-101 stop at 1,048,575 data rows, a spreadsheet's row
  limit; the last vehicle in each has fewer rows than its ``Total_Frames``. The ``.txt``
  twin of each is complete.
* Inside one file an id can name several vehicles (Lankershim): within the id, time goes
  backwards in the file, or the id is absent for seconds between two stretches.

Both are found here, on ``tracks`` at the end of ingest, and reported per segment. An id's
**runs** are its stretches of rows in frame order that no long gap and no backward step
(in file order) separates; a vehicle seen once, however ragged, has one run. They are kept
in the table ``id_runs`` (one row per run), which ``ngsim explain`` shows. With
``split_reused_ids`` the second and later runs of an id become tracks of their own, under
the id ``vehicle_id + (run - 1) * SPLIT_ID_STRIDE``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import duckdb

from ngsim_pipeline.columns import COLUMNS
from ngsim_pipeline.errors import NgsimError

RUNS = "id_runs"
# Run k >= 2 of id v gets the id v + (k - 1) * SPLIT_ID_STRIDE: readable, and above every
# id NGSIM ships (a few thousand per recording).
SPLIT_ID_STRIDE = 1_000_000
_LISTED = 10  # ids named in a warning line; the report and the manifest hold them all


def find_runs(
    con: duckdb.DuckDBPyConnection,
    tracks: str,
    *,
    input_order: str | None,
    ordered_files: list[int],
    max_gap_frames: int,
) -> None:
    """Create ``id_runs`` from ``tracks``: one row per run of each (segment, vehicle_id).

    ``input_order`` is the column holding the rows' order in their files, or None where the
    rows are in (vehicle, frame) order already (then no step can go backwards). Backward
    steps count only in ``ordered_files`` (file indexes in ``_file_idx``): the combined CSV
    lists its rows in any order. Also leaves ``_ingest_totals`` (rows per vehicle and
    ``Total_Frames`` value) for :func:`segment_findings`.
    """
    order = input_order or "frame_id"
    files = ordered_files if input_order is not None else []
    con.execute(
        f"""
        create or replace temp table _ingest_totals as
        select segment, vehicle_id, total_frames, count(*) as n_rows,
            min(frame_id) as first_frame, max(frame_id) as last_frame,
            min({order}) as first_ord, max({order}) as last_ord,
            arg_min(frame_id, {order}) as frame_at_first_ord,
            arg_max(frame_id, {order}) as frame_at_last_ord,
            bool_or(list_contains($files, _file_idx)) as in_ordered_file
        from {tracks} group by segment, vehicle_id, total_frames
        """,
        {"files": files},
    )
    # Only an id with a hole in its frames, or a step back in its file, can have two runs:
    # the ordering windows run over those ids' rows alone (few, in NGSIM's files). Steps
    # back are looked for in ids whose rows, in file order, do not begin at their first
    # frame and end at their last, or have a hole, or carry several Total_Frames values;
    # an id with none of these is taken to be in order (testing every step of every id
    # would cost a quarter of an ingest).
    con.execute(
        f"""
        create or replace table {RUNS} as
        with vehicles as (
            select segment, vehicle_id, sum(n_rows) as n_rows, min(first_frame) as first_frame,
                max(last_frame) as last_frame, max(total_frames) as total_frames,
                count(*) as n_totals,
                arg_min(frame_at_first_ord, first_ord) as frame_first_in_file,
                arg_max(frame_at_last_ord, last_ord) as frame_last_in_file,
                bool_or(in_ordered_file) as in_ordered_file
            from _ingest_totals group by segment, vehicle_id
        ),
        suspects as (
            select segment, vehicle_id from vehicles
            where in_ordered_file and (
                n_totals > 1
                or frame_first_in_file <> first_frame
                or frame_last_in_file <> last_frame
                or last_frame - first_frame + 1 > n_rows
            )
        ),
        stepped_back as (
            select segment, vehicle_id, ord, input_block from (
                select segment, vehicle_id, ord,
                    sum(steps_back::INTEGER) over (
                        partition by segment, vehicle_id order by ord
                        rows between unbounded preceding and current row
                    ) as input_block
                from (
                    select segment, vehicle_id, {order} as ord,
                        coalesce(
                            frame_id < lag(frame_id) over by_input
                            or global_time < lag(global_time) over by_input,
                            false
                        ) as steps_back
                    from {tracks}
                    semi join suspects using (segment, vehicle_id)
                    where list_contains($files, _file_idx)
                    window by_input as (partition by segment, vehicle_id order by {order})
                )
            )
            qualify max(input_block) over (partition by segment, vehicle_id) > 0
        ),
        ragged as (
            select segment, vehicle_id from vehicles
            where last_frame - first_frame + 1 > n_rows
            union
            select distinct segment, vehicle_id from stepped_back
        ),
        blocks as (
            select t.segment, t.vehicle_id, t.frame_id, t.total_frames,
                coalesce(b.input_block, 0) as input_block
            from (select *, {order} as ord from {tracks}) as t
            semi join ragged using (segment, vehicle_id)
            left join stepped_back as b
                on t.segment = b.segment and t.vehicle_id = b.vehicle_id and t.ord = b.ord
        ),
        stepped as (
            select *,
                frame_id - lag(frame_id) over by_frame as step_frames,
                input_block <> lag(input_block) over by_frame as new_block
            from blocks
            window by_frame as (partition by segment, vehicle_id order by frame_id)
        ),
        marked as (
            select *,
                case
                    when step_frames is null then 'start'
                    when new_block then 'backward step'
                    when step_frames > $max_gap_frames then 'gap'
                end as starts_after
            from stepped
        ),
        numbered as (
            select *,
                count(starts_after) over (
                    partition by segment, vehicle_id order by frame_id
                    rows between unbounded preceding and current row
                ) as id_run
            from marked
        ),
        ragged_runs as (
            select
                segment,
                vehicle_id,
                id_run::INTEGER as id_run,
                min(frame_id) as first_frame,
                max(frame_id) as last_frame,
                count(*) as n_rows,
                max(total_frames) as total_frames,
                max(starts_after) as starts_after,
                max(step_frames) filter (where starts_after is not null) as step_frames
            from numbered
            group by segment, vehicle_id, id_run
        ),
        whole_runs as (
            select segment, vehicle_id, 1 as id_run, first_frame, last_frame, n_rows,
                total_frames, 'start' as starts_after, null::INTEGER as step_frames
            from vehicles anti join ragged using (segment, vehicle_id)
        )
        select segment, vehicle_id, id_run, vehicle_id as track_id, first_frame, last_frame,
            n_rows, total_frames, starts_after, step_frames
        from (select * from ragged_runs union all select * from whole_runs)
        order by segment, vehicle_id, id_run
        """,
        {"files": files, "max_gap_frames": max_gap_frames},
    )


def split_reused_ids(con: duckdb.DuckDBPyConnection, tracks: str) -> int:
    """Give every run after an id's first its own id in ``tracks``; the runs moved.

    Neighbour columns (``preceding``, ``following``) that name a split id are moved to the
    run present at that frame. Rows stay in (segment, vehicle_id, frame_id) order.
    """
    ((moved, top),) = con.execute(
        f"select count(*) filter (where id_run > 1), max(vehicle_id) from {RUNS}"
    ).fetchall()
    if not moved:
        return 0
    if top >= SPLIT_ID_STRIDE:
        raise NgsimError(
            f"cannot split reused ids: vehicle id {top} is not below {SPLIT_ID_STRIDE:,},"
            " the step between the ids of an id's runs"
        )
    con.execute(
        f"update {RUNS} set track_id = vehicle_id + (id_run - 1) * $stride where id_run > 1",
        {"stride": SPLIT_ID_STRIDE},
    )
    moved_runs = f"(select * from {RUNS} where id_run > 1)"

    def renamed(column: str, alias: str) -> str:
        return (
            f"coalesce((select {alias}.track_id from {moved_runs} as {alias}"
            f" where {alias}.segment = t.segment and {alias}.vehicle_id = t.{column}"
            f" and t.frame_id between {alias}.first_frame and {alias}.last_frame), t.{column})"
        )

    others = ", ".join(
        c if c not in ("vehicle_id", "preceding", "following") else f"{renamed(c, 'r_' + c)} as {c}"
        for c in COLUMNS
    )
    con.execute(
        f"create temp table _ingest_split as select t.segment, t.location, {others}"
        f" from {tracks} as t order by segment, vehicle_id, frame_id"
    )
    con.execute(f"delete from {tracks}")
    columns = ", ".join(("segment", "location", *COLUMNS))
    con.execute(f"insert into {tracks} ({columns}) select {columns} from _ingest_split")
    con.execute("drop table _ingest_split")
    return int(moved)


def segment_findings(
    con: duckdb.DuckDBPyConnection,
    rows_in_file: Mapping[int, int],
    files_of_segment: Mapping[str, list[int]],
    row_limit: int,
) -> dict[str, dict[str, Any]]:
    """Per segment: ``truncated_at_row_limit``, ``vehicles_cut`` (ids), ``ids_with_gaps``.

    Runs after :func:`find_runs`, whose ``_ingest_totals`` it reads (and drops).

    A segment is truncated when a file it comes from holds exactly ``row_limit`` data rows.
    A vehicle is cut when the rows that carry one ``Total_Frames`` value are not that many
    (grouping by the value keeps two vehicles that share an id apart).
    """
    cut = dict(
        con.execute(
            "select segment, list_sort(list(distinct vehicle_id)) from _ingest_totals"
            " where n_rows <> total_frames group by segment"
        ).fetchall()
    )
    con.execute("drop table _ingest_totals")
    gaps = dict(
        con.execute(
            f"select segment, count(distinct vehicle_id) from {RUNS} where id_run > 1 group by 1"
        ).fetchall()
    )
    return {
        seg: {
            "truncated_at_row_limit": any(rows_in_file.get(i) == row_limit for i in file_ids),
            "vehicles_cut": [int(v) for v in cut.get(seg, [])],
            "ids_with_gaps": int(gaps.get(seg, 0)),
        }
        for seg, file_ids in files_of_segment.items()
    }


def _ids(ids: list[int]) -> str:
    shown = ", ".join(str(i) for i in ids[:_LISTED])
    return shown + (f" and {len(ids) - _LISTED:,} more" if len(ids) > _LISTED else "")


def integrity_warnings(
    segments: Iterable[Mapping[str, Any]], *, row_limit: int, max_gap_frames: int
) -> list[str]:
    """One line per finding, saying what it means, for report rows or manifest segments."""
    lines = []
    for seg in segments:
        name = seg["segment"]
        if seg.get("truncated_at_row_limit"):
            twin = (
                " NGSIM's .txt twin of this segment is complete: build it with --twin txt."
                if seg.get("source_shape") == "csv"
                else ""
            )
            lines.append(
                f"{name}: {', '.join(seg.get('source_files') or [])} holds exactly"
                f" {row_limit:,} data rows, a spreadsheet's row limit: this file stops at the"
                f" limit, and the vehicles recorded after it are missing.{twin}"
            )
        cut = list(seg.get("vehicles_cut") or [])
        if cut:
            lines.append(
                f"{name}: {len(cut):,} vehicle(s) have not as many rows as their Total_Frames"
                f" says, so their tracks are incomplete: {_ids(cut)}"
            )
        if seg.get("ids_with_gaps"):
            lines.append(
                f"{name}: {seg['ids_with_gaps']:,} vehicle id(s) go back in time or vanish for"
                f" more than {max_gap_frames} frames: probably one id for several vehicles"
                " (`ngsim explain --vehicle ID` shows the runs; --set split_reused_ids=true"
                " makes each run a track)"
            )
        targets = list(seg.get("targets_with_reused_ids") or [])
        if targets:
            lines.append(f"{name}: targets among those ids: {_ids(targets)}")
    return lines
