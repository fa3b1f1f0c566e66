"""The MTP shards (docs/mtp.md): their columns, and the writer that streams them by window."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import duckdb
import pyarrow as pa

from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.pipeline import bind_values, streamed_relation
from ngsim_pipeline.shard_sink import ShardSink
from ngsim_pipeline.shards import ShardFile, ShardLayout, column, fixed
from ngsim_pipeline.tasks.mtp.arrays import (
    N_TARGET_PLACES,
    load_track_arrays,
    mtp_nodes,
    window_table,
)

SORT_KEYS = ("segment", "frame", "ego_id")


def mtp_schema(params: BuildParams) -> pa.Schema:
    """The MTP shard schema of docs/mtp.md, list widths from the parameters."""
    nodes, points, future = mtp_nodes(params), params.history_points, params.future_points
    return pa.schema(
        [
            column("segment", pa.string()),
            column("ego_id", pa.int32()),
            column("frame", pa.int32()),
            column("split", pa.string()),
            column("node_ids", fixed(pa.int32(), nodes)),
            column("node_role", fixed(pa.int8(), nodes)),
            column("hist", fixed(pa.float32(), nodes * points * 2)),
            column("hist_mask", fixed(pa.bool_(), nodes)),
            column("fut", fixed(pa.float32(), N_TARGET_PLACES * future * 2)),
            column("fut_mask", fixed(pa.bool_(), N_TARGET_PLACES)),
            column("node_slots", fixed(pa.int8(), (1 + N_TARGET_PLACES) * 8)),
            column("origin", fixed(pa.float64(), 2)),
            column("node_lane", fixed(pa.int8(), nodes)),
            column("node_size", fixed(pa.float32(), nodes * 2)),
            column("n_targets", pa.int8()),
            column("n_surrounding", pa.int8()),
            column("surrounding_dropped", pa.int16()),
        ]
    )


def _windows(con: duckdb.DuckDBPyConnection, frames: int) -> Iterator[tuple[str, int, int]]:
    """(segment, frame_from, frame_to) windows covering every MTP sample, in shard order."""
    bounds = con.execute(
        "select segment, min(frame), max(frame) from int_mtp_samples group by 1 order by 1"
    ).fetchall()
    for segment, first, last in bounds:
        for start in range(first, last + 1, frames):
            yield segment, start, start + frames


def write_mtp_shards(
    con: duckdb.DuckDBPyConnection,
    out_dir: Path,
    params: BuildParams,
    schema: pa.Schema,
    layout: ShardLayout,
    on_part: Callable[[int, int], None] | None,
) -> list[ShardFile]:
    """Run the streamed mart window by window, gather each window's arrays, write them."""
    relation = streamed_relation(params.task)
    assert relation is not None
    tracks = load_track_arrays(con)
    windows = list(_windows(con, layout.frames_per_window))
    with ShardSink(out_dir, schema, layout) as sink:
        for done, (segment, start, stop) in enumerate(windows, start=1):
            values = bind_values(
                relation,
                params,
                {"stream_segment": segment, "frame_from": start, "frame_to": stop},
            )
            nodes = con.sql(relation.text, params=values).to_arrow_table()
            sink.add(window_table(nodes, tracks, params, schema))
            if on_part is not None:
                on_part(done, len(windows))
        return sink.close()


# Unit and meaning of every column, for docs/output.md (a test fails when the schema
# gains a column this does not describe, or loses one it does).
COLUMN_DOCS: dict[str, tuple[str, str]] = {
    "segment": ("", "the recording"),
    "ego_id": ("", "node 0's vehicle id"),
    "frame": ("frame (0.1 s)", "the current frame `t`"),
    "split": ("", "`train`, `val` (or `test`)"),
    "node_ids": ("", "vehicle id per node, 0 = empty"),
    "node_role": ("", "0 ego, 1 target, 2 surrounding, -1 empty"),
    "hist": ("ft", "history `[node, step, xy]`, relative to the ego at `t`"),
    "hist_mask": ("", "which nodes are present"),
    "fut": ("ft", "`[target place 1-8, step, xy]`, relative to the ego, 0 = empty"),
    "fut_mask": ("", "which target places hold a target"),
    "node_slots": ("", "per centre (ego, targets 1-8): node index of its slots 1-8, -1 none"),
    "origin": ("ft", "the ego's absolute `local_x, local_y` at `t`"),
    "node_lane": ("", "lane at `t`, 0 = empty"),
    "node_size": ("ft", "`[node, (length, width)]`, 0 = empty"),
    "n_targets": ("", "target places filled"),
    "n_surrounding": ("", "surrounding nodes kept"),
    "surrounding_dropped": ("", "surrounding vehicles beyond `mtp_max_surrounding`"),
}
