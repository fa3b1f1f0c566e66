"""The ``tracks`` table from the staged rows: recordings of a combined CSV named, order checked.

SQL here is composed only from this package's constant table and column names; every value
that comes from the input goes in as a bound parameter.
"""

from __future__ import annotations

import duckdb

from ngsim_pipeline.columns import COLUMNS
from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.sources.readers import RAW
from ngsim_pipeline.sources.segments import Recording, name_recordings

TRACKS = "tracks"
RECORDINGS = "_ingest_recordings"

_COMBINED_STARTS = f"""
    select location, (global_time - 100 * frame_id)::BIGINT as start, count(*) as n
    from {RAW}
    where list_contains($ids, file_idx) and ($location is null or location = $location)
    group by all
"""

# In sorted rows every repeated key sits next to its twin, so the count of repeats is exact.
_FILES_SORTED = f"""
    select
        count(*) filter (
            where prev_vehicle > vehicle_id
            or (prev_vehicle = vehicle_id and prev_frame > frame_id)
        ),
        count(*) filter (where prev_vehicle = vehicle_id and prev_frame = frame_id)
    from (
        select vehicle_id, frame_id,
            lag(vehicle_id) over by_input as prev_vehicle,
            lag(frame_id) over by_input as prev_frame
        from {RAW}
        window by_input as (partition by file_idx order by rowid)
    )
"""

_RAW_COLUMNS = ", ".join(f"r.{c}" for c in COLUMNS)
_SORTED_COPY = """
    create table {tracks} as
    select {segment} as segment, r.location, {cols}, r.rowid as _ord, r.file_idx as _file_idx
    from {raw} as r{join}
    where {segment} is not null
    order by segment, vehicle_id, frame_id, _ord
"""
_RECORDING_JOIN = (
    f" left join {RECORDINGS} as m on r.segment is null"
    " and r.location = m.location and r.global_time - 100 * r.frame_id = m.start"
)


def name_combined(
    con: duckdb.DuckDBPyConnection, combined_ids: list[int], location: str | None
) -> dict[tuple[str, int], str]:
    """Segment names of the recordings in the combined CSVs (files ``combined_ids``)."""
    rows = con.execute(_COMBINED_STARTS, {"ids": combined_ids, "location": location}).fetchall()
    if not rows:
        raise NgsimError(f"the combined CSV holds no rows of location {location}")
    return name_recordings(Recording(loc, start, n) for loc, start, n in rows)


def files_sorted(con: duckdb.DuckDBPyConnection) -> tuple[bool, bool]:
    """Whether each file's rows are in (vehicle_id, frame_id) order; whether a key repeats."""
    unsorted, repeats = con.execute(_FILES_SORTED).fetchone()
    return unsorted == 0, repeats > 0


def build_tracks(
    con: duckdb.DuckDBPyConnection, recordings: dict[tuple[str, int], str], sorted_rows: bool
) -> str:
    """Make ``tracks`` from the staged rows; the column that holds the input order."""
    if sorted_rows:  # staged rows are in final order already: keep them, no copy
        con.execute(f"alter table {RAW} rename to {TRACKS}")
        con.execute(f"alter table {TRACKS} rename column file_idx to _file_idx")
        con.execute(f"alter table {TRACKS} drop column _bad")
        return "rowid"
    segment, join = "r.segment", ""
    if recordings:
        con.execute(
            f"create or replace temp table {RECORDINGS}"
            " (location VARCHAR, start BIGINT, segment VARCHAR)"
        )
        con.executemany(
            f"insert into {RECORDINGS} values (?, ?, ?)",
            [(loc, start, name) for (loc, start), name in recordings.items()],
        )
        segment, join = "coalesce(r.segment, m.segment)", _RECORDING_JOIN
    con.execute(
        _SORTED_COPY.format(tracks=TRACKS, segment=segment, cols=_RAW_COLUMNS, raw=RAW, join=join)
    )
    return "_ord"
