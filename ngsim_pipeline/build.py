"""`ngsim build`: input -> DuckDB `tracks` -> sql/ in order -> Parquet shards + manifest."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import duckdb

from ngsim_pipeline import __version__
from ngsim_pipeline.atomic import discard, partial_dir, publish_dir
from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.manifest import MANIFEST_NAME, build_manifest, write_manifest
from ngsim_pipeline.params import PAPER_PRESET, BuildParams
from ngsim_pipeline.pipeline import RelationRun, materialised_relations, run_pipeline
from ngsim_pipeline.progress import step_progress
from ngsim_pipeline.shards import write_cslstm_tracks, write_shards

INSPECT_DB_NAME = "inspect.duckdb"
# A CS-LSTM build joins every kept row with its neighbours (about 8 M rows for the six
# recordings): capped, DuckDB spills instead of growing past 8 GB, and without insertion
# order (every cslstm relation that is read in order says `order by`) it is faster too.
CSLSTM_DUCKDB_SETTINGS = {"memory_limit": "3GB", "preserve_insertion_order": False}
_DUCKDB_MAGIC = b"DUCK"


@dataclass(frozen=True)
class BuildResult:
    """A finished build: where it is, its manifest and how long each relation took."""

    out_dir: Path
    manifest: dict[str, Any]
    relation_runs: tuple[RelationRun, ...]


def is_duckdb_file(path: Path) -> bool:
    """True for a DuckDB database file (such as one `ngsim ingest` wrote)."""
    if not path.is_file():
        return False
    with path.open("rb") as handle:
        head = handle.read(12)
    return head[8:12] == _DUCKDB_MAGIC


def _copy_ingested(con: duckdb.DuckDBPyConnection, db_path: Path) -> list[dict[str, Any]]:
    """Take `tracks` and `ingest_report` from a database that `ngsim ingest` wrote."""
    try:
        source = duckdb.connect(str(db_path), read_only=True)
    except duckdb.Error as exc:
        raise NgsimError(f"{db_path}: cannot open as a DuckDB database: {exc}") from exc
    try:
        tables = {row[0] for row in source.execute("show tables").fetchall()}
        missing = {"tracks", "ingest_report"} - tables
        if missing:
            raise NgsimError(
                f"{db_path}: not a database written by `ngsim ingest`"
                f" (missing tables: {', '.join(sorted(missing))})"
            )
        for table in ("tracks", "ingest_report"):
            data = source.sql(f"select * from {table}").to_arrow_table()
            con.register("ingested_table", data)
            con.execute(f"create table {table} as select * from ingested_table")
            con.unregister("ingested_table")
        inputs: list[dict[str, Any]] = []
        if "ingest_files" in tables:
            for name, size, sha256, shape in source.execute(
                "select name, size, sha256, shape from ingest_files order by name"
            ).fetchall():
                inputs.append({"name": name, "size": size, "sha256": sha256, "shape": shape})
        return inputs
    finally:
        source.close()


def load_input(
    con: duckdb.DuckDBPyConnection,
    inputs: Sequence[str | Path],
    *,
    location: str | None,
    segment: str | None,
    progress: bool,
) -> list[dict[str, Any]]:
    """Fill `tracks` and `ingest_report` from NGSIM files or an ingested database."""
    paths = [Path(p) for p in inputs]
    if len(paths) == 1 and is_duckdb_file(paths[0]):
        return _copy_ingested(con, paths[0])
    from ngsim_pipeline.ingest import load_tracks

    result = load_tracks(con, paths, location=location, segment=segment, progress=progress)
    return [
        {"name": f.name, "size": f.size, "sha256": f.sha256, "shape": f.shape} for f in result.files
    ]


def _check_target(out_dir: Path, force: bool) -> None:
    if not out_dir.exists():
        return
    if not out_dir.is_dir():
        raise NgsimError(f"{out_dir} exists and is not a folder")
    if not any(out_dir.iterdir()):
        return
    if not (out_dir / MANIFEST_NAME).exists():
        raise NgsimError(
            f"{out_dir} exists and holds files that are not an ngsim build; "
            "choose another --out (--force only replaces an earlier build)"
        )
    if not force:
        raise NgsimError(f"{out_dir} already holds a build; pass --force to replace it")


def build(
    inputs: Sequence[str | Path],
    out_dir: str | Path,
    *,
    params: BuildParams = PAPER_PRESET,
    location: str | None = None,
    segment: str | None = None,
    force: bool = False,
    progress: bool = True,
) -> BuildResult:
    """Build the task's dataset (STP, MTP or the CS-LSTM protocol) into `out_dir`, atomically."""
    out_dir = Path(out_dir)
    if not inputs:
        raise NgsimError("no input given: name NGSIM files, folders or an ingested database")
    _check_target(out_dir, force)
    if location is not None:
        params = params.replace(combined_locations=(location.lower(),))
    staged = partial_dir(out_dir)
    try:
        con = duckdb.connect(str(staged / INSPECT_DB_NAME))
        if params.task == "cslstm":
            for name, value in CSLSTM_DUCKDB_SETTINGS.items():
                con.execute(f"set {name} = $value", {"value": value})
        try:
            input_files = load_input(
                con, inputs, location=location, segment=segment, progress=progress
            )
            relations = materialised_relations(params.task)
            with step_progress(progress) as bar:
                task = bar.add_task("build", total=len(relations) + 1, detail="")

                def advance(relation, run: RelationRun) -> None:
                    bar.update(
                        task,
                        advance=1,
                        detail=f"{run.name}: {run.rows:,} rows in {run.seconds:.1f} s",
                    )

                runs = run_pipeline(con, params, on_relation=advance)
                bar.update(task, detail="writing shards")

                def window_done(done: int, total: int) -> None:
                    bar.update(task, detail=f"shards: window {done:,} of {total:,}")

                shards = write_shards(con, staged, params, on_window=window_done)
                tracks = write_cslstm_tracks(con, staged) if params.task == "cslstm" else []
                manifest = build_manifest(
                    con=con,
                    params=params,
                    inputs=input_files,
                    shards=shards,
                    package_version=__version__,
                    tracks=tracks,
                )
                write_manifest(manifest, staged)
                bar.update(task, advance=1, detail=f"{len(shards)} shard(s) written")
            con.execute("checkpoint")
        finally:
            con.close()
        _fsync_tree(staged)
        publish_dir(staged, out_dir)
    except BaseException:
        discard(staged)
        raise
    return BuildResult(out_dir=out_dir, manifest=manifest, relation_runs=tuple(runs))


def _fsync_tree(folder: Path) -> None:
    """Flush every file so that the rename publishes complete data after a crash."""
    for path in sorted(folder.rglob("*")):
        if path.is_file():
            fd = os.open(path, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
