"""Opening a finished build to query its relations (as polars DataFrames) with SQL."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import duckdb
import polars as pl

from ngsim_pipeline.build import INSPECT_DB_NAME
from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.manifest import MANIFEST_NAME, read_manifest
from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.sql_files import pipeline_relations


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
        db_path = self.build_dir / INSPECT_DB_NAME
        if not db_path.is_file():
            raise NgsimError(f"{self.build_dir}: the build has no {INSPECT_DB_NAME} to query")
        self.manifest: dict[str, Any] = read_manifest(self.build_dir)
        self.con = duckdb.connect(str(db_path), read_only=True)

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
        try:
            return self.con.sql(query, params=parameters or None).pl()
        except duckdb.Error as exc:
            raise NgsimError(f"query failed: {exc}") from exc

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
