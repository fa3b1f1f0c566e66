"""Writes the shard relations as Parquet files with fixed-size list columns (SPEC §5)."""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import duckdb
import pyarrow as pa
import pyarrow.parquet as pq

from ngsim_pipeline import quality
from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.mtp_arrays import (
    N_TARGET_PLACES,
    load_track_arrays,
    mtp_nodes,
    window_table,
)
from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.pipeline import bind_values, streamed_relation
from ngsim_pipeline.stp_arrays import (
    N_SLOTS,
    SLOT_COLUMNS,
    load_positions,
    sample_blocks,
    sample_table,
)

SCHEMA_VERSION = 1  # of the shard columns and the manifest (SPEC §5)
SHARDS_DIR = "shards"  # a build's shards: BUILD/shards/part-NNNNN.parquet
SOURCE_RATE_HZ = 10  # NGSIM rows are 0.1 s apart
SORT_KEYS = {
    "stp": ("segment", "target_id", "frame"),
    "mtp": ("segment", "frame", "ego_id"),
    "cslstm": ("ds_id", "vehicle_id", "frame"),
}
# Shard files encoded at once, beside the next rows' SQL and layout (each holds a file's
# rows: about 360 MB for MTP's 33 nodes, 85 MB for STP)
_FILES_ENCODED_AT_ONCE = 2
CSLSTM_TRACKS_DIR = "tracks"  # BUILD/tracks/part-NNNNN.parquet: the splits' tracks
# Parquet dictionary-encodes every column unless told otherwise. The CS-LSTM files keep it
# for the split only: their mostly-zero grid ids and float lists come out a third smaller
# and twice as fast to write plain. (STP and MTP keep the default: their bytes stay put.)
CSLSTM_DICTIONARY_COLUMNS = ("split",)


@dataclass(frozen=True)
class ShardLayout:
    """How samples are cut into files and row groups (not a selection rule)."""

    rows_per_file: int = 65_536
    rows_per_row_group: int = 8_192
    compression: str = "zstd"
    frames_per_window: int = 300  # MTP: frames of one segment per streamed query


@dataclass(frozen=True)
class ShardFile:
    """One written shard: its file name, rows and checksum (for the manifest)."""

    name: str  # relative to the build folder: shards/part-NNNNN.parquet
    rows: int
    sha256: str


def shard_paths(build_dir: Path) -> list[Path]:
    """The shard files of a build, in order; a build of the old layout is told to rebuild."""
    paths = sorted((build_dir / SHARDS_DIR).glob("part-*.parquet"))
    if not paths and any(build_dir.glob("part-*.parquet")):
        raise NgsimError(
            f"{build_dir}: an old build (shards beside manifest.json, not in {SHARDS_DIR}/);"
            " rebuild it with this version of `ngsim build`"
        )
    return paths


def params_fingerprint(params: BuildParams) -> str:
    """sha256 of the build's parameters as canonical JSON: equal parameters, equal value."""
    text = quality.fingerprint_text(params)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def shard_metadata(params: BuildParams) -> dict[str, str]:
    """Key-value metadata of every shard file, so that a shard copied alone says what it is."""
    return {
        "ngsim.schema_version": str(SCHEMA_VERSION),
        "ngsim.task": params.task,
        "ngsim.units": "ft",
        "ngsim.source_rate_hz": str(SOURCE_RATE_HZ),
        "ngsim.history_frames": str(params.history_frames),
        "ngsim.history_step_frames": str(params.history_step_frames),
        "ngsim.history_points": str(params.history_points),
        "ngsim.future_frames": str(params.future_frames),
        "ngsim.future_step_frames": str(params.future_step_frames),
        "ngsim.future_points": str(params.future_points),
        "ngsim.params_sha256": params_fingerprint(params),
    } | quality.shard_metadata(params)


def _fixed(value_type: pa.DataType, width: int) -> pa.DataType:
    return pa.list_(pa.field("item", value_type, nullable=False), width)


def _field(name: str, kind: pa.DataType) -> pa.Field:
    return pa.field(name, kind, nullable=False)


