"""Lays out the MTP shard arrays (docs/mtp.md, Arrays) from the nodes the SQL selected.

`sql/50_marts/02_mtp_shard_nodes.sql` gives every present node of a window's samples
with its row in `int_mtp_track_rows`; here the arrays are gathered from those rows by
index with numpy: no selection happens here, only gathering and layout. Values follow
the SQL's rule exactly: positions minus the ego's at t in float64, cast to float32 once.
"""

from __future__ import annotations

from dataclasses import dataclass

import duckdb
import numpy as np
import pyarrow as pa
from numpy.lib.stride_tricks import sliding_window_view

from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.row_gather import columns_by_row, fixed_list

N_TARGET_PLACES = 8  # the ego's slots 1-8 (docs/mtp.md)
N_CENTRES = 1 + N_TARGET_PLACES  # the ego and the target positions
N_NEIGHBOUR_SLOTS = 8  # slots 1-8 of a centre
_BLOCK_NODES = 16_384  # nodes whose arrays are gathered at once
_DENSE_IDS_MAX = 1 << 24  # vehicle ids up to this: a window's id lookup is a flat table


def mtp_nodes(params: BuildParams) -> int:
    """Node places of an MTP sample: the ego, eight target places, the surrounding places."""
    return 1 + N_TARGET_PLACES + params.mtp_max_surrounding


@dataclass(frozen=True)
class TrackArrays:
    """The columns of `int_mtp_track_rows` and `int_mtp_row_slots`, indexed by `track_row`."""

    xy: np.ndarray  # float64 (local_x, local_y), shape (rows, 2)
    lane: np.ndarray  # int8 lane_id
    size: np.ndarray  # float32 (v_length, v_width), shape (rows, 2)
    slots: np.ndarray  # int32 (rows, 8): slot 1-8 vehicle ids (0: empty, or no slots)


def load_track_arrays(con: duckdb.DuckDBPyConnection) -> TrackArrays:
    """Every row of `int_mtp_track_rows` (and its slots) as numpy arrays, position = track_row."""
    table = columns_by_row(
        con, "int_mtp_track_rows", ("local_x", "local_y", "lane_id", "v_length", "v_width")
    )
    lane = table["lane_id"]
    if len(lane) and (lane.min() < np.iinfo(np.int8).min or lane.max() > np.iinfo(np.int8).max):
        raise NgsimError("int_mtp_track_rows: a lane_id does not fit the shards' int8 node_lane")
    slots = np.zeros((len(lane), N_NEIGHBOUR_SLOTS), np.int32)
    row_slots = con.sql(
        "select track_row, slot, coalesce(slot_vehicle_id, 0) as slot_vehicle_id"
        " from int_mtp_row_slots"
    ).fetchnumpy()
    slots[row_slots["track_row"], row_slots["slot"] - 1] = row_slots["slot_vehicle_id"]
    return TrackArrays(
        xy=np.stack([table["local_x"], table["local_y"]], axis=1).astype(np.float64),
        lane=lane.astype(np.int8),
        size=np.stack([table["v_length"], table["v_width"]], axis=1).astype(np.float32),
        slots=slots,
    )


def _column(nodes: pa.Table, name: str) -> np.ndarray:
    return nodes[name].to_numpy()


