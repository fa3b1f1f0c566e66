"""The duplicate and conflict rules: a repeated row is dropped, a key with two versions too.

SQL here is composed only from constant table and column names (``ord_col`` is one of two
known columns); no value from the input is formatted into it.
"""

from __future__ import annotations

import duckdb

from ngsim_pipeline.columns import COLUMNS
from ngsim_pipeline.ingest.tracks import TRACKS

DROP = "_ingest_drop"
_KEY = "segment, vehicle_id, frame_id"
_EVERY = ", ".join(("segment", "location", *COLUMNS))
_ORDER_COLUMNS = ("rowid", "_ord")

_REPEATED_KEYS = f"""
    select count(*) from (select {_KEY} from {TRACKS} group by all having count(*) > 1)
"""
_DROPPED = """
    create or replace temp table {drop} as
    with repeated as (
        select {key} from {tracks} group by all having count(*) > 1
    ),
    candidates as (
        select t.*, t.{ord_col} as ord from {tracks} as t semi join repeated using ({key})
    ),
    copies_numbered as (
        select *, row_number() over (partition by {every} order by ord) as copy_no
        from candidates
    ),
    versions_numbered as (
        select *, row_number() over (partition by {key} order by ord) as version_no
        from copies_numbered
        where copy_no = 1
    ),
    dropped as (
        select ord, segment, vehicle_id, frame_id, 'duplicate' as fault
        from copies_numbered where copy_no > 1
        union all
        select ord, segment, vehicle_id, frame_id, 'conflict' as fault
        from versions_numbered where version_no > 1
    )
    select * from dropped
"""
_COUNTS = f"""
    select segment,
        count(*) filter (where fault = 'duplicate'),
        count(*) filter (where fault = 'conflict'),
        count(distinct (vehicle_id, frame_id)) filter (where fault = 'conflict')
    from {DROP} group by segment
"""


def drop_faults(
    con: duckdb.DuckDBPyConnection, ord_col: str, may_repeat: bool = True
) -> dict[str, tuple[int, int, int]]:
    """Apply the duplicate and conflict rules; per segment (duplicates, conflicting rows, keys)."""
    if ord_col not in _ORDER_COLUMNS:
        raise ValueError(f"ord_col must be one of {_ORDER_COLUMNS}, got {ord_col!r}")
    if not may_repeat:
        return {}
    if con.execute(_REPEATED_KEYS).fetchone()[0] == 0:  # the common case: no window at all
        return {}
    con.execute(_DROPPED.format(drop=DROP, key=_KEY, tracks=TRACKS, ord_col=ord_col, every=_EVERY))
    counts = con.execute(_COUNTS).fetchall()
    con.execute(f"delete from {TRACKS} where {ord_col} in (select ord from {DROP})")
    return {seg: (dup, conf, keys) for seg, dup, conf, keys in counts}
