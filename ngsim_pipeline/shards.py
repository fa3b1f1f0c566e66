"""Writes the `shard_samples` relation as Parquet shards with fixed-size list columns."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import duckdb
import pyarrow as pa
import pyarrow.parquet as pq

from ngsim_pipeline.params import BuildParams

N_SLOTS = 9  # the target and its eight neighbour slots (SPEC §3)
SHARD_SORT_KEY = ("segment", "target_id", "frame")


@dataclass(frozen=True)
class ShardLayout:
    """How samples are cut into files and row groups (not a selection rule)."""

    rows_per_file: int = 65_536
    rows_per_row_group: int = 8_192
    compression: str = "zstd"


@dataclass(frozen=True)
class ShardFile:
    """One written shard: its file name, rows and checksum (for the manifest)."""

    name: str
    rows: int
    sha256: str


def shard_schema(params: BuildParams) -> pa.Schema:
    """The Parquet schema of SPEC §5, with list widths taken from the parameters."""
    hist_width = N_SLOTS * params.history_points * 2
    fut_width = params.future_points * 2

    def fixed(value_type: pa.DataType, width: int) -> pa.DataType:
        return pa.list_(pa.field("item", value_type, nullable=False), width)

    return pa.schema(
        [
            pa.field("segment", pa.string(), nullable=False),
            pa.field("target_id", pa.int32(), nullable=False),
            pa.field("frame", pa.int32(), nullable=False),
            pa.field("lc_frame", pa.int32(), nullable=False),
            pa.field("lc_direction", pa.string(), nullable=False),
            pa.field("split", pa.string(), nullable=False),
            pa.field("slot_ids", fixed(pa.int32(), N_SLOTS), nullable=False),
            pa.field("hist", fixed(pa.float32(), hist_width), nullable=False),
            pa.field("hist_mask", fixed(pa.bool_(), N_SLOTS), nullable=False),
            pa.field("fut", fixed(pa.float32(), fut_width), nullable=False),
            pa.field("origin", fixed(pa.float64(), 2), nullable=False),
            pa.field("slot_lane", fixed(pa.int8(), N_SLOTS), nullable=False),
            pa.field("slot_size", fixed(pa.float32(), N_SLOTS * 2), nullable=False),
            pa.field("n_neighbours", pa.int8(), nullable=False),
        ]
    )


def _file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def write_shards(
    con: duckdb.DuckDBPyConnection,
    out_dir: Path,
    params: BuildParams,
    *,
    relation: str = "shard_samples",
    layout: ShardLayout = ShardLayout(),
) -> list[ShardFile]:
    """Write `part-NNNNN.parquet` files from a relation, rows in shard order.

    An empty relation still gives one (empty) shard, so a build always has a schema.
    """
    schema = shard_schema(params)
    columns = ", ".join(schema.names)
    order = ", ".join(SHARD_SORT_KEY)
    table = con.sql(f"select {columns} from {relation} order by {order}").to_arrow_table()
    # DuckDB hands back variable lists; the schema makes them fixed-size and non-null.
    table = table.cast(schema)
    files: list[ShardFile] = []
    for start in range(0, max(table.num_rows, 1), layout.rows_per_file):
        chunk = table.slice(start, layout.rows_per_file)
        path = out_dir / f"part-{len(files):05d}.parquet"
        pq.write_table(
            chunk,
            path,
            row_group_size=layout.rows_per_row_group,
            compression=layout.compression,
            write_statistics=True,
        )
        files.append(ShardFile(path.name, chunk.num_rows, _file_sha256(path)))
    return files
