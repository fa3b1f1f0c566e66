"""Read NGSIM input in any of its three shapes into DuckDB tables ``tracks`` and ``ingest_report``.

Shapes, segment names and fault rules are those of SPEC §1. The rows go through DuckDB's
own CSV reader; Python only looks at the first bytes of each file (to tell its shape) and,
when a row is bad, at that one line (to say what is wrong with it).
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import TypeVar

import duckdb
import polars as pl
from rich.progress import Progress

from ngsim_pipeline.atomic import remove_dead_leftovers
from ngsim_pipeline.columns import COLUMNS
from ngsim_pipeline.errors import InputError, NgsimError, first_line
from ngsim_pipeline.guards import check_paths
from ngsim_pipeline.params import PAPER_PRESET, BuildParams
from ngsim_pipeline.progress import short_label
from ngsim_pipeline.sources.archives import Candidate, expand
from ngsim_pipeline.sources.detect import NotNgsim, Shape, detect
from ngsim_pipeline.sources.integrity import find_runs, segment_findings, split_reused_ids
from ngsim_pipeline.sources.readers import RAW, create_staging, gzip_damage, insert
from ngsim_pipeline.sources.segments import (
    Recording,
    name_recordings,
    normalise_location,
    per_segment_name,
)

T = TypeVar("T")
TRACKS = "tracks"
REPORT = "ingest_report"
FILES = "ingest_files"  # written by `ingest` only: one row per InputFile
_TEMP_TABLES = (RAW, "_ingest_recordings", "_ingest_drop", "_ingest_totals")
_SCRATCH = re.compile(r"ngsim-ingest-(?P<pid>\d+)-\w+")

REPORT_SCHEMA = {
    "segment": pl.Utf8,
    "location": pl.Utf8,
    "source_shape": pl.Utf8,
    "source_files": pl.List(pl.Utf8),
    "rows_read": pl.Int64,
    "rows": pl.Int64,
    "vehicles": pl.Int64,
    "first_frame": pl.Int32,
    "last_frame": pl.Int32,
    "lanes": pl.List(pl.Int32),
    "duplicate_rows_dropped": pl.Int64,
    "conflicting_rows": pl.Int64,
    "conflicting_keys": pl.Int64,
    # the traps of the shipped files (sources/integrity.py), and the settings they used
    "truncated_at_row_limit": pl.Boolean,
    "vehicles_cut": pl.List(pl.Int32),
    "ids_with_gaps": pl.Int64,
    "reused_id_max_gap_frames": pl.Int32,
    "split_reused_ids": pl.Boolean,
}
TWINS = ("txt", "csv")


@dataclass(frozen=True)
class InputFile:
    """One file that was read: its name (no absolute path), size, content hash and shape."""

    name: str
    size: int
    sha256: str
    shape: str  # "txt" | "csv" | "combined"


@dataclass(frozen=True)
class IngestResult:
    """What an ingest read and found: the files, one report row per segment, what it skipped."""

    files: tuple[InputFile, ...]
    report: pl.DataFrame
    skipped: tuple[str, ...]


@dataclass(frozen=True)
class _Planned:
    cand: Candidate
    shape: Shape
    segment: str | None  # None for a combined CSV: its segments come from the data
    location: str | None


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as fh:
        while chunk := fh.read(1 << 22):
            digest.update(chunk)
    return digest.hexdigest()


def _checked_sha256(item: _Planned) -> str:
    """The file's hash; for a gzip file, also its stream checked (DuckDB does not check it)."""
    digest = _sha256(item.cand.path)
    if item.shape.compression == "gzip":
        damage = gzip_damage(item.cand.path)
        if damage is not None:
            raise InputError(item.cand.shown, f"damaged gzip data ({damage})")
    return digest


def _stem_key(name: str) -> tuple[str, str]:
    """(folder, stem) of a file name, to pair a per-segment `.txt` with its `.csv` twin."""
    path = PurePosixPath(name.replace(":", "/"))
    stem = path.name.lower().removesuffix(".gz").removesuffix(".txt").removesuffix(".csv")
    return (str(path.parent), stem)


