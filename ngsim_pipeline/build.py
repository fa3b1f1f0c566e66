"""`ngsim build`: input -> DuckDB `tracks` -> sql/ in order -> Parquet shards + manifest."""

from __future__ import annotations

import os
import re
import tempfile
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import duckdb
import polars as pl

from ngsim_pipeline import __version__
from ngsim_pipeline.atomic import (
    discard,
    fsync_tree,
    partial_dir,
    publish_dir,
    remove_dead_leftovers,
)
from ngsim_pipeline.build_input import is_duckdb_file, load, load_input
from ngsim_pipeline.errors import NgsimError, output_space
from ngsim_pipeline.guards import check_paths, check_target
from ngsim_pipeline.inspect_db import INSPECT_DB_NAME, write_inspect_db
from ngsim_pipeline.manifest import MANIFEST_NAME, build_manifest, write_manifest
from ngsim_pipeline.params import PAPER_PRESET, BuildParams
from ngsim_pipeline.pipeline import RelationRun, materialised_relations, run_pipeline
from ngsim_pipeline.progress import ProgressCallback
from ngsim_pipeline.shards import write_shards
from ngsim_pipeline.tasks import Task, get_task

__all__ = ["INSPECT_DB_NAME", "BuildResult", "build", "is_duckdb_file", "load_input"]
_SCRATCH = re.compile(r"ngsim-build-(?P<pid>\d+)-\w+")
_STEP = "build"  # the progress step of the relations, shards, manifest and inspect.duckdb


@dataclass(frozen=True)
class BuildResult:
    """A finished build: its manifest, relation and phase timings and what ingest found."""

    out_dir: Path
    manifest: dict[str, Any]
    relation_runs: tuple[RelationRun, ...]
    skipped: tuple[str, ...] = ()  # input files not read, each with the reason
    ingest_report: pl.DataFrame | None = None  # one row per segment, as `ngsim ingest` reports
    phase_seconds: tuple[tuple[str, float], ...] = ()


class _PhaseClock:
    """Wall seconds of each phase of a build, in the order they ran."""

    def __init__(self) -> None:
        self.seconds: list[tuple[str, float]] = []

    @contextmanager
    def phase(self, name: str) -> Iterator[None]:
        started = time.perf_counter()
        try:
            yield
        finally:
            self.seconds.append((name, time.perf_counter() - started))


