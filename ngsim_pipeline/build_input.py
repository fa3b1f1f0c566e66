"""A build's input: NGSIM files read by ingest, or the tables of an ingested database."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import duckdb

from ngsim_pipeline.errors import NgsimError, first_line
from ngsim_pipeline.params import PAPER_PRESET, BuildParams
from ngsim_pipeline.progress import ProgressCallback
from ngsim_pipeline.sources.ingested import check_ingested
from ngsim_pipeline.sources.integrity import RUNS

_DUCKDB_MAGIC = b"DUCK"


@dataclass(frozen=True)
class Loaded:
    """What was loaded: the input files (name, size, sha256, shape) and those skipped."""

    inputs: list[dict[str, Any]]
    skipped: tuple[str, ...]


def is_duckdb_file(path: Path) -> bool:
    """True for a DuckDB database file (such as one `ngsim ingest` wrote)."""
    if not path.is_file():
        return False
    try:
        with path.open("rb") as handle:
            head = handle.read(12)
    except OSError:  # unreadable: reading it as NGSIM input names the problem
        return False
    return head[8:12] == _DUCKDB_MAGIC


def _copy_ingested(
    con: duckdb.DuckDBPyConnection, db_path: Path, params: BuildParams = PAPER_PRESET
) -> list[dict[str, Any]]:
    """Take `tracks` and `ingest_report` (and `id_runs`) from a database `ngsim ingest` wrote."""
    try:
        source = duckdb.connect(str(db_path), read_only=True)
    except duckdb.Error as exc:
        raise NgsimError(
            f"{db_path}: cannot open as a DuckDB database: {first_line(exc)}"
        ) from None
    try:
        tables = {row[0] for row in source.execute("show tables").fetchall()}
        check_ingested(source, db_path, tables)  # tables, columns and rows, in one line
        _check_ingest_settings(source, db_path, params)
        # id_runs is absent from databases of older versions
        data = {
            t: source.sql(f"select * from {t}").to_arrow_table()
            for t in ("tracks", "ingest_report", RUNS)
            if t in tables
        }
        inputs: list[dict[str, Any]] = []
        if "ingest_files" in tables:
            for name, size, sha256, shape in source.execute(
                "select name, size, sha256, shape from ingest_files order by name"
            ).fetchall():
                inputs.append({"name": name, "size": size, "sha256": sha256, "shape": shape})
    except duckdb.Error as exc:  # a damaged file (truncated, failed checksum) fails on read
        raise NgsimError(f"{db_path}: damaged DuckDB database: {first_line(exc)}") from None
    finally:
        source.close()
    for table, rows in data.items():
        con.register("ingested_table", rows)
        con.execute(f"create table {table} as select * from ingested_table")
        con.unregister("ingested_table")
    return inputs


def _check_ingest_settings(
    source: duckdb.DuckDBPyConnection, db_path: Path, params: BuildParams
) -> None:
    """The reused-id settings act at ingest: an ingested database must have used the build's."""
    columns = {row[0] for row in source.execute("describe ingest_report").fetchall()}
    for name in ("reused_id_max_gap_frames", "split_reused_ids"):
        wanted = getattr(params, name)
        used = (
            {
                row[0]
                for row in source.execute(f"select distinct {name} from ingest_report").fetchall()
            }
            if name in columns
            else {getattr(PAPER_PRESET, name)}
        )
        if used != {wanted}:
            raise NgsimError(
                f"{db_path}: ingested with {name}={', '.join(map(str, sorted(used)))}, but this"
                f" build asks for {wanted}; it acts at ingest: build from the NGSIM files instead"
            )


def load_input(
    con: duckdb.DuckDBPyConnection,
    inputs: Sequence[str | Path],
    *,
    location: str | None,
    segment: str | None,
    on_progress: ProgressCallback | None = None,
    twin: str = "txt",
    params: BuildParams = PAPER_PRESET,
) -> list[dict[str, Any]]:
    """Fill `tracks` and `ingest_report` from NGSIM files or an ingested database."""
    return load(
        con,
        inputs,
        location=location,
        segment=segment,
        on_progress=on_progress,
        twin=twin,
        params=params,
    ).inputs


def load(
    con: duckdb.DuckDBPyConnection,
    inputs: Sequence[str | Path],
    *,
    location: str | None,
    segment: str | None,
    on_progress: ProgressCallback | None,
    twin: str,
    params: BuildParams,
) -> Loaded:
    """As `load_input`, also saying which files were skipped (an ingested database: none)."""
    paths = [Path(p) for p in inputs]
    if len(paths) == 1 and is_duckdb_file(paths[0]):
        if twin != "txt":
            raise NgsimError(
                f"{paths[0]}: --twin chooses files at ingest; pass it to `ngsim ingest`"
            )
        return Loaded(_copy_ingested(con, paths[0], params), ())
    from ngsim_pipeline.ingest import load_tracks

    result = load_tracks(
        con,
        paths,
        location=location,
        segment=segment,
        on_progress=on_progress,
        twin=twin,
        params=params,
    )
    files = [
        {"name": f.name, "size": f.size, "sha256": f.sha256, "shape": f.shape} for f in result.files
    ]
    return Loaded(files, result.skipped)