def stp_schema(params: BuildParams) -> pa.Schema:
    """The STP shard schema of SPEC §5, list widths from the parameters."""
    points, future = params.history_points, params.future_points
    return pa.schema(
        [
            _field("segment", pa.string()),
            _field("target_id", pa.int32()),
            _field("frame", pa.int32()),
            _field("lc_frame", pa.int32()),
            _field("lc_direction", pa.string()),
            _field("split", pa.string()),
            _field("slot_ids", _fixed(pa.int32(), N_SLOTS)),
            _field("hist", _fixed(pa.float32(), N_SLOTS * points * 2)),
            _field("hist_mask", _fixed(pa.bool_(), N_SLOTS)),
            _field("fut", _fixed(pa.float32(), future * 2)),
            _field("origin", _fixed(pa.float64(), 2)),
            _field("slot_lane", _fixed(pa.int8(), N_SLOTS)),
            _field("slot_size", _fixed(pa.float32(), N_SLOTS * 2)),
            _field("n_neighbours", pa.int8()),
        ]
    )


def mtp_schema(params: BuildParams) -> pa.Schema:
    """The MTP shard schema of docs/mtp.md, list widths from the parameters."""
    nodes, points, future = mtp_nodes(params), params.history_points, params.future_points
    return pa.schema(
        [
            _field("segment", pa.string()),
            _field("ego_id", pa.int32()),
            _field("frame", pa.int32()),
            _field("split", pa.string()),
            _field("node_ids", _fixed(pa.int32(), nodes)),
            _field("node_role", _fixed(pa.int8(), nodes)),
            _field("hist", _fixed(pa.float32(), nodes * points * 2)),
            _field("hist_mask", _fixed(pa.bool_(), nodes)),
            _field("fut", _fixed(pa.float32(), N_TARGET_PLACES * future * 2)),
            _field("fut_mask", _fixed(pa.bool_(), N_TARGET_PLACES)),
            _field("node_slots", _fixed(pa.int8(), (1 + N_TARGET_PLACES) * 8)),
            _field("origin", _fixed(pa.float64(), 2)),
            _field("node_lane", _fixed(pa.int8(), nodes)),
            _field("node_size", _fixed(pa.float32(), nodes * 2)),
            _field("n_targets", pa.int8()),
            _field("n_surrounding", pa.int8()),
            _field("surrounding_dropped", pa.int16()),
        ]
    )


def cslstm_schema(params: BuildParams) -> pa.Schema:
    """The CS-LSTM shard schema: the `.mat` traj row of the protocol (§7) with its split."""
    cells = 3 * params.cslstm_grid_cells_per_lane
    return pa.schema(
        [
            _field("ds_id", pa.int8()),
            _field("vehicle_id", pa.int32()),
            _field("frame", pa.int32()),
            _field("local_x", pa.float32()),
            _field("local_y", pa.float32()),
            _field("lane_id", pa.int8()),
            _field("lat_maneuver", pa.int8()),
            _field("lon_maneuver", pa.int8()),
            _field("grid", _fixed(pa.int32(), cells)),
            _field("split", pa.string()),
        ]
    )


def cslstm_tracks_schema() -> pa.Schema:
    """The CS-LSTM tracks files: one row per (split, ds_id, vehicle_id), rows in frame order."""
    return pa.schema(
        [
            _field("split", pa.string()),
            _field("ds_id", pa.int8()),
            _field("vehicle_id", pa.int32()),
            _field("frames", pa.list_(pa.field("item", pa.int32(), nullable=False))),
            _field("x", pa.list_(pa.field("item", pa.float32(), nullable=False))),
            _field("y", pa.list_(pa.field("item", pa.float32(), nullable=False))),
        ]
    )


def build_files(build_dir: Path, manifest: dict, kind: str = "shards") -> list[Path]:
    """The files of a build its manifest lists under `kind` ("shards", or "tracks"), in order."""
    return [Path(build_dir) / entry["name"] for entry in manifest.get(kind, [])]