def _plan(
    candidates: list[Candidate], location: str | None, segment: str | None, twin: str = "txt"
) -> tuple[list[_Planned], list[str]]:
    """Shape and segment of every candidate; what is skipped, and why.

    Of a segment's two twins inside a container, only the ``twin`` one is read.
    """
    skipped: list[str] = []
    shaped: list[tuple[Candidate, Shape]] = []
    for cand in candidates:
        if cand.skip is not None:  # a zip member told from its first bytes, not extracted
            skipped.append(f"{cand.name} ({cand.skip})")
            continue
        try:
            shape = detect(cand.path, cand.shown)
        except NotNgsim as exc:
            if cand.in_container:
                skipped.append(f"{cand.name} ({exc})")
                continue
            raise InputError(cand.shown, f"not an NGSIM file: {exc}") from None
        except OSError as exc:
            raise InputError(cand.shown, f"cannot be read ({exc.strerror or exc})") from None
        shaped.append((cand, shape))
    # NGSIM's zips hold each segment twice, as .txt and .csv: read one of them (the complete
    # original text by default; the CSVs are cut at a spreadsheet's row limit).
    if twin not in TWINS:
        raise NgsimError(f"--twin expects txt or csv, got {twin!r}")
    other = "csv" if twin == "txt" else "txt"
    chosen = {_stem_key(c.name): c.name for c, s in shaped if s.kind == twin and c.in_container}
    kept: list[tuple[Candidate, Shape]] = []
    for cand, shape in shaped:
        read = chosen.get(_stem_key(cand.name)) if shape.kind == other else None
        if read is not None and cand.in_container:
            skipped.append(f"{cand.name} (twin of {read}, which is read)")
        else:
            kept.append((cand, shape))
    if not kept:
        listed = "; ".join(skipped) if skipped else "nothing found"
        raise NgsimError(f"no NGSIM file among the inputs ({listed})")
    per_segment = [c for c, s in kept if s.kind != "combined"]
    if segment is not None:
        combined = [c.name for c, s in kept if s.kind == "combined"]
        if combined:
            raise NgsimError(
                f"--segment does not apply to the combined CSV {combined[0]}: its recordings"
                " are told apart by their data"
            )
        if len(per_segment) > 1:
            raise NgsimError(
                f"--segment names one recording, but {len(per_segment)} files were given"
            )
    planned: list[_Planned] = []
    for cand, shape in kept:
        if shape.kind == "combined":
            planned.append(_Planned(cand, shape, None, location))
            continue
        named = per_segment_name(
            cand.name.rsplit(":", 1)[-1], cand.folders, location=location, segment=segment
        )
        planned.append(_Planned(cand, shape, named.segment, named.location))
    return planned, skipped


@contextmanager
def _progress_display(enabled: bool) -> Iterator[Progress | None]:
    """A rich progress display on stderr, or None."""
    if not enabled:
        yield None
        return
    from rich.console import Console
    from rich.progress import BarColumn, TaskProgressColumn, TextColumn, TimeElapsedColumn

    with Progress(
        TextColumn("{task.description}"),
        BarColumn(bar_width=20),
        TaskProgressColumn(),
        TextColumn("{task.fields[note]}"),
        TimeElapsedColumn(),
        console=Console(stderr=True),
    ) as bar:
        yield bar


def _run_polled(
    con: duckdb.DuckDBPyConnection, bar: Progress | None, label: str, work: Callable[[], T]
) -> T:
    """Run ``work`` (DuckDB calls on ``con``), showing DuckDB's query progress under ``label``."""
    if bar is None:
        return work()
    task = bar.add_task(short_label(label), total=100, note="")
    outcome: dict[str, object] = {}

    def target() -> None:
        try:
            outcome["value"] = work()
        except BaseException as exc:  # handed to the calling thread below
            outcome["error"] = exc

    start = time.perf_counter()
    worker = threading.Thread(target=target, daemon=True)
    worker.start()
    try:
        while worker.is_alive():
            worker.join(0.1)
            pct = con.query_progress()
            if pct >= 0:
                bar.update(task, completed=pct)
    except KeyboardInterrupt:
        con.interrupt()
        worker.join()
        raise
    if "error" in outcome:
        bar.update(task, note="failed")
        raise outcome["error"]  # type: ignore[misc]
    value = outcome["value"]
    seconds = max(time.perf_counter() - start, 1e-9)
    note = f"{value:,} rows, {value / seconds:,.0f} rows/s" if isinstance(value, int) else ""
    bar.update(task, completed=100, note=note)
    return value  # type: ignore[return-value]


