"""Gathers shard arrays from numbered track rows by index (one rule for STP and MTP).

A rows relation numbers a task's track rows 0, 1, 2, ... in (segment, vehicle_id, frame)
order, runs of consecutive frames whole, so the k-th row before a vehicle's row at t is
its frame t - k. A history or a future is then the rows `track_row + offsets`, and its
values are positions minus the sample's origin, subtracted in float64 and cast to
float32 once (docs/selection.md §3, Frame of reference). No selection happens here.
"""

from __future__ import annotations

import duckdb
import numpy as np
import pyarrow as pa

from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.params import BuildParams


def history_offsets(params: BuildParams) -> np.ndarray:
    """Row offsets of the down-sampled history: -history_frames, ..., 0."""
    return np.arange(-params.history_frames, 1, params.history_step_frames)


def future_offsets(params: BuildParams) -> np.ndarray:
    """Row offsets of the down-sampled future: future_step_frames, ..., future_frames."""
    return np.arange(params.future_step_frames, params.future_frames + 1, params.future_step_frames)


def relative_positions(xy: np.ndarray, rows: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """float32 (n, k, 2): positions xy (rows, 2) at rows (n, k) minus each one's origin (n, 2)."""
    out = np.take(xy, rows, axis=0)  # float64 (n, k, 2), one gather of both coordinates
    out -= origin[:, None, :]
    return out.astype(np.float32)


def fixed_list(values: np.ndarray, kind: pa.DataType) -> pa.Array:
    """A fixed-size list column of `kind` (the schema's type) from a (rows, ...) array."""
    return pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1)), type=kind)


def table_of(columns: dict[str, np.ndarray | pa.Array], schema: pa.Schema) -> pa.Table:
    """A shard table from its columns: numpy arrays become the schema's fixed-size lists."""
    arrays = []
    for field in schema:
        value = columns[field.name]
        if isinstance(value, np.ndarray):
            value = fixed_list(value, field.type)
        arrays.append(value.cast(field.type))
    return pa.Table.from_arrays(arrays, schema=schema)


def columns_by_row(
    con: duckdb.DuckDBPyConnection, relation: str, columns: tuple[str, ...]
) -> dict[str, np.ndarray]:
    """The columns of a rows relation as numpy arrays, position = track_row.

    The rows are placed by their number, not sorted: a numbering that is not exactly
    0 .. n - 1 is an error in the relation's SQL.
    """
    table = con.sql(f"select track_row, {', '.join(columns)} from {relation}").fetchnumpy()
    track_row = np.asarray(table["track_row"], dtype=np.int64)
    n_rows = len(track_row)
    placed = np.zeros(n_rows, bool)
    if n_rows and (track_row.min() < 0 or track_row.max() >= n_rows):
        raise NgsimError(f"{relation}: track_row must number the rows 0, 1, 2, ...")
    placed[track_row] = True
    if not placed.all():
        raise NgsimError(f"{relation}: track_row must number the rows 0, 1, 2, ...")
    out = {}
    for name in columns:
        column = np.empty(n_rows, table[name].dtype)
        column[track_row] = table[name]
        out[name] = column
    return out
