"""The STP shards (docs/selection.md §5): their columns, and the writer that gathers them."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import duckdb
import pyarrow as pa

from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.shard_sink import ShardSink
from ngsim_pipeline.shards import ShardFile, ShardLayout, column, fixed
from ngsim_pipeline.tasks.stp.arrays import (
    N_SLOTS,
    SLOT_COLUMNS,
    load_positions,
    sample_blocks,
    sample_table,
)

SORT_KEYS = ("segment", "target_id", "frame")


def stp_schema(params: BuildParams) -> pa.Schema:
    """The STP shard schema of docs/selection.md §5, list widths from the parameters."""
    points, future = params.history_points, params.future_points
    return pa.schema(
        [
            column("segment", pa.string()),
            column("target_id", pa.int32()),
            column("frame", pa.int32()),
            column("lc_frame", pa.int32()),
            column("lc_direction", pa.string()),
            column("split", pa.string()),
            column("slot_ids", fixed(pa.int32(), N_SLOTS)),
            column("hist", fixed(pa.float32(), N_SLOTS * points * 2)),
            column("hist_mask", fixed(pa.bool_(), N_SLOTS)),
            column("fut", fixed(pa.float32(), future * 2)),
            column("origin", fixed(pa.float64(), 2)),
            column("slot_lane", fixed(pa.int8(), N_SLOTS)),
            column("slot_size", fixed(pa.float32(), N_SLOTS * 2)),
            column("n_neighbours", pa.int8()),
        ]
    )


def write_stp_shards(
    con: duckdb.DuckDBPyConnection,
    out_dir: Path,
    params: BuildParams,
    schema: pa.Schema,
    layout: ShardLayout,
    on_part: Callable[[int, int], None] | None,
) -> list[ShardFile]:
    """The STP samples in shard order, their arrays gathered a row group at a time."""
    with ShardSink(out_dir, schema, layout) as sink:
        xy = load_positions(con)
        order = ", ".join((*SORT_KEYS, "slot"))
        slots = con.sql(
            f"select {', '.join(SLOT_COLUMNS)} from stp_shard_samples order by {order}"
        ).to_arrow_table()
        blocks = list(sample_blocks(slots, layout.rows_per_row_group))
        for done, block in enumerate(blocks, start=1):
            sink.add(sample_table(block, xy, params, schema))
            if on_part is not None:
                on_part(done, len(blocks))
        return sink.close()


# Unit and meaning of every column, for docs/output.md (a test fails when the schema
# gains a column this does not describe, or loses one it does).
COLUMN_DOCS: dict[str, tuple[str, str]] = {
    "segment": ("", "the recording, e.g. `us-101/0750am-0805am`"),
    "target_id": ("", "slot 0's vehicle id"),
    "frame": ("frame (0.1 s)", "the current frame `t`"),
    "lc_frame": ("frame (0.1 s)", "the target's lane-change frame"),
    "lc_direction": ("", "`left` or `right`"),
    "split": ("", "`train`, `val` (or `test`)"),
    "slot_ids": ("", "vehicle id per slot 0-8, 0 = empty"),
    "hist": ("ft", "history `[slot, step, xy]`, relative to the target at `t`, 0 = empty"),
    "hist_mask": ("", "which slots are present"),
    "fut": ("ft", "the target's future `[step, xy]`, relative to the target at `t`"),
    "origin": ("ft", "the target's absolute `local_x, local_y` at `t`"),
    "slot_lane": ("", "lane of each slot's vehicle at `t`, 0 = empty"),
    "slot_size": ("ft", "`[slot, (length, width)]`, 0 = empty"),
    "n_neighbours": ("", "non-empty slots 1-8"),
}