def _name_combined(
    con: duckdb.DuckDBPyConnection, combined_ids: list[int], location: str | None
) -> dict[tuple[str, int], str]:
    rows = con.execute(
        f"""
        select location, (global_time - 100 * frame_id)::BIGINT as start, count(*) as n
        from {RAW}
        where list_contains($ids, file_idx) and ($location is null or location = $location)
        group by all
        """,
        {"ids": combined_ids, "location": location},
    ).fetchall()
    if not rows:
        raise NgsimError(f"the combined CSV holds no rows of location {location}")
    return name_recordings(Recording(loc, start, n) for loc, start, n in rows)


def _check_one_shape(planned: list[_Planned], recordings: dict[tuple[str, int], str]) -> dict:
    shapes: dict[str, set[str]] = {}
    files: dict[str, list[str]] = {}
    for item in planned:
        if item.segment is not None:
            shapes.setdefault(item.segment, set()).add(item.shape.kind)
            files.setdefault(item.segment, []).append(item.cand.name)
    for name in recordings.values():
        shapes.setdefault(name, set()).add("combined")
    for seg, kinds in shapes.items():
        if len(kinds) > 1:
            raise NgsimError(
                f"segment {seg} comes from inputs of different shapes ({', '.join(sorted(kinds))}):"
                " pass one of them"
            )
    return {seg: kinds.pop() for seg, kinds in shapes.items()}


def _in_final_order(planned: list[_Planned]) -> bool:
    """Whether files, read in turn, can give rows already in ``tracks`` order.

    True when there is no combined CSV and each file is a later segment than the one before;
    then only the order inside each file is left to check (NGSIM ships it sorted).
    """
    segments = [p.segment for p in planned]
    if any(seg is None for seg in segments):
        return False
    return all(a < b for a, b in zip(segments, segments[1:], strict=False))


def _files_sorted(con: duckdb.DuckDBPyConnection) -> tuple[bool, bool]:
    """Whether each file's rows are in (vehicle_id, frame_id) order; whether a key repeats."""
    unsorted, repeats = con.execute(
        f"""
        select
            count(*) filter (
                where prev_vehicle > vehicle_id
                or (prev_vehicle = vehicle_id and prev_frame > frame_id)
            ),
            count(*) filter (where prev_vehicle = vehicle_id and prev_frame = frame_id)
        from (
            select vehicle_id, frame_id,
                lag(vehicle_id) over by_input as prev_vehicle,
                lag(frame_id) over by_input as prev_frame
            from {RAW}
            window by_input as (partition by file_idx order by rowid)
        )
        """
    ).fetchone()
    # In sorted rows every repeated key sits next to its twin, so `repeats` is exact.
    return unsorted == 0, repeats > 0


def _build_tracks(
    con: duckdb.DuckDBPyConnection, recordings: dict[tuple[str, int], str], sorted_rows: bool
) -> str:
    """Make ``tracks`` from the staged rows; the column that holds the input order."""
    if sorted_rows:  # staged rows are in final order already: keep them, no copy
        con.execute(f"alter table {RAW} rename to {TRACKS}")
        con.execute(f"alter table {TRACKS} rename column file_idx to _file_idx")
        con.execute(f"alter table {TRACKS} drop column _bad")
        return "rowid"
    cols = ", ".join(f"r.{c}" for c in COLUMNS)
    segment, join = "r.segment", ""
    if recordings:
        con.execute(
            "create or replace temp table _ingest_recordings"
            " (location VARCHAR, start BIGINT, segment VARCHAR)"
        )
        con.executemany(
            "insert into _ingest_recordings values (?, ?, ?)",
            [(loc, start, name) for (loc, start), name in recordings.items()],
        )
        segment = "coalesce(r.segment, m.segment)"
        join = (
            " left join _ingest_recordings as m on r.segment is null"
            " and r.location = m.location and r.global_time - 100 * r.frame_id = m.start"
        )
    con.execute(
        f"""
        create table {TRACKS} as
        select {segment} as segment, r.location, {cols}, r.rowid as _ord, r.file_idx as _file_idx
        from {RAW} as r{join}
        where {segment} is not null
        order by segment, vehicle_id, frame_id, _ord
        """
    )
    return "_ord"


