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
from ngsim_pipeline.atomic import discard, partial_dir, publish_dir, remove_dead_leftovers
from ngsim_pipeline.errors import NgsimError, first_line
from ngsim_pipeline.guards import check_paths
from ngsim_pipeline.inspect_db import write_inspect_db
from ngsim_pipeline.manifest import MANIFEST_NAME, build_manifest, write_manifest
from ngsim_pipeline.params import PAPER_PRESET, BuildParams
from ngsim_pipeline.pipeline import RelationRun, materialised_relations, run_pipeline
from ngsim_pipeline.progress import step_progress
from ngsim_pipeline.shards import write_cslstm_tracks, write_shards
from ngsim_pipeline.sources.ingested import check_ingested
from ngsim_pipeline.sources.integrity import RUNS

INSPECT_DB_NAME = "inspect.duckdb"
# A CS-LSTM build windows over every row and sorts every kept row (about 8 M for the six
# recordings): without insertion order (every cslstm relation that is read in order says
# `order by`) it is faster and smaller. Set after ingest, whose rowids keep the input order.
CSLSTM_DUCKDB_SETTINGS = {"preserve_insertion_order": False}
_DUCKDB_MAGIC = b"DUCK"
_SCRATCH = re.compile(r"ngsim-build-(?P<pid>\d+)-\w+")
# DuckDB's working memory (at most this, and at most 80 % of the machine's); beyond it
# the in-memory pipeline spills to a scratch folder. Keeps an STP or MTP build under 4 GB.
DUCKDB_MEMORY_LIMIT_MB = 3000
# A CS-LSTM build of the six recordings holds 8 M rows in five relations; at 3 GB its grid
# windows spill (about 8 s more), at 4.5 GB they do not, for a peak of about 4.6 GB.
CSLSTM_DUCKDB_MEMORY_LIMIT_MB = 4500


@dataclass(frozen=True)
class BuildResult:
    """A finished build: its manifest, relation and phase timings and what ingest found."""

    out_dir: Path
    manifest: dict[str, Any]
    relation_runs: tuple[RelationRun, ...]
    skipped: tuple[str, ...] = ()  # input files not read, each with the reason
    ingest_report: pl.DataFrame | None = None  # one row per segment, as `ngsim ingest` reports
    phase_seconds: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class _Loaded:
    inputs: list[dict[str, Any]]
    skipped: tuple[str, ...]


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


