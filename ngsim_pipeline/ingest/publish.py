"""`ingest`: a DuckDB file with the tracks, published in one rename (the old file or the new)."""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path

import duckdb

from ngsim_pipeline.atomic import remove_dead_leftovers
from ngsim_pipeline.errors import NgsimError, first_line, output_space
from ngsim_pipeline.guards import check_paths, check_replaceable_file
from ngsim_pipeline.ingest.load import IngestResult, load_tracks
from ngsim_pipeline.params import PAPER_PRESET, BuildParams
from ngsim_pipeline.progress import ProgressCallback

FILES = "ingest_files"  # written by `ingest` only: one row per InputFile


def _check_db(db: Path, inputs: Sequence[str | Path]) -> None:
    check_paths(db, inputs, "--db")
    if db.is_dir():
        raise NgsimError(f"--db {db} is a folder, expected a database file name")
    if not db.parent.exists():
        raise NgsimError(f"--db {db}: folder {db.parent} does not exist")
    check_replaceable_file(db, "--db")


def _record_files(con: duckdb.DuckDBPyConnection, result: IngestResult) -> None:
    """The files read, so that a build from this database can name them in its manifest."""
    con.execute(f"create table {FILES} (name VARCHAR, size BIGINT, sha256 VARCHAR, shape VARCHAR)")
    con.executemany(
        f"insert into {FILES} values (?, ?, ?, ?)",
        [(f.name, f.size, f.sha256, f.shape) for f in result.files],
    )


def ingest(
    inputs: Sequence[str | Path],
    db: str | Path,
    *,
    location: str | None = None,
    segment: str | None = None,
    on_progress: ProgressCallback | None = None,
    twin: str = "txt",
    params: BuildParams = PAPER_PRESET,
) -> IngestResult:
    """Write a DuckDB file with tracks + ingest_report, atomically (temp file, then os.replace).

    The file also holds ``ingest_files`` (name, size, sha256, shape of each file read) and
    ``id_runs`` (see ``load_tracks``).
    """
    db = Path(db)
    _check_db(db, inputs)
    # Temp databases (and their WAL, spill folder) of killed ingests into the same --db.
    remove_dead_leftovers(
        db.parent, re.compile(rf"\.{re.escape(db.name)}\.(?P<pid>\d+)\.tmp(\.wal|\.tmp)?")
    )
    tmp = db.with_name(f".{db.name}.{os.getpid()}.tmp")
    leftovers = (tmp, tmp.with_name(tmp.name + ".wal"))
    for path in leftovers:
        path.unlink(missing_ok=True)
    with output_space(db):  # a full disk: the database named, not the input being read
        return _write_db(db, tmp, leftovers, inputs, location, segment, on_progress, twin, params)


def _write_db(
    db: Path,
    tmp: Path,
    leftovers: tuple[Path, ...],
    inputs: Sequence[str | Path],
    location: str | None,
    segment: str | None,
    on_progress: ProgressCallback | None,
    twin: str,
    params: BuildParams,
) -> IngestResult:
    """Load into the temporary database `tmp` and rename it to `db`; `tmp` is gone either way."""
    try:
        try:
            con = duckdb.connect(str(tmp))
        except duckdb.Error as exc:
            raise NgsimError(
                f"--db {db}: cannot write in folder {db.parent} ({first_line(exc)})"
            ) from None
        try:
            result = load_tracks(
                con,
                inputs,
                location=location,
                segment=segment,
                on_progress=on_progress,
                twin=twin,
                params=params,
            )
            _record_files(con, result)
            con.execute("checkpoint")
        finally:
            con.close()
        # A WAL left by the old database must not be replayed into the new one.
        Path(f"{db}.wal").unlink(missing_ok=True)
        os.replace(tmp, db)
    finally:
        for path in leftovers:
            path.unlink(missing_ok=True)
    return result
