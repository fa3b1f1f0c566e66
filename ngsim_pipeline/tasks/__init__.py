"""The tasks the pipeline builds: one folder each, and the one table naming them.

A task folder (``ngsim_pipeline/tasks/<name>/``) declares in its ``TASK`` what is particular
to it: presets, which SQL it runs, shard schema and writer, manifest sections, DuckDB
settings, explainer, exporters and the build report. The core reaches a task only through
:func:`get_task`, by name, so no core module imports a task folder.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import duckdb
    import pyarrow as pa

    from ngsim_pipeline.params import BuildParams
    from ngsim_pipeline.report import Block
    from ngsim_pipeline.shards import ShardFile

# The one place a task name maps to its folder (a module exposing `TASK`).
TASKS: dict[str, str] = {
    "stp": "ngsim_pipeline.tasks.stp",
    "mtp": "ngsim_pipeline.tasks.mtp",
    "cslstm": "ngsim_pipeline.tasks.cslstm",
}
# DuckDB's working memory (at most this, and at most 80 % of the machine's); beyond it
# the in-memory pipeline spills to a scratch folder. Keeps an STP or MTP build under 4 GB.
DEFAULT_MEMORY_LIMIT_MB = 3000


@dataclass(frozen=True)
class Exporter:
    """One export format of a task: what it writes, the function, what it needs installed."""

    help: str
    write: Callable[..., list[Path]]  # (build_dir, out_dir, *, force, on_split) -> paths
    needs: str = ""  # what to install when the writer's imports fail


@dataclass(frozen=True)
class DocumentedFile:
    """A kind of file a build writes, as docs/output.md shows it."""

    schema: Callable[[BuildParams], pa.Schema]
    columns: Mapping[str, tuple[str, str]]  # column -> (unit, meaning)


@dataclass(frozen=True)
class Task:
    """What one task declares; the core builds, describes and explains through it."""

    name: str
    # name -> parameters; the first is the task's own (`--task` without `--preset`)
    presets: Mapping[str, BuildParams]
    # runs the sql/ files without a `-- task:` line (the shared selection layers)
    runs_unmarked_sql: bool
    sort_keys: tuple[str, ...]  # the shards' row order
    shard_schema: Callable[[BuildParams], pa.Schema]
    # (con, out_dir, params, schema, layout, on_part) -> the shard files, in order
    write_shards: Callable[..., list[ShardFile]]
    # (con, params) -> the manifest's task sections: segments, counts, split, ...
    manifest_sections: Callable[[duckdb.DuckDBPyConnection, BuildParams], dict[str, Any]]
    # (con, out_dir, layout) -> more files than the shards, by manifest key ("tracks")
    write_more_files: Callable[..., dict[str, list[ShardFile]]] | None = None
    derived_params: Callable[[BuildParams], dict[str, Any]] = lambda p: {}
    duckdb_settings: Mapping[str, object] = field(default_factory=dict)  # set after ingest
    memory_limit_mb: int = DEFAULT_MEMORY_LIMIT_MB
    # the files' schemas and column meanings for the docs, by file kind
    documented_files: Mapping[str, DocumentedFile] = field(default_factory=dict)
    # (build_dir, vehicle_id, segment) -> an explanation with `blocks()`
    explain: Callable[..., Any] | None = None
    exporters: Mapping[str, Exporter] = field(default_factory=dict)
    # (manifest, out_dir, notes) -> what `ngsim build` says after the ingest report
    report: Callable[[dict[str, Any], Path, list[Block]], list[Block]] = lambda m, o, n: n
    # the split unit of a vehicle split and how many a manifest holds (for notes)
    split_unit: str = "vehicle"
    split_anchors: Callable[[dict[str, Any]], int] = lambda manifest: 0


def task_names() -> tuple[str, ...]:
    """Every task the pipeline builds, in the table's order."""
    return tuple(TASKS)


@cache
def get_task(name: str) -> Task:
    """The task called ``name`` (a KeyError naming the known tasks for any other)."""
    if name not in TASKS:
        raise KeyError(f"unknown task {name!r}; known: {', '.join(TASKS)}")
    task = importlib.import_module(TASKS[name]).TASK
    if task.name != name:
        raise RuntimeError(f"{TASKS[name]} says its task is {task.name!r}, not {name!r}")
    return task


def all_tasks() -> tuple[Task, ...]:
    """Every task, in the table's order."""
    return tuple(get_task(name) for name in TASKS)


def preset_params(name: str) -> BuildParams | None:
    """The parameters of the preset called ``name`` (of whichever task declares it), or None."""
    for task in all_tasks():
        if name in task.presets:
            return task.presets[name]
    return None


def all_presets() -> dict[str, BuildParams]:
    """Every preset of every task, by name, in the table's order."""
    return {name: p for task in all_tasks() for name, p in task.presets.items()}