def _memory_limit_mb(task: str) -> int:
    """The task's DuckDB memory cap, or 80 % of the physical memory if that is less."""
    cap = CSLSTM_DUCKDB_MEMORY_LIMIT_MB if task == "cslstm" else DUCKDB_MEMORY_LIMIT_MB
    try:
        physical_mb = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2**20
    except (AttributeError, ValueError, OSError):
        return cap
    return max(256, min(cap, physical_mb * 8 // 10))


def _pipeline_connection(scratch: Path, task: str) -> duckdb.DuckDBPyConnection:
    """An in-memory DuckDB with explicit threads and memory limit, spilling to `scratch`."""
    return duckdb.connect(
        ":memory:",
        config={
            "threads": os.cpu_count() or 1,
            "memory_limit": f"{_memory_limit_mb(task)}MB",
            "temp_directory": str(scratch),
        },
    )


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
    progress: bool,
    twin: str = "txt",
    params: BuildParams = PAPER_PRESET,
) -> list[dict[str, Any]]:
    """Fill `tracks` and `ingest_report` from NGSIM files or an ingested database."""
    return _load(
        con,
        inputs,
        location=location,
        segment=segment,
        progress=progress,
        twin=twin,
        params=params,
    ).inputs


def _load(
    con: duckdb.DuckDBPyConnection,
    inputs: Sequence[str | Path],
    *,
    location: str | None,
    segment: str | None,
    progress: bool,
    twin: str,
    params: BuildParams,
) -> _Loaded:
    """As `load_input`, also saying which files were skipped (an ingested database: none)."""
    paths = [Path(p) for p in inputs]
    if len(paths) == 1 and is_duckdb_file(paths[0]):
        if twin != "txt":
            raise NgsimError(
                f"{paths[0]}: --twin chooses files at ingest; pass it to `ngsim ingest`"
            )
        return _Loaded(_copy_ingested(con, paths[0], params), ())
    from ngsim_pipeline.ingest import load_tracks

    result = load_tracks(
        con,
        paths,
        location=location,
        segment=segment,
        progress=progress,
        twin=twin,
        params=params,
    )
    files = [
        {"name": f.name, "size": f.size, "sha256": f.sha256, "shape": f.shape} for f in result.files
    ]
    return _Loaded(files, result.skipped)


def _check_target(out_dir: Path, force: bool) -> None:
    if not out_dir.exists():
        return
    if not out_dir.is_dir():
        raise NgsimError(f"{out_dir} exists and is not a folder")
    try:
        empty = not any(out_dir.iterdir())
    except OSError as exc:
        raise NgsimError(f"--out {out_dir}: cannot be read ({exc.strerror or exc})") from None
    if empty:
        return
    if not (out_dir / MANIFEST_NAME).exists():
        raise NgsimError(
            f"{out_dir} exists and holds files that are not an ngsim build; "
            "choose another --out (--force only replaces an earlier build)"
        )
    if not force:
        raise NgsimError(f"{out_dir} already holds a build; pass --force to replace it")


def build(
    inputs: Sequence[str | Path],
    out_dir: str | Path,
    *,
    params: BuildParams = PAPER_PRESET,
    location: str | None = None,
    segment: str | None = None,
    force: bool = False,
    progress: bool = True,
    twin: str = "txt",
) -> BuildResult:
    """Build the task's dataset (STP, MTP or the CS-LSTM protocol) into `out_dir`, atomically.

    ``twin`` picks which of a zip's twins of each segment is read: ``txt`` (complete) or
    ``csv`` (cut at a spreadsheet's row limit in the US-101 zip: the paper's input).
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
    clock = _PhaseClock()
    # Spill folders of killed builds (the name holds the pid that made it).
    remove_dead_leftovers(Path(tempfile.gettempdir()), _SCRATCH)
    try:
        with tempfile.TemporaryDirectory(prefix=f"ngsim-build-{os.getpid()}-") as scratch:
            con = _pipeline_connection(Path(scratch), params.task)
            try:
                with clock.phase("ingest"):
                    loaded = _load(
                        con,
                        inputs,
                        location=location,
                        segment=segment,
                        progress=progress,
                        twin=twin,
                        params=params,
                    )
                # not before: the conflict rule and the already-sorted fast path read rowids
                if params.task == "cslstm":
                    for name, value in CSLSTM_DUCKDB_SETTINGS.items():
                        con.execute(f"set {name} = $value", {"value": value})
                manifest, runs = _run_and_write(con, staged, params, loaded.inputs, progress, clock)
                report = con.sql("select * from ingest_report order by segment").pl()
            finally:
                con.close()
        with clock.phase("publish"):
            _fsync_tree(staged)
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
    progress: bool,
    clock: _PhaseClock,
) -> tuple[dict[str, Any], list[RelationRun]]:
    """Run the relations, write shards, manifest and `inspect.duckdb` into `staged`."""
    relations = materialised_relations(params.task)
    with step_progress(progress) as bar:
        task = bar.add_task("build", total=len(relations) + 2, detail="")

        def advance(relation, run: RelationRun) -> None:
            bar.update(
                task,
                advance=1,
                detail=f"{run.name}: {_rows_text(run.rows)} in {run.seconds:.1f} s",
            )

        with clock.phase("relations"):
            runs = run_pipeline(con, params, on_relation=advance)
        bar.update(task, detail="writing shards")

        def window_done(done: int, total: int) -> None:
            bar.update(task, detail=f"shards: part {done:,} of {total:,}")

        with clock.phase("shards"):
            shards = write_shards(con, staged, params, on_window=window_done)
            tracks = write_cslstm_tracks(con, staged) if params.task == "cslstm" else []
        with clock.phase("manifest"):
            manifest = build_manifest(
                con=con,
                params=params,
                inputs=input_files,
                shards=shards,
                package_version=__version__,
                tracks=tracks,
            )
            write_manifest(manifest, staged)
        bar.update(task, advance=1, detail=f"{len(shards)} shard(s) written; {INSPECT_DB_NAME}")
        with clock.phase(INSPECT_DB_NAME):
            write_inspect_db(con, staged / INSPECT_DB_NAME, params.task)
        bar.update(task, advance=1, detail=f"{len(shards)} shard(s) written")
    return manifest, runs


def _rows_text(rows: int | None) -> str:
    return "a view" if rows is None else f"{rows:,} rows"


def _fsync_tree(folder: Path) -> None:
    """Flush every file so that the rename publishes complete data after a crash."""
    for path in sorted(folder.rglob("*")):
        if path.is_file():
            fd = os.open(path, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
