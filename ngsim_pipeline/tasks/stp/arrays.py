"""Lays out the STP shard arrays (docs/selection.md §5) from the slots the SQL selected.

`sql/50_marts/01_shard_samples.sql` gives every slot of every sample with the row of its
vehicle at t in `int_stp_track_rows`; here the arrays are gathered from those rows by
index (`ngsim_pipeline.row_gather`): no selection happens here, only gathering and
layout, a block of samples at a time so that memory stays bounded.
"""

from __future__ import annotations

from collections.abc import Iterator

import duckdb
import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.row_gather import (
    columns_by_row,
    future_offsets,
    history_offsets,
    relative_positions,
    table_of,
)

N_SLOTS = 9  # the target and its eight neighbour slots (docs/selection.md §3)
ROWS_RELATION = "int_stp_track_rows"
# What the writer reads of `stp_shard_samples`, per slot (ordered by sample, then slot).
SLOT_COLUMNS = (
    "segment",
    "target_id",
    "frame",
    "lc_frame",
    "lc_direction",
    "split",
    "n_neighbours",
    "slot",
    "vehicle_id",
    "track_row",
    "lane_id",
    "v_length",
    "v_width",
)


def load_positions(con: duckdb.DuckDBPyConnection) -> np.ndarray:
    """float64 (rows, 2): local_x, local_y of every row of `int_stp_track_rows`, by track_row."""
    columns = columns_by_row(con, ROWS_RELATION, ("local_x", "local_y"))
    return np.stack([columns["local_x"], columns["local_y"]], axis=1).astype(np.float64)


def sample_blocks(slots: pa.Table, samples_per_block: int) -> Iterator[pa.Table]:
    """The slot rows (ordered by sample, then slot) cut into blocks of whole samples."""
    starts = np.flatnonzero(slots["slot"].to_numpy() == 0)
    for first in range(0, len(starts), samples_per_block):
        begin = int(starts[first])
        after = first + samples_per_block
        end = int(starts[after]) if after < len(starts) else slots.num_rows
        yield slots.slice(begin, end - begin)


def sample_table(
    slots: pa.Table, xy: np.ndarray, params: BuildParams, schema: pa.Schema
) -> pa.Table:
    """One shard row per sample of a block of slot rows (ordered by sample, then slot).

    `xy` is :func:`load_positions`: the rows the slots' track_row numbers.
    """
    slots = slots.combine_chunks()
    slot = slots["slot"].to_numpy().astype(np.int64)
    is_target = slot == 0
    first = np.flatnonzero(is_target)
    n_samples = len(first)
    if len(slot) != n_samples * N_SLOTS:
        raise NgsimError(f"stp_shard_samples: every sample must have {N_SLOTS} slots, 0 first")
    sample = np.cumsum(is_target) - 1
    place = sample * N_SLOTS + slot  # flat (sample, slot) position
    vehicle = slots["vehicle_id"].to_numpy()
    present = vehicle != 0
    row = pc.fill_null(slots["track_row"], -1).to_numpy()
    if (row[present] < 0).any():
        raise NgsimError(f"stp_shard_samples: a non-empty slot has no row in {ROWS_RELATION}")
    target_row = row[first]
    origin = xy[target_row]

    slot_ids = np.zeros(n_samples * N_SLOTS, np.int32)
    slot_ids[place] = vehicle
    slot_lane = np.zeros(n_samples * N_SLOTS, np.int8)
    slot_lane[place] = slots["lane_id"].to_numpy()
    slot_size = np.zeros((n_samples * N_SLOTS, 2), np.float32)
    slot_size[place, 0] = slots["v_length"].to_numpy()
    slot_size[place, 1] = slots["v_width"].to_numpy()

    past = history_offsets(params)
    hist = np.zeros((n_samples * N_SLOTS, len(past), 2), np.float32)
    owner = sample[present]
    hist[place[present]] = relative_positions(xy, row[present, None] + past, origin[owner])
    fut = relative_positions(xy, target_row[:, None] + future_offsets(params), origin)

    slot_ids = slot_ids.reshape(n_samples, N_SLOTS)
    columns = {
        "segment": slots["segment"].take(first),
        "target_id": slots["target_id"].take(first),
        "frame": slots["frame"].take(first),
        "lc_frame": slots["lc_frame"].take(first),
        "lc_direction": slots["lc_direction"].take(first),
        "split": slots["split"].take(first),
        "slot_ids": slot_ids,
        "hist": hist,
        "hist_mask": slot_ids != 0,
        "fut": fut,
        "origin": origin,
        "slot_lane": slot_lane,
        "slot_size": slot_size,
        "n_neighbours": slots["n_neighbours"].take(first),
    }
    return table_of(columns, schema)