def _memory_limit_mb(task: Task) -> int:
    """The task's DuckDB memory cap, or 80 % of the physical memory if that is less."""
    cap = task.memory_limit_mb
    try:
        physical_mb = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2**20
    except (AttributeError, ValueError, OSError):
        return cap
    return max(256, min(cap, physical_mb * 8 // 10))


def _pipeline_connection(scratch: Path, task: Task) -> duckdb.DuckDBPyConnection:
    """An in-memory DuckDB with explicit threads and memory limit, spilling to `scratch`."""
    return duckdb.connect(
        ":memory:",
        config={
            "threads": os.cpu_count() or 1,
            "memory_limit": f"{_memory_limit_mb(task)}MB",
            "temp_directory": str(scratch),
        },
    )


def _check_target(out_dir: Path, force: bool) -> None:
    check_target(out_dir, force, MANIFEST_NAME, "a build")


def build(
    inputs: Sequence[str | Path],
    out_dir: str | Path,
    *,
    params: BuildParams = PAPER_PRESET,
    location: str | None = None,
    segment: str | None = None,
    force: bool = False,
    twin: str = "txt",
    on_progress: ProgressCallback | None = None,
    progress: bool = False,
) -> BuildResult:
    """Build the dataset of `params.task` into `out_dir`, atomically.

    ``twin`` picks which of a zip's twins of each segment is read: ``txt`` (complete) or
    ``csv`` (cut at a spreadsheet's row limit in the US-101 zip: the paper's input).
    ``on_progress`` hears of each step; ``progress`` is kept for old callers and draws
    nothing (the library shows no display).
    """
    out_dir = Path(out_dir)
    if not inputs:
        raise NgsimError("no input given: name NGSIM files, folders or an ingested database")
    check_paths(out_dir, inputs, "--out")
    _check_target(out_dir, force)
    if location is not None:
        params = params.replace(combined_locations=(location.lower(),))
    # A link to a build: replace the folder it points to, and keep the link.
    target = out_dir.resolve() if out_dir.is_symlink() else out_dir
    try:
        staged = partial_dir(target)
    except OSError as exc:
        raise NgsimError(
            f"--out {out_dir}: cannot write in {target.parent} ({exc.strerror or exc})"
        ) from None
    try:
        # Spill folders of killed builds (the name holds the pid that made it).
        remove_dead_leftovers(Path(tempfile.gettempdir()), _SCRATCH)
        # a full disk (the build's or the spill folder's): one line, the staged folder removed
        with output_space(out_dir):
            return _build_staged(inputs, out_dir, target, staged, params, location, segment,
                                 force, twin, on_progress)  # fmt: skip
    except BaseException:  # also a Ctrl-C before _build_staged's own clean-up is in place
        discard(staged)
        raise


def _build_staged(
    inputs: Sequence[str | Path],
    out_dir: Path,
    target: Path,
    staged: Path,
    params: BuildParams,
    location: str | None,
    segment: str | None,
    force: bool,
    twin: str,
    on_progress: ProgressCallback | None,
) -> BuildResult:
    """Build into `staged` and publish it as `target`; `staged` is gone either way."""
    clock = _PhaseClock()
    try:
        with tempfile.TemporaryDirectory(prefix=f"ngsim-build-{os.getpid()}-") as scratch:
            task = get_task(params.task)
            con = _pipeline_connection(Path(scratch), task)
            try:
                with clock.phase("ingest"):
                    loaded = load(
                        con,
                        inputs,
                        location=location,
                        segment=segment,
                        on_progress=on_progress,
                        twin=twin,
                        params=params,
                    )
                # not before: the conflict rule and the already-sorted fast path read rowids
                for name, value in task.duckdb_settings.items():
                    con.execute(f"set {name} = $value", {"value": value})
                manifest, runs = _run_and_write(
                    con, staged, params, loaded.inputs, on_progress, clock
                )
                report = con.sql("select * from ingest_report order by segment").pl()
            finally:
                con.close()
        with clock.phase("publish"):
            fsync_tree(staged)
            publish_dir(staged, target, replace=force)
    except BaseException:
        discard(staged)
        raise
    return BuildResult(
        out_dir=out_dir,
        manifest=manifest,
        relation_runs=tuple(runs),
        skipped=loaded.skipped,
        ingest_report=report,
        phase_seconds=tuple(clock.seconds),
    )


def _run_and_write(
    con: duckdb.DuckDBPyConnection,
    staged: Path,
    params: BuildParams,
    input_files: list[dict[str, Any]],
    on_progress: ProgressCallback | None,
    clock: _PhaseClock,
) -> tuple[dict[str, Any], list[RelationRun]]:
    """Run the relations, write shards, manifest and `inspect.duckdb` into `staged`."""
    task = get_task(params.task)
    total = len(materialised_relations(params.task)) + 2
    done = 0

    def report(detail: str, advance: int = 0) -> None:
        nonlocal done
        done += advance
        if on_progress is not None:
            on_progress(_STEP, done, total, detail)

    report("")
    with clock.phase("relations"):
        runs = run_pipeline(
            con,
            params,
            on_relation=lambda _, run: report(
                f"{run.name}: {_rows_text(run.rows)} in {run.seconds:.1f} s", 1
            ),
        )
    report("writing shards")
    with clock.phase("shards"):
        shards = write_shards(
            con,
            staged,
            params,
            on_window=lambda part, parts: report(f"shards: part {part:,} of {parts:,}"),
        )
        more = task.write_more_files(con, staged) if task.write_more_files else {}
    with clock.phase("manifest"):
        manifest = build_manifest(
            con=con,
            params=params,
            inputs=input_files,
            shards=shards,
            package_version=__version__,
            more_files=more,
        )
        write_manifest(manifest, staged)
    report(f"{len(shards)} shard(s) written; {INSPECT_DB_NAME}", 1)
    with clock.phase(INSPECT_DB_NAME):
        write_inspect_db(con, staged / INSPECT_DB_NAME, params.task)
    report(f"{len(shards)} shard(s) written", 1)
    return manifest, runs


def _rows_text(rows: int | None) -> str:
    return "a view" if rows is None else f"{rows:,} rows"
