"""Writes a build's `inspect.duckdb` once, from the in-memory database the pipeline ran in.

The pipeline runs in memory (no storage writes while it works); at the end every table
is copied into the inspection database, and every relation marked `-- inspected as:
view` (or `-- materialised as: view`) is stored as its SQL instead, so a large relation
that is cheap to recompute costs no disk and no write time. `ngsim sql` sees both alike.
"""

from __future__ import annotations

from pathlib import Path

import duckdb

from ngsim_pipeline.sql_files import SqlRelation, pipeline_relations

INSPECT_DB_NAME = "inspect.duckdb"  # a build's inspection database, beside its manifest
_ALIAS = "inspect_target"


def _tables(con: duckdb.DuckDBPyConnection) -> list[str]:
    rows = con.execute(
        "select table_name from information_schema.tables"
        " where table_catalog = current_database() and table_type = 'BASE TABLE'"
        " order by table_name"
    ).fetchall()
    return [name for (name,) in rows]


def write_inspect_db(con: duckdb.DuckDBPyConnection, path: Path, task: str) -> None:
    """Store the tables of `con` and the task's view relations in a new database at `path`."""
    views: list[SqlRelation] = [
        r for r in pipeline_relations(task) if r.is_view or r.is_inspected_as_view
    ]
    view_names = {r.name for r in views}
    con.execute("attach $path as " + _ALIAS, {"path": str(path)})
    try:
        for name in _tables(con):
            if name not in view_names:
                con.execute(f"create table {_ALIAS}.{name} as select * from {name}")
    finally:
        con.execute("detach " + _ALIAS)
    # Views are made in the file itself, so that their names resolve there when opened.
    target = duckdb.connect(str(path))
    try:
        for relation in views:
            target.execute(f"create view {relation.name} as\n{relation.text}")
        target.execute("checkpoint")
    finally:
        target.close()