def cslstm_tracks_dir(build_dir: Path) -> Path:
    """Where a CS-LSTM build keeps its tracks files (the one place that says so)."""
    return Path(build_dir) / CSLSTM_TRACKS_DIR


def shard_schema(params: BuildParams) -> pa.Schema:
    """The shard schema of the task being built."""
    schemas = {"stp": stp_schema, "mtp": mtp_schema, "cslstm": cslstm_schema}
    return schemas[params.task](params)


def file_sha256(path: Path) -> str:
    """sha256 of a file's bytes, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _mtp_windows(con: duckdb.DuckDBPyConnection, frames: int) -> Iterator[tuple[str, int, int]]:
    """(segment, frame_from, frame_to) windows covering every MTP sample, in shard order."""
    bounds = con.execute(
        "select segment, min(frame), max(frame) from int_mtp_samples group by 1 order by 1"
    ).fetchall()
    for segment, first, last in bounds:
        for start in range(first, last + 1, frames):
            yield segment, start, start + frames


def write_shards(
    con: duckdb.DuckDBPyConnection,
    out_dir: Path,
    params: BuildParams,
    *,
    layout: ShardLayout = ShardLayout(),
    on_window: Callable[[int, int], None] | None = None,
) -> list[ShardFile]:
    """Write `shards/part-NNNNN.parquet` files of the task's samples, rows in shard order.

    Every file carries :func:`shard_metadata`. STP gathers the arrays of the materialised
    `shard_samples` a row group of samples at a time; MTP runs the streamed relation window
    by window (`on_window(done, total)` reports progress of either), so memory stays bounded.
    """
    schema = shard_schema(params).with_metadata(shard_metadata(params))
    (out_dir / SHARDS_DIR).mkdir(exist_ok=True)
    if params.task == "cslstm":
        return _write_cslstm(con, out_dir, schema, layout)
    if params.task == "stp":
        with _ShardSink(out_dir, schema, layout) as sink:
            return _write_stp(con, sink, params, on_window)
    relation = streamed_relation(params.task)
    assert relation is not None
    tracks = load_track_arrays(con)
    windows = list(_mtp_windows(con, layout.frames_per_window))
    with _ShardSink(out_dir, schema, layout) as sink:
        for done, (segment, start, stop) in enumerate(windows, start=1):
            values = bind_values(
                relation,
                params,
                {"stream_segment": segment, "frame_from": start, "frame_to": stop},
            )
            nodes = con.sql(relation.text, params=values).to_arrow_table()
            sink.add(window_table(nodes, tracks, params, schema))
            if on_window is not None:
                on_window(done, len(windows))
        return sink.close()


class _ShardSink:
    """Cuts a stream of tables into files and row groups whose bounds depend on rows only.

    A file holds `rows_per_file` rows (rounded up to whole row groups), the last one the
    rest; an empty stream still gives one file. Each file is encoded in a thread of its
    own, up to `_FILES_ENCODED_AT_ONCE` at once (pyarrow releases the GIL), while the
    caller queries and lays out the next rows. Use it in a `with` block.
    """

    def __init__(
        self,
        out_dir: Path,
        schema: pa.Schema,
        layout: ShardLayout,
        folder: str = SHARDS_DIR,
        dictionary_columns: tuple[str, ...] | None = None,
    ) -> None:
        self.out_dir, self.schema, self.layout, self.folder = out_dir, schema, layout, folder
        # Parquet's use_dictionary: every column (None), or only these
        self.use_dictionary = True if dictionary_columns is None else list(dictionary_columns)
        group = layout.rows_per_row_group
        self.rows_per_file = -(-layout.rows_per_file // group) * group
        self._pool = ThreadPoolExecutor(max_workers=_FILES_ENCODED_AT_ONCE)
        self._files: list[Future[ShardFile]] = []
        self._pending: list[pa.Table] = []
        self._pending_rows = 0

    def __enter__(self) -> _ShardSink:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)

    def add(self, table: pa.Table) -> None:
        # DuckDB hands back variable lists; the schema makes them fixed-size and non-null.
        self._pending.append(table.cast(self.schema))
        self._pending_rows += table.num_rows
        while self._pending_rows >= self.rows_per_file:
            self._cut(self.rows_per_file)

    def _cut(self, rows: int) -> None:
        merged = pa.concat_tables(self._pending) if self._pending else self.schema.empty_table()
        head, rest = merged.slice(0, rows), merged.slice(rows)
        self._pending, self._pending_rows = [rest], rest.num_rows
        name = f"{self.folder}/part-{len(self._files):05d}.parquet"
        # wait for a thread before queueing more: bounds the rows held in memory
        running = [f for f in self._files if not f.done()]
        if len(running) >= _FILES_ENCODED_AT_ONCE:
            running[0].result()
        self._files.append(self._pool.submit(self._write_file, name, head))

    def _write_file(self, name: str, table: pa.Table) -> ShardFile:
        group = self.layout.rows_per_row_group
        with pq.ParquetWriter(
            self.out_dir / name,
            self.schema,
            compression=self.layout.compression,
            use_dictionary=self.use_dictionary,
        ) as writer:
            for start in range(0, max(table.num_rows, 1), group):
                writer.write_table(table.slice(start, group), row_group_size=group)
        return ShardFile(name, table.num_rows, file_sha256(self.out_dir / name))

    def close(self) -> list[ShardFile]:
        """Write what is left; the files in order, once every thread is done."""
        if self._pending_rows or not self._files:
            self._cut(self._pending_rows)  # an empty build still gets one shard
        return [future.result() for future in self._files]


def _write_stp(
    con: duckdb.DuckDBPyConnection,
    sink: _ShardSink,
    params: BuildParams,
    on_window: Callable[[int, int], None] | None,
) -> list[ShardFile]:
    """The STP samples in shard order, their arrays gathered a row group at a time."""
    xy = load_positions(con)
    order = ", ".join((*SORT_KEYS["stp"], "slot"))
    slots = con.sql(
        f"select {', '.join(SLOT_COLUMNS)} from shard_samples order by {order}"
    ).to_arrow_table()
    blocks = list(sample_blocks(slots, sink.layout.rows_per_row_group))
    for done, block in enumerate(blocks, start=1):
        sink.add(sample_table(block, xy, params, sink.schema))
        if on_window is not None:
            on_window(done, len(blocks))
    return sink.close()


def _stream(con: duckdb.DuckDBPyConnection, query: str, sink: _ShardSink, batch_rows: int) -> None:
    """Feed a query's rows to a sink in record batches, never the whole result at once."""
    reader = con.sql(query).to_arrow_reader(batch_rows)
    for batch in reader:
        sink.add(pa.Table.from_batches([batch]).select(sink.schema.names))


