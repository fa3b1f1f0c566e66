"""The CS-LSTM shards and tracks files: their columns, and the writers that stream them."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import duckdb
import pyarrow as pa

from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.shard_sink import ShardSink, stream_query
from ngsim_pipeline.shards import ShardFile, ShardLayout, column, fixed, listed

SORT_KEYS = ("ds_id", "vehicle_id", "frame")
CSLSTM_TRACKS_DIR = "tracks"  # BUILD/tracks/part-NNNNN.parquet: the splits' tracks
# Parquet dictionary-encodes every column unless told otherwise. The CS-LSTM files keep it
# for the split only: their mostly-zero grid ids and float lists come out a third smaller
# and twice as fast to write plain. (STP and MTP keep the default: their bytes stay put.)
CSLSTM_DICTIONARY_COLUMNS = ("split",)
_LAYOUT = ShardLayout()


def cslstm_schema(params: BuildParams) -> pa.Schema:
    """The CS-LSTM shard schema: the `.mat` traj row of the protocol (§7) with its split."""
    cells = 3 * params.cslstm_grid_cells_per_lane
    return pa.schema(
        [
            column("ds_id", pa.int8()),
            column("vehicle_id", pa.int32()),
            column("frame", pa.int32()),
            column("local_x", pa.float32()),
            column("local_y", pa.float32()),
            column("lane_id", pa.int8()),
            column("lat_maneuver", pa.int8()),
            column("lon_maneuver", pa.int8()),
            column("grid", fixed(pa.int32(), cells)),
            column("split", pa.string()),
        ]
    )


def cslstm_tracks_schema() -> pa.Schema:
    """The CS-LSTM tracks files: one row per (split, ds_id, vehicle_id), rows in frame order."""
    return pa.schema(
        [
            column("split", pa.string()),
            column("ds_id", pa.int8()),
            column("vehicle_id", pa.int32()),
            column("frames", listed(pa.int32())),
            column("x", listed(pa.float32())),
            column("y", listed(pa.float32())),
        ]
    )


def cslstm_tracks_dir(build_dir: Path) -> Path:
    """Where a CS-LSTM build keeps its tracks files (the one place that says so)."""
    return Path(build_dir) / CSLSTM_TRACKS_DIR


def write_cslstm_shards(
    con: duckdb.DuckDBPyConnection,
    out_dir: Path,
    params: BuildParams,
    schema: pa.Schema,
    layout: ShardLayout,
    on_part: Callable[[int, int], None] | None,
) -> list[ShardFile]:
    """The kept rows of the protocol as shards, streamed in row groups."""
    columns = ", ".join(schema.names)
    with ShardSink(out_dir, schema, layout, dictionary_columns=CSLSTM_DICTIONARY_COLUMNS) as sink:
        query = f"select {columns} from cslstm_shard_samples"
        stream_query(con, query, sink, layout.rows_per_row_group)
        return sink.close()


def write_cslstm_tracks(
    con: duckdb.DuckDBPyConnection, out_dir: Path, *, layout: ShardLayout = _LAYOUT
) -> list[ShardFile]:
    """The splits' tracks of a CS-LSTM build as `tracks/part-NNNNN.parquet` (names relative)."""
    cslstm_tracks_dir(out_dir).mkdir()
    schema = cslstm_tracks_schema()
    columns = ", ".join(schema.names)
    with ShardSink(
        out_dir,
        schema,
        layout,
        folder=CSLSTM_TRACKS_DIR,
        dictionary_columns=CSLSTM_DICTIONARY_COLUMNS,
    ) as sink:
        query = f"select {columns} from cslstm_shard_tracks"
        stream_query(con, query, sink, layout.rows_per_row_group)
        return sink.close()


def write_more_files(
    con: duckdb.DuckDBPyConnection, out_dir: Path, layout: ShardLayout = _LAYOUT
) -> dict[str, list[ShardFile]]:
    """The files a CS-LSTM build holds beside its shards, by manifest key: its tracks."""
    return {"tracks": write_cslstm_tracks(con, out_dir, layout=layout)}


# Unit and meaning of every column, for docs/output.md (a test fails when the schema
# gains a column this does not describe, or loses one it does).
COLUMN_DOCS: dict[str, tuple[str, str]] = {
    "ds_id": ("", "the recording's dataset id, 1-6"),
    "vehicle_id": ("", "the vehicle"),
    "frame": ("frame (0.1 s)", "the row's frame"),
    "local_x": ("ft", "lateral position, float32"),
    "local_y": ("ft", "position along the road, float32"),
    "lane_id": ("", "the lane, capped at 6 on US-101"),
    "lat_maneuver": ("", "1 keep, 2 left, 3 right"),
    "lon_maneuver": ("", "1 normal, 2 braking"),
    "grid": ("", "vehicle id per grid cell (3 lanes x 13 cells), 0 = empty"),
    "split": ("", "`train`, `val` or `test`"),
}

# Unit and meaning of every column, for docs/output.md (a test fails when the schema
# gains a column this does not describe, or loses one it does).
TRACKS_COLUMN_DOCS: dict[str, tuple[str, str]] = {
    "split": ("", "`train`, `val` or `test`"),
    "ds_id": ("", "the recording's dataset id"),
    "vehicle_id": ("", "the vehicle"),
    "frames": ("frame (0.1 s)", "every frame of the vehicle, ascending"),
    "x": ("ft", "`local_x` per frame, float32"),
    "y": ("ft", "`local_y` per frame, float32"),
}