def _drop_faults(
    con: duckdb.DuckDBPyConnection, ord_col: str, may_repeat: bool = True
) -> dict[str, tuple[int, int, int]]:
    """Apply the duplicate and conflict rules; per segment (duplicates, conflicting rows, keys)."""
    key = "segment, vehicle_id, frame_id"
    every = ", ".join(("segment", "location", *COLUMNS))
    if not may_repeat:
        return {}
    n_keys = con.execute(
        f"select count(*) from (select {key} from {TRACKS} group by all having count(*) > 1)"
    ).fetchone()[0]
    if n_keys == 0:  # the common case: no window over the whole table
        return {}
    con.execute(
        f"""
        create or replace temp table _ingest_drop as
        with repeated as (
            select {key} from {TRACKS} group by all having count(*) > 1
        ),
        candidates as (
            select t.*, t.{ord_col} as ord from {TRACKS} as t semi join repeated using ({key})
        ),
        copies_numbered as (
            select *, row_number() over (partition by {every} order by ord) as copy_no
            from candidates
        ),
        versions_numbered as (
            select *, row_number() over (partition by {key} order by ord) as version_no
            from copies_numbered
            where copy_no = 1
        ),
        dropped as (
            select ord, segment, vehicle_id, frame_id, 'duplicate' as fault
            from copies_numbered where copy_no > 1
            union all
            select ord, segment, vehicle_id, frame_id, 'conflict' as fault
            from versions_numbered where version_no > 1
        )
        select * from dropped
        """
    )
    counts = con.execute(
        """
        select segment,
            count(*) filter (where fault = 'duplicate'),
            count(*) filter (where fault = 'conflict'),
            count(distinct (vehicle_id, frame_id)) filter (where fault = 'conflict')
        from _ingest_drop group by segment
        """
    ).fetchall()
    con.execute(f"delete from {TRACKS} where {ord_col} in (select ord from _ingest_drop)")
    return {seg: (dup, conf, keys) for seg, dup, conf, keys in counts}


def _report(
    con: duckdb.DuckDBPyConnection,
    names: list[str],
    shapes: dict[str, str],
    read: dict[str, tuple[int, list[int]]],
    faults: dict[str, tuple[int, int, int]],
    findings: dict[str, dict],
    params: BuildParams,
) -> pl.DataFrame:
    stats = con.execute(
        f"""
        select segment, any_value(location), count(*), count(distinct vehicle_id),
            min(frame_id), max(frame_id), list_sort(list(distinct lane_id))
        from {TRACKS} group by segment order by segment
        """
    ).fetchall()
    rows = []
    for seg, loc, n, vehicles, first, last, lanes in stats:
        rows_read, file_ids = read[seg]
        dup, conf, keys = faults.get(seg, (0, 0, 0))
        rows.append(
            {
                "segment": seg,
                "location": loc,
                "source_shape": shapes[seg],
                "source_files": [names[i] for i in sorted(file_ids)],
                "rows_read": rows_read,
                "rows": n,
                "vehicles": vehicles,
                "first_frame": first,
                "last_frame": last,
                "lanes": lanes,
                "duplicate_rows_dropped": dup,
                "conflicting_rows": conf,
                "conflicting_keys": keys,
                **findings[seg],
                "reused_id_max_gap_frames": params.reused_id_max_gap_frames,
                "split_reused_ids": params.split_reused_ids,
            }
        )
    return pl.DataFrame(rows, schema=REPORT_SCHEMA)