def _write_cslstm(
    con: duckdb.DuckDBPyConnection, out_dir: Path, schema: pa.Schema, layout: ShardLayout
) -> list[ShardFile]:
    """The kept rows of the protocol as shards, streamed in row groups."""
    columns = ", ".join(schema.names)
    with _ShardSink(out_dir, schema, layout, dictionary_columns=CSLSTM_DICTIONARY_COLUMNS) as sink:
        _stream(con, f"select {columns} from cslstm_shard_samples", sink, layout.rows_per_row_group)
        return sink.close()


def write_cslstm_tracks(
    con: duckdb.DuckDBPyConnection, out_dir: Path, *, layout: ShardLayout = ShardLayout()
) -> list[ShardFile]:
    """The splits' tracks of a CS-LSTM build as `tracks/part-NNNNN.parquet` (names relative)."""
    cslstm_tracks_dir(out_dir).mkdir()
    schema = cslstm_tracks_schema()
    columns = ", ".join(schema.names)
    with _ShardSink(
        out_dir,
        schema,
        layout,
        folder=CSLSTM_TRACKS_DIR,
        dictionary_columns=CSLSTM_DICTIONARY_COLUMNS,
    ) as sink:
        _stream(con, f"select {columns} from cslstm_shard_tracks", sink, layout.rows_per_row_group)
        return sink.close()