def window_table(
    nodes: pa.Table, tracks: TrackArrays, params: BuildParams, schema: pa.Schema
) -> pa.Table:
    """One shard row per sample of a window, in the order of the node rows (ego first)."""
    n_nodes = mtp_nodes(params)
    node = _column(nodes, "node").astype(np.int64)
    is_ego = node == 0
    first = np.flatnonzero(is_ego)
    n_samples = len(first)
    sample = np.cumsum(is_ego) - 1
    place = sample * n_nodes + node  # flat (sample, node) position
    role = _column(nodes, "node_role")
    row = _column(nodes, "track_row")
    origin = np.stack(
        [_column(nodes, "origin_x")[first], _column(nodes, "origin_y")[first]], axis=1
    )

    node_ids = np.zeros(n_samples * n_nodes, np.int32)
    node_ids[place] = _column(nodes, "vehicle_id")
    node_role = np.full(n_samples * n_nodes, -1, np.int8)
    node_role[place] = role
    node_lane = np.zeros(n_samples * n_nodes, np.int8)
    node_lane[place] = tracks.lane[row]
    node_size = np.zeros((n_samples * n_nodes, 2), np.float32)
    node_size[place] = tracks.size[row]

    # a vehicle's frames t - history .. t are its rows row - history .. row (see
    # int_mtp_track_rows), its frames t + step .. t + future the rows after it
    past = sliding_window_view(tracks.xy, params.history_frames + 1, axis=0)
    past = past[:, :, :: params.history_step_frames]  # (rows, xy, points)
    hist = _zeros((n_samples * n_nodes, params.history_points, 2), np.float32)
    _gather_relative(hist, place, past, row - params.history_frames, origin[sample])
    # window r: rows r + step .. r + future (future - step + 1 rows: the last row fits)
    coming = sliding_window_view(
        tracks.xy[params.future_step_frames :],
        params.future_frames - params.future_step_frames + 1,
        axis=0,
    )
    coming = coming[:, :, :: params.future_step_frames]
    target = np.flatnonzero(role == 1)
    fut = _zeros((n_samples * N_TARGET_PLACES, params.future_points, 2), np.float32)
    target_place = sample[target] * N_TARGET_PLACES + node[target] - 1
    _gather_relative(fut, target_place, coming, row[target], origin[sample[target]])

    node_ids = node_ids.reshape(n_samples, n_nodes)
    node_role = node_role.reshape(n_samples, n_nodes)
    centre = np.flatnonzero(node < N_CENTRES)  # the ego and the targets
    node_slots = np.full((n_samples * N_CENTRES, N_NEIGHBOUR_SLOTS), -1, np.int8)
    node_slots[sample[centre] * N_CENTRES + node[centre]] = _slot_nodes(
        sample, node, _column(nodes, "vehicle_id"), sample[centre], tracks.slots[row[centre]]
    )

    columns = {
        "node_ids": node_ids,
        "node_role": node_role,
        "hist": hist,
        "hist_mask": node_ids != 0,
        "fut": fut,
        "fut_mask": node_role[:, 1:N_CENTRES] == 1,
        "node_slots": node_slots,
        "origin": origin,
        "node_lane": node_lane,
        "node_size": node_size,
    }
    arrays = []
    for field in schema:
        if field.name in columns:
            arrays.append(fixed_list(columns[field.name], field.type))
        else:  # a column of the sample: its value on the ego's row
            arrays.append(nodes[field.name].take(first).cast(field.type))
    return pa.Table.from_arrays(arrays, schema=schema)


def _zeros(shape: tuple[int, ...], dtype: type) -> np.ndarray:
    """A zeroed array in Arrow's memory pool, which reuses freed memory window after window
    (fresh pages from the system cost more than the arithmetic here)."""
    size = int(np.prod(shape))
    out = np.frombuffer(pa.allocate_buffer(size * np.dtype(dtype).itemsize), dtype, size)
    out[:] = 0
    return out.reshape(shape)


def _gather_relative(
    out: np.ndarray, place: np.ndarray, windows: np.ndarray, rows: np.ndarray, origin: np.ndarray
) -> None:
    """out[place] = windows[rows] (nodes, xy, points) minus origin (nodes, xy), as float32.

    Subtracted in float64 and rounded to float32 once (the ufunc's output cast); done in
    blocks of nodes so that the temporaries stay small and reused.
    """
    block = np.empty((_BLOCK_NODES, out.shape[1], 2), np.float32)
    for start in range(0, len(rows), _BLOCK_NODES):
        part = slice(start, start + _BLOCK_NODES)
        points = windows[rows[part]].transpose(0, 2, 1)
        done = block[: len(points)]
        np.subtract(points, origin[part, None, :], out=done, casting="same_kind")
        out[place[part]] = done


def _slot_nodes(
    sample: np.ndarray,
    node: np.ndarray,
    vehicle: np.ndarray,
    centre_sample: np.ndarray,
    slot_vehicles: np.ndarray,
) -> np.ndarray:
    """(centres, 8) int8: the node of the centre's sample holding each slot's vehicle, or -1.

    A vehicle is at most one node of a sample, so (sample, vehicle) -> node is a lookup
    table over the window's distinct vehicles.
    """
    n_vehicles, node_column, slot_column = _vehicle_columns(vehicle, slot_vehicles)
    lookup = np.full((int(sample[-1]) + 1 if len(sample) else 0, n_vehicles + 1), -1, np.int8)
    lookup[sample, node_column] = node
    # an empty slot, or a vehicle that is no node of the window: the last column, all -1
    slot_column = np.where(slot_vehicles != 0, slot_column, -1)
    return lookup[centre_sample[:, None], slot_column]


def _vehicle_columns(vehicle: np.ndarray, wanted: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    """The window's distinct vehicles: how many, each node's column, each wanted id's (-1: none)."""
    low = min(vehicle.min(initial=0), wanted.min(initial=0))
    top = int(max(vehicle.max(initial=0), wanted.max(initial=0))) + 1
    if low >= 0 and top <= _DENSE_IDS_MAX:  # NGSIM ids: a table over the ids is cheaper
        present = np.zeros(top, bool)
        present[vehicle] = True
        column = np.cumsum(present) - 1
        return int(present.sum()), column[vehicle], np.where(present[wanted], column[wanted], -1)
    vehicles, node_column = np.unique(vehicle, return_inverse=True)
    found = np.searchsorted(vehicles, wanted)
    hit = found < len(vehicles)
    hit[hit] = vehicles[found[hit]] == wanted[hit]
    return len(vehicles), node_column, np.where(hit, found, -1)
