"""What a database written by `ngsim ingest` must hold for a build to read it.

Checked before anything is copied: a database of other tables (or of an older layout)
is told apart from a damaged one, and one with no rows never replaces a good build.
"""

from __future__ import annotations

from pathlib import Path

import duckdb

from ngsim_pipeline.columns import COLUMNS
from ngsim_pipeline.errors import NgsimError

# The columns the pipeline's SQL reads, per table; more columns are kept, never needed.
NEEDED = {
    "tracks": ("segment", "location", *COLUMNS),
    "ingest_report": ("segment", "location", "source_shape"),
}


def check_ingested(source: duckdb.DuckDBPyConnection, db_path: Path, tables: set[str]) -> None:
    """Refuse (one line) a database without ``NEEDED``'s tables and columns, or without rows."""
    missing = sorted(set(NEEDED) - tables)
    if missing:
        raise NgsimError(
            f"{db_path}: not a database written by `ngsim ingest`"
            f" (missing tables: {', '.join(missing)})"
        )
    for table, needed in NEEDED.items():
        have = {
            name
            for (name,) in source.execute(
                "select column_name from information_schema.columns"
                " where table_catalog = current_database() and table_name = $table",
                {"table": table},
            ).fetchall()
        }
        lacking = [c for c in needed if c not in have]
        if lacking:
            raise NgsimError(
                f"{db_path}: not a database written by `ngsim ingest` (table {table} lacks"
                f" column(s) {', '.join(lacking)})"
            )
    ((rows,),) = source.execute("select count(*) from tracks").fetchall()
    if rows == 0:
        raise NgsimError(
            f"{db_path}: the ingested database holds no rows (table tracks is empty):"
            " nothing to build"
        )
