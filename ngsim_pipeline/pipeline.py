"""Runs `sql/` in order on a DuckDB connection, binding parameters by name."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import duckdb

from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.sql_files import SqlRelation, pipeline_relations


@dataclass(frozen=True)
class RelationRun:
    """What running one relation produced: its row count and the time it took.

    A view's rows are not counted (None): counting would compute it once more than the
    shard writer, which reads it once.
    """

    name: str
    rows: int | None
    seconds: float


def bind_values(
    relation: SqlRelation, params: BuildParams, window: dict[str, object] | None = None
) -> dict[str, object]:
    """The parameter values a relation binds: from the one parameter set, plus a window."""
    # derived values computed once in BuildParams, so that SQL does not recompute them
    derived = {"cslstm_grid_cells_per_lane": params.cslstm_grid_cells_per_lane}
    values = params.as_dict() | derived | (window or {})
    missing = [name for name in relation.parameters if name not in values]
    if missing:
        raise NgsimError(f"{relation.path.name} uses unknown parameters: {', '.join(missing)}")
    return {name: values[name] for name in relation.parameters}


def run_relation(
    con: duckdb.DuckDBPyConnection, relation: SqlRelation, params: BuildParams
) -> RelationRun:
    """Materialise one relation as a table (DuckDB cannot bind parameters in a view)."""
    started = time.perf_counter()
    kind = "view" if relation.is_view else "table"
    if relation.is_view and relation.parameters:
        raise NgsimError(f"{relation.path.name}: a view cannot bind parameters")
    try:
        con.execute(
            f"create or replace {kind} {relation.name} as\n{relation.text}",
            bind_values(relation, params),
        )
    except duckdb.Error as exc:
        raise NgsimError(f"sql/{relation.layer}/{relation.path.name} failed: {exc}") from exc
    rows = None
    if not relation.is_view:
        ((rows,),) = con.execute(f"select count(*) from {relation.name}").fetchall()
    return RelationRun(relation.name, rows, time.perf_counter() - started)


def materialised_relations(task: str) -> list[SqlRelation]:
    """The task's relations that become tables (streamed ones are run by the writer)."""
    return [r for r in pipeline_relations(task) if not r.streamed_by]


def streamed_relation(task: str) -> SqlRelation | None:
    """The task's streamed shard relation, if it has one."""
    streamed = [r for r in pipeline_relations(task) if r.streamed_by]
    return streamed[0] if streamed else None


def run_pipeline(
    con: duckdb.DuckDBPyConnection,
    params: BuildParams,
    *,
    on_relation: Callable[[SqlRelation, RelationRun], None] | None = None,
) -> list[RelationRun]:
    """Run the relations of `sql/` that the task needs, in order; stop at the first failure."""
    runs = []
    for relation in materialised_relations(params.task):
        run = run_relation(con, relation, params)
        runs.append(run)
        if on_relation is not None:
            on_relation(relation, run)
    return runs
