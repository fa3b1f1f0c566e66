"""Read NGSIM input into DuckDB tables ``tracks``, ``ingest_report`` and ``id_runs``.

The rows go through DuckDB's own CSV reader; Python only looks at the first bytes of each
file (to tell its shape) and, when a row is bad, at that one line (to say what is wrong).
"""

from __future__ import annotations

import os
import re
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import duckdb
import polars as pl

from ngsim_pipeline.atomic import remove_dead_leftovers
from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.ingest.faults import DROP, drop_faults
from ngsim_pipeline.ingest.files import InputFile, checked_sha256, input_file
from ngsim_pipeline.ingest.plan import Planned, check_one_shape, in_final_order, plan
from ngsim_pipeline.ingest.report import REPORT, build_report, store_report
from ngsim_pipeline.ingest.tracks import (
    RECORDINGS,
    TRACKS,
    build_tracks,
    files_sorted,
    name_combined,
)
from ngsim_pipeline.params import PAPER_PRESET, BuildParams
from ngsim_pipeline.progress import ProgressCallback
from ngsim_pipeline.sources.archives import expand
from ngsim_pipeline.sources.integrity import find_runs, segment_findings, split_reused_ids
from ngsim_pipeline.sources.readers import RAW, create_staging, insert
from ngsim_pipeline.sources.segments import normalise_location

T = TypeVar("T")
_TEMP_TABLES = (RAW, RECORDINGS, DROP, "_ingest_totals")
_SCRATCH = re.compile(r"ngsim-ingest-(?P<pid>\d+)-\w+")
_POLL_S = 0.1


@dataclass(frozen=True)
class IngestResult:
    """What an ingest read and found: the files, one report row per segment, what it skipped."""

    files: tuple[InputFile, ...]
    report: pl.DataFrame
    skipped: tuple[str, ...]


def run_polled(
    con: duckdb.DuckDBPyConnection,
    on_progress: ProgressCallback | None,
    step: str,
    work: Callable[[], T],
) -> T:
    """Run ``work`` (DuckDB calls on ``con``), reporting DuckDB's query progress (percent).

    The work runs in a thread while this one polls; however this one leaves (an error, a
    KeyboardInterrupt), the work is interrupted and its thread joined first, so nothing holds
    the connection once the exception unwinds.
    """
    if on_progress is None:
        return work()
    on_progress(step, 0.0, 100.0, "")
    outcome: dict[str, object] = {}

    def target() -> None:
        try:
            outcome["value"] = work()
        except BaseException as exc:  # handed to the calling thread below
            outcome["error"] = exc

    start = time.perf_counter()
    done = 0.0
    worker = threading.Thread(target=target, daemon=True)
    worker.start()
    try:
        while worker.is_alive():
            worker.join(_POLL_S)
            pct = con.query_progress()
            if pct >= 0:
                done = pct
                on_progress(step, done, 100.0, "")
    except BaseException:
        con.interrupt()
        raise
    finally:
        worker.join()
    if "error" in outcome:
        on_progress(step, done, 100.0, "failed")
        raise outcome["error"]  # type: ignore[misc]
    value = outcome["value"]
    seconds = max(time.perf_counter() - start, 1e-9)
    note = f"{value:,} rows, {value / seconds:,.0f} rows/s" if isinstance(value, int) else ""
    on_progress(step, 100.0, 100.0, note)
    return value  # type: ignore[return-value]