def load_tracks(
    con: duckdb.DuckDBPyConnection,
    inputs: Sequence[str | Path],
    *,
    location: str | None = None,
    segment: str | None = None,
    progress: bool = True,
    twin: str = "txt",
    params: BuildParams = PAPER_PRESET,
) -> IngestResult:
    """Create tables `tracks`, `ingest_report` and `id_runs` in an open connection.

    ``twin`` picks which of a zip's twins (.txt or .csv) of a segment is read; ``params``
    gives the ingest's checks (spreadsheet row limit, reused ids) and whether to split ids.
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
        planned, skipped = _plan(expand(inputs, Path(scratch)), location, segment, twin)
        # Hashing runs beside DuckDB's read (hashlib lets go of the GIL).
        hashes: list[Future[str]] = [hasher.submit(_checked_sha256, p) for p in planned]
        try:
            with _progress_display(progress) as bar:
                fast = _in_final_order(planned)
                # Rows that may already be in final order are staged where tracks will live.
                create_staging(con, temporary=not fast)
                rows_in_file: dict[int, int] = {}
                for idx, item in enumerate(planned):
                    rows_in_file[idx] = _run_polled(
                        con,
                        bar,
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
                recordings = _name_combined(con, combined_ids, location) if combined_ids else {}
                shapes = _check_one_shape(planned, recordings)
                report = _run_polled(
                    con,
                    bar,
                    "segments, faults, order",
                    lambda: _finish(con, planned, recordings, shapes, fast, rows_in_file, params),
                )
        finally:
            for table in _TEMP_TABLES:
                con.execute(f"drop table if exists {table}")
        files = tuple(
            InputFile(p.cand.name, p.cand.path.stat().st_size, h.result(), p.shape.kind)
            for p, h in zip(planned, hashes, strict=True)
        )
    return IngestResult(files=files, report=report, skipped=tuple(skipped))


def _finish(
    con: duckdb.DuckDBPyConnection,
    planned: list[_Planned],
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
        in_order, repeats = _files_sorted(con) if fast else (False, True)
        ord_col = _build_tracks(con, recordings, in_order)
        read = {
            seg: (n, ids)
            for seg, n, ids in con.execute(
                f"select segment, count(*), list(distinct _file_idx) from {TRACKS} group by segment"
            ).fetchall()
        }
        faults = _drop_faults(con, ord_col, may_repeat=repeats or not in_order)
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
        report = _report(con, names, shapes, read, faults, findings, params)
        _store_report(con, report)
        con.execute("commit")
    except BaseException:
        con.execute("rollback")
        raise
    return report


_SQL_TYPES = {
    pl.Utf8: "VARCHAR",
    pl.Int64: "BIGINT",
    pl.Int32: "INTEGER",
    pl.List(pl.Utf8): "VARCHAR[]",
    pl.List(pl.Int32): "INTEGER[]",
    pl.Boolean: "BOOLEAN",
}


def _store_report(con: duckdb.DuckDBPyConnection, report: pl.DataFrame) -> None:
    cols = ", ".join(f"{name} {_SQL_TYPES[dtype]}" for name, dtype in REPORT_SCHEMA.items())
    con.execute(f"create table {REPORT} ({cols})")
    marks = ", ".join("?" for _ in REPORT_SCHEMA)
    con.executemany(f"insert into {REPORT} values ({marks})", report.rows())


def ingest(
    inputs: Sequence[str | Path],
    db: str | Path,
    *,
    location: str | None = None,
    segment: str | None = None,
    progress: bool = True,
    twin: str = "txt",
    params: BuildParams = PAPER_PRESET,
) -> IngestResult:
    """Write a DuckDB file with tracks + ingest_report, atomically (temp file, then os.replace).

    The file also holds ``ingest_files`` (name, size, sha256, shape of each file read) and
    ``id_runs`` (see ``load_tracks``).
    """
    db = Path(db)
    check_paths(db, inputs, "--db")
    if db.is_dir():
        raise NgsimError(f"--db {db} is a folder, expected a database file name")
    if not db.parent.exists():
        raise NgsimError(f"--db {db}: folder {db.parent} does not exist")
    # Temp databases (and their WAL, spill folder) of killed ingests into the same --db.
    remove_dead_leftovers(
        db.parent, re.compile(rf"\.{re.escape(db.name)}\.(?P<pid>\d+)\.tmp(\.wal|\.tmp)?")
    )
    tmp = db.with_name(f".{db.name}.{os.getpid()}.tmp")
    leftovers = (tmp, tmp.with_name(tmp.name + ".wal"))
    for path in leftovers:
        path.unlink(missing_ok=True)
    try:
        try:
            con = duckdb.connect(str(tmp))
        except duckdb.Error as exc:
            raise NgsimError(
                f"--db {db}: cannot write in folder {db.parent} ({first_line(exc)})"
            ) from None
        try:
            result = load_tracks(
                con,
                inputs,
                location=location,
                segment=segment,
                progress=progress,
                twin=twin,
                params=params,
            )
            # The files read, so that a build from this database can name them in its manifest.
            con.execute(
                f"create table {FILES} (name VARCHAR, size BIGINT, sha256 VARCHAR, shape VARCHAR)"
            )
            con.executemany(
                f"insert into {FILES} values (?, ?, ?, ?)",
                [(f.name, f.size, f.sha256, f.shape) for f in result.files],
            )
            con.execute("checkpoint")
        finally:
            con.close()
        # A WAL left by the old database must not be replayed into the new one.
        Path(f"{db}.wal").unlink(missing_ok=True)
        os.replace(tmp, db)
    finally:
        for path in leftovers:
            path.unlink(missing_ok=True)
    return result
