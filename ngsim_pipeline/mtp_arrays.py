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

from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.params import BuildParams

N_TARGET_PLACES = 8  # the ego's slots 1-8 (docs/mtp.md)
N_CENTRES = 1 + N_TARGET_PLACES  # the ego and the target positions
N_NEIGHBOUR_SLOTS = 8  # slots 1-8 of a centre
_SLOTS = [f"slot_{k}" for k in range(1, N_NEIGHBOUR_SLOTS + 1)]


def mtp_nodes(params: BuildParams) -> int:
    """Node places of an MTP sample: the ego, eight target places, the surrounding places."""
    return 1 + N_TARGET_PLACES + params.mtp_max_surrounding


@dataclass(frozen=True)
class TrackArrays:
    """The columns of `int_mtp_track_rows`, indexed by `track_row`."""

    x: np.ndarray  # float64 local_x
    y: np.ndarray  # float64 local_y
    lane: np.ndarray  # int8 lane_id
    size: np.ndarray  # float32 (v_length, v_width), shape (rows, 2)
    slots: np.ndarray  # int32 slot_1 .. slot_8 vehicle ids (0: empty or not needed)


def load_track_arrays(con: duckdb.DuckDBPyConnection) -> TrackArrays:
    """Every row of `int_mtp_track_rows` as numpy arrays, position = track_row."""
    table = con.sql(
        "select track_row, local_x, local_y, coalesce(lane_id, 0) as lane_id,"
        " coalesce(v_length, 0) as v_length, coalesce(v_width, 0) as v_width, "
        + ", ".join(f"coalesce({name}, 0) as {name}" for name in _SLOTS)
        + " from int_mtp_track_rows order by track_row"
    ).fetchnumpy()
    track_row = table["track_row"]
    if not np.array_equal(track_row, np.arange(len(track_row))):
        raise NgsimError("int_mtp_track_rows: track_row must number the rows 0, 1, 2, ...")
    lane = table["lane_id"]
    if len(lane) and (lane.min() < np.iinfo(np.int8).min or lane.max() > np.iinfo(np.int8).max):
        raise NgsimError("int_mtp_track_rows: a lane_id does not fit the shards' int8 node_lane")
    slots = np.stack([table[name] for name in _SLOTS], axis=1).astype(np.int32)
    return TrackArrays(
        x=np.asarray(table["local_x"], dtype=np.float64),
        y=np.asarray(table["local_y"], dtype=np.float64),
        lane=lane.astype(np.int8),
        size=np.stack([table["v_length"], table["v_width"]], axis=1).astype(np.float32),
        slots=slots,
    )


def _fixed_list(values: np.ndarray, kind: pa.DataType) -> pa.Array:
    """A fixed-size list column of `kind` (the schema's type) from a (rows, ...) array."""
    return pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1)), type=kind)


def window_table(nodes: pa.Table, tracks: TrackArrays, params: BuildParams, schema: pa.Schema):
    """One shard row per sample of a window, in the order of the node rows (ego first)."""
    n_nodes = mtp_nodes(params)
    nodes = nodes.combine_chunks()
    node = nodes["node"].to_numpy()
    is_ego = node == 0
    first = np.flatnonzero(is_ego)
    n_samples = len(first)
    sample = np.cumsum(is_ego) - 1
    place = sample * n_nodes + node  # flat (sample, node) position
    vehicle = nodes["vehicle_id"].to_numpy()
    role = nodes["node_role"].to_numpy()
    row = nodes["track_row"].to_numpy()
    origin_x = nodes["origin_x"].to_numpy()[first]
    origin_y = nodes["origin_y"].to_numpy()[first]

    node_ids = np.zeros(n_samples * n_nodes, np.int32)
    node_ids[place] = vehicle
    node_role = np.full(n_samples * n_nodes, -1, np.int8)
    node_role[place] = role
    node_row = np.full(n_samples * n_nodes, -1, np.int64)
    node_row[place] = row
    node_lane = np.zeros(n_samples * n_nodes, np.int8)
    node_lane[place] = tracks.lane[row]
    node_size = np.zeros((n_samples * n_nodes, 2), np.float32)
    node_size[place] = tracks.size[row]

    past = np.arange(-params.history_frames, 1, params.history_step_frames)
    hist = np.zeros((n_samples * n_nodes, len(past), 2), np.float32)
    rows = row[:, None] + past
    hist[place, :, 0] = tracks.x[rows] - origin_x[sample, None]
    hist[place, :, 1] = tracks.y[rows] - origin_y[sample, None]

    coming = np.arange(
        params.future_step_frames, params.future_frames + 1, params.future_step_frames
    )
    target = role == 1
    fut = np.zeros((n_samples * N_TARGET_PLACES, len(coming), 2), np.float32)
    target_place = sample[target] * N_TARGET_PLACES + node[target] - 1
    rows = row[target, None] + coming
    fut[target_place, :, 0] = tracks.x[rows] - origin_x[sample[target], None]
    fut[target_place, :, 1] = tracks.y[rows] - origin_y[sample[target], None]

    node_ids = node_ids.reshape(n_samples, n_nodes)
    node_role = node_role.reshape(n_samples, n_nodes)
    centre_row = node_row.reshape(n_samples, n_nodes)[:, :N_CENTRES]
    node_slots = _node_slots(centre_row, node_ids, tracks.slots)

    columns = {
        "segment": nodes["segment"].take(first),
        "ego_id": nodes["ego_id"].take(first),
        "frame": nodes["frame"].take(first),
        "split": nodes["split"].take(first),
        "node_ids": node_ids,
        "node_role": node_role,
        "hist": hist,
        "hist_mask": node_ids != 0,
        "fut": fut,
        "fut_mask": node_role[:, 1:N_CENTRES] == 1,
        "node_slots": node_slots,
        "origin": np.stack([origin_x, origin_y], axis=1),
        "node_lane": node_lane,
        "node_size": node_size,
        "n_targets": nodes["n_targets"].take(first),
        "n_surrounding": nodes["n_surrounding"].take(first),
        "surrounding_dropped": nodes["surrounding_dropped"].take(first),
    }
    arrays = []
    for field in schema:
        value = columns[field.name]
        if isinstance(value, np.ndarray):
            value = _fixed_list(value, field.type)
        arrays.append(value.cast(field.type))
    return pa.Table.from_arrays(arrays, schema=schema)


def _node_slots(centre_row: np.ndarray, node_ids: np.ndarray, slots: np.ndarray) -> np.ndarray:
    """(samples, 9 * 8) int8: the node holding each centre's slot 1-8 vehicle, -1 if none."""
    present = centre_row >= 0
    slot_vehicle = np.where(present[:, :, None], slots[np.where(present, centre_row, 0)], 0)
    same = slot_vehicle[:, :, :, None] == node_ids[:, None, None, :]
    same &= (slot_vehicle != 0)[:, :, :, None]
    found = same.any(axis=3)
    index = np.where(found, same.argmax(axis=3), -1).astype(np.int8)
    return index.reshape(len(centre_row), N_CENTRES * N_NEIGHBOUR_SLOTS)