def load_tracks(
    con: duckdb.DuckDBPyConnection,
    inputs: Sequence[str | Path],
    *,
    location: str | None = None,
    segment: str | None = None,
    on_progress: ProgressCallback | None = None,
    twin: str = "txt",
    params: BuildParams = PAPER_PRESET,
) -> IngestResult:
    """Create tables `tracks`, `ingest_report` and `id_runs` in an open connection.

    ``twin`` picks which of a zip's twins (.txt or .csv) of a segment is read; ``params``
    gives the ingest's checks (spreadsheet row limit, reused ids) and whether to split ids.
    ``on_progress`` hears one step per file read and one for the checks (in percent).
    """
    if not inputs:
        raise NgsimError("no input given: name NGSIM files or folders")
    location = normalise_location(location) if location is not None else None
    # Extracted zip members of killed runs (the folder name holds the pid that made it).
    remove_dead_leftovers(Path(tempfile.gettempdir()), _SCRATCH)
    with (
        tempfile.TemporaryDirectory(prefix=f"ngsim-ingest-{os.getpid()}-") as scratch,
        ThreadPoolExecutor(max_workers=1) as hasher,
    ):
        planned, skipped = plan(expand(inputs, Path(scratch)), location, segment, twin)
        # Hashing runs beside DuckDB's read (hashlib lets go of the GIL).
        hashes: list[Future[str]] = [hasher.submit(checked_sha256, p) for p in planned]
        try:
            report = _read_and_check(con, planned, location, on_progress, params)
        finally:
            for table in _TEMP_TABLES:
                con.execute(f"drop table if exists {table}")
        files = tuple(input_file(p, h.result()) for p, h in zip(planned, hashes, strict=True))
    return IngestResult(files=files, report=report, skipped=tuple(skipped))


def _read_and_check(
    con: duckdb.DuckDBPyConnection,
    planned: list[Planned],
    location: str | None,
    on_progress: ProgressCallback | None,
    params: BuildParams,
) -> pl.DataFrame:
    """Stage every planned file's rows, then make ``tracks`` and the report from them."""
    fast = in_final_order(planned)
    # Rows that may already be in final order are staged where tracks will live.
    create_staging(con, temporary=not fast)
    rows_in_file: dict[int, int] = {}
    for idx, item in enumerate(planned):
        rows_in_file[idx] = run_polled(
            con,
            on_progress,
            item.cand.name,
            lambda idx=idx, item=item: insert(
                con,
                item.cand.path,
                item.cand.shown,
                item.shape,
                idx,
                item.segment,
                item.location,
            ),
        )
    combined_ids = [i for i, p in enumerate(planned) if p.segment is None]
    recordings = name_combined(con, combined_ids, location) if combined_ids else {}
    shapes = check_one_shape(planned, recordings)
    return run_polled(
        con,
        on_progress,
        "segments, faults, order",
        lambda: _finish(con, planned, recordings, shapes, fast, rows_in_file, params),
    )


def _finish(
    con: duckdb.DuckDBPyConnection,
    planned: list[Planned],
    recordings: dict[tuple[str, int], str],
    shapes: dict[str, str],
    fast: bool,
    rows_in_file: dict[int, int],
    params: BuildParams,
) -> pl.DataFrame:
    """Replace ``tracks`` and ``ingest_report`` in one transaction (the old ones survive errors)."""
    con.execute("begin transaction")
    try:
        con.execute(f"drop table if exists {TRACKS}")
        con.execute(f"drop table if exists {REPORT}")
        in_order, repeats = files_sorted(con) if fast else (False, True)
        ord_col = build_tracks(con, recordings, in_order)
        read = {
            seg: (n, ids)
            for seg, n, ids in con.execute(
                f"select segment, count(*), list(distinct _file_idx) from {TRACKS} group by segment"
            ).fetchall()
        }
        faults = drop_faults(con, ord_col, may_repeat=repeats or not in_order)
        find_runs(
            con,
            TRACKS,
            input_order=ord_col if ord_col == "_ord" else None,
            ordered_files=[i for i, p in enumerate(planned) if p.segment is not None],
            max_gap_frames=params.reused_id_max_gap_frames,
        )
        findings = segment_findings(
            con,
            rows_in_file,
            {seg: ids for seg, (_, ids) in read.items()},
            params.spreadsheet_row_limit,
        )
        for col in ("_ord", "_file_idx") if ord_col == "_ord" else ("_file_idx",):
            con.execute(f"alter table {TRACKS} drop column {col}")
        if params.split_reused_ids:
            split_reused_ids(con, TRACKS)
        names = [p.cand.name for p in planned]
        report = build_report(con, names, shapes, read, faults, findings, params)
        store_report(con, report)
        con.execute("commit")
    except BaseException:
        con.execute("rollback")
        raise
    return report
