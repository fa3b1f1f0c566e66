"""Opening a finished build to query its relations (as polars DataFrames) with SQL."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import duckdb
import polars as pl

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
            raise NgsimError(f"query failed: {first_line(exc)}") from None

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
