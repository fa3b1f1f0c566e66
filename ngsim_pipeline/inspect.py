"""Opening a finished build to query its relations (as polars DataFrames) with SQL.

:meth:`Build.sql` hands back a whole result; :meth:`Build.stream` hands it back in Arrow
batches as DuckDB makes them, so that `ngsim sql` holds one batch at a time whatever the
result's size.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import duckdb
import polars as pl
import pyarrow as pa

from ngsim_pipeline.build import INSPECT_DB_NAME
from ngsim_pipeline.errors import NgsimError, first_line
from ngsim_pipeline.manifest import MANIFEST_NAME, read_manifest
from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.shards import shard_paths
from ngsim_pipeline.sql_files import pipeline_relations

# An inspection reads the build's tables and nothing else: no file is read or written
# (copy, export, read_csv, attach), no extension installed or loaded, and no query can
# turn these settings back on.
LOCKED_DOWN = (
    ("enable_external_access", False),
    ("autoload_known_extensions", False),
    ("autoinstall_known_extensions", False),
    ("lock_configuration", True),
)


BATCH_ROWS = 10_000  # rows per streamed batch: a few MB for the widest relation


@dataclass
class Streamed:
    """A query's result as it comes: its column names, then its rows in Arrow batches."""

    columns: list[str]
    batches: Iterator[pa.RecordBatch]


def _failed(exc: BaseException) -> NgsimError:
    return NgsimError(f"query failed: {first_line(exc)}")


def _batches(reader: pa.RecordBatchReader) -> Iterator[pa.RecordBatch]:
    """The reader's batches; an error while DuckDB makes one (Arrow hands it on) as one line."""
    try:
        yield from reader
    except (duckdb.Error, pa.ArrowException, OSError, RuntimeError) as exc:
        raise _failed(exc) from None
    finally:
        reader.close()  # a result not read to its end: DuckDB stops making it


class Build:
    """A finished build, opened read-only: its manifest, parameters and relations.

    Every relation of `sql/` (and `tracks`, `ingest_report`, `id_runs`) is a table of the build's
    DuckDB database; :meth:`relation` and :meth:`sql` hand results back as polars
    DataFrames through Arrow.
    """

    def __init__(self, build_dir: str | Path) -> None:
        self.build_dir = Path(build_dir)
        if not (self.build_dir / MANIFEST_NAME).is_file():
            raise NgsimError(f"{self.build_dir}: not an ngsim build (no {MANIFEST_NAME})")
        shard_paths(self.build_dir)  # an old layout is told to rebuild
        db_path = self.build_dir / INSPECT_DB_NAME
        if not db_path.is_file():
            raise NgsimError(f"{self.build_dir}: the build has no {INSPECT_DB_NAME} to query")
        self.manifest: dict[str, Any] = read_manifest(self.build_dir)
        try:
            self.con = duckdb.connect(str(db_path), read_only=True, config=dict(LOCKED_DOWN))
        except duckdb.Error as exc:
            raise NgsimError(
                f"{db_path}: cannot open the build's database ({first_line(exc)})"
            ) from None

    @property
    def params(self) -> BuildParams:
        """The parameters the build was made with."""
        return BuildParams.from_dict(self.manifest["params"])

    def relations(self) -> list[str]:
        """Names of the queryable tables, in pipeline order (inputs first)."""
        present = {row[0] for row in self.con.execute("show tables").fetchall()}
        pipeline = dict.fromkeys(r.name for r in pipeline_relations())
        ordered = ["tracks", "ingest_report", "id_runs", *pipeline]
        return [name for name in ordered if name in present]

    def relation(self, name: str) -> pl.DataFrame:
        """One relation of the pipeline as a polars DataFrame."""
        if name not in self.relations():
            raise NgsimError(
                f"no relation {name!r} in {self.build_dir}; known: {', '.join(self.relations())}"
            )
        return self.sql(f"select * from {name}")

    def sql(self, query: str, parameters: dict[str, Any] | None = None) -> pl.DataFrame:
        """Run a read-only query (values bound as `$name` parameters) and return polars."""
        if not query.strip():
            raise NgsimError("the query is empty: give a SQL statement, e.g. 'show tables'")
        try:
            result = self.con.sql(query, params=parameters or None)
            # A statement without a result (e.g. `pragma`, `set`) gives no rows.
            return pl.DataFrame() if result is None else result.pl()
        except duckdb.Error as exc:
            raise _failed(exc) from None

    def stream(self, query: str, batch_rows: int = BATCH_ROWS) -> Streamed:
        """Run a read-only query; its result as batches of ``batch_rows`` rows, as they come.

        A statement without a result (e.g. `set`) gives no columns and no batches.
        """
        if not query.strip():
            raise NgsimError("the query is empty: give a SQL statement, e.g. 'show tables'")
        try:
            result = self.con.sql(query)
            if result is None:
                return Streamed([], iter(()))
            reader = result.to_arrow_reader(batch_rows)
        except (duckdb.Error, RuntimeError) as exc:  # RuntimeError: DuckDB's Ctrl-C
            raise _failed(exc) from None
        return Streamed(list(reader.schema.names), _batches(reader))

    def interrupt(self) -> None:
        """Stop the query now running (safe from another thread or a signal handler)."""
        self.con.interrupt()

    def close(self) -> None:
        """Close the database connection."""
        self.con.close()

    def __enter__(self) -> Build:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_build(build_dir: str | Path) -> Build:
    """Open a finished build for inspection (read-only)."""
    return Build(build_dir)
