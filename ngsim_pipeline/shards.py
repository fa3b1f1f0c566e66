"""The shard contract: folders, file names, metadata, schema and writer (docs/selection.md §5).

What is particular to a task (its columns, how its rows are gathered) is in its folder
under `ngsim_pipeline/tasks/`; the Parquet sink they feed is `shard_sink.py`.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import duckdb
import pyarrow as pa

from ngsim_pipeline import quality
from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.tasks import get_task

SCHEMA_VERSION = 1  # of the shard columns and the manifest (docs/selection.md §5)
SHARDS_DIR = "shards"  # a build's shards: BUILD/shards/part-NNNNN.parquet
SOURCE_RATE_HZ = 10  # NGSIM rows are 0.1 s apart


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


def build_files(build_dir: Path, manifest: dict, kind: str = "shards") -> list[Path]:
    """The files of a build its manifest lists under `kind` ("shards", or "tracks"), in order."""
    return [Path(build_dir) / entry["name"] for entry in manifest.get(kind, [])]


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


def fixed(value_type: pa.DataType, width: int) -> pa.DataType:
    """A fixed-size list type of non-null items."""
    return pa.list_(pa.field("item", value_type, nullable=False), width)


def listed(value_type: pa.DataType) -> pa.DataType:
    """A variable-size list type of non-null items."""
    return pa.list_(pa.field("item", value_type, nullable=False))


def column(name: str, kind: pa.DataType) -> pa.Field:
    """A non-null shard column."""
    return pa.field(name, kind, nullable=False)


def shard_schema(params: BuildParams) -> pa.Schema:
    """The shard schema of the task being built."""
    return get_task(params.task).shard_schema(params)


def write_shards(
    con: duckdb.DuckDBPyConnection,
    out_dir: Path,
    params: BuildParams,
    *,
    layout: ShardLayout = ShardLayout(),
    on_window: Callable[[int, int], None] | None = None,
) -> list[ShardFile]:
    """Write `shards/part-NNNNN.parquet` files of the task's samples, rows in shard order.

    Every file carries :func:`shard_metadata`; the task's writer fills them, in parts
    (`on_window(done, total)` reports them) so that memory stays bounded.
    """
    schema = shard_schema(params).with_metadata(shard_metadata(params))
    (out_dir / SHARDS_DIR).mkdir(exist_ok=True)
    return get_task(params.task).write_shards(con, out_dir, params, schema, layout, on_window)
