"""One DuckDB reader per shape, all filling one staging table, and their error messages.

Rows land in ``_ingest_rows`` in input order (DuckDB keeps insertion order), so its
``rowid`` is the input-order key that the conflict rule needs. DuckDB's reader parses every
canonical column as DOUBLE, because its integer cast rounds ``1.5`` to ``2``; the same pass
checks each row (column ``_bad``) and casts the integer columns. Only for a bad row does
Python read the file, to report that one line. (A little over 300 lines: each reader's
refusals sit beside the reader whose columns they name.)
"""

from __future__ import annotations

import csv
import gzip
import zlib
from pathlib import Path

import duckdb

from ngsim_pipeline.columns import COLUMNS, INTEGER_COLUMNS
from ngsim_pipeline.errors import InputError
from ngsim_pipeline.sources.detect import NON_NEGATIVE, TEXT_FIELDS, Shape
from ngsim_pipeline.sources.lines import line_at_byte, physical_line, raise_mixed_endings
from ngsim_pipeline.sources.segments import LOCATIONS

RAW = "_ingest_rows"
_INT32_MAX = 2**31 - 1
_LIMITS = {"INTEGER": _INT32_MAX, "BIGINT": 2**53}  # 2**53: exact in the staged DOUBLE
# Rejected lines DuckDB keeps per file: only the first is reported.
_REJECTS_LIMIT = 20


def create_staging(con: duckdb.DuckDBPyConnection, *, temporary: bool) -> None:
    """Create the empty staging table: the tracks columns, plus ``_bad`` and ``file_idx``.

    ``_bad`` is the index of the first check (see ``_checks``) that a row fails, else NULL.
    """
    cols = ", ".join(f"{c} {INTEGER_COLUMNS.get(c, 'DOUBLE')}" for c in COLUMNS)
    kind = "temp table" if temporary else "table"
    con.execute(
        f"create or replace {kind} {RAW} ("
        f"segment VARCHAR, location VARCHAR, {cols}, _bad SMALLINT, file_idx INTEGER)"
    )


def _typed(raw: dict[str, str]) -> str:
    """The tracks columns from the staged DOUBLEs (checked by ``_bad``, so try_cast is safe)."""
    return ", ".join(
        f"try_cast({raw[c]} as {INTEGER_COLUMNS[c]})" if c in INTEGER_COLUMNS else raw[c]
        for c in COLUMNS
    )


def _bad(shape: Shape, raw: dict[str, str], location: str) -> str:
    whens = " ".join(
        f"when {cond.format(raw=raw, location=location)} then {i}"
        for i, (_, _, cond) in enumerate(_checks(shape))
    )
    return f"case {whens} else null end"


def _insert_txt(con: duckdb.DuckDBPyConnection, path: Path, shape: Shape, params: dict) -> None:
    line = "replace(line, chr(9), ' ')" if shape.has_tabs else "line"
    values = ", ".join(f"try_cast(f[{i + 1}] as DOUBLE) as v{i}" for i in range(len(COLUMNS)))
    raw = {c: f"v{i}" for i, c in enumerate(COLUMNS)}
    # One VARCHAR column per line, split on runs of spaces: the text is space-padded.
    con.execute(
        f"""
        insert into {RAW}
        select $segment, $location, {_typed(raw)}, {_bad(shape, raw, "$location")}, $file_idx
        from (
            select len(f) as n_fields, {values}
            from (
                select list_filter(string_split({line}, ' '), lambda x: x <> '') as f
                from read_csv(
                    $path, header = false, columns = {{'line': 'VARCHAR'}}, delim = chr(1),
                    quote = '', escape = '', auto_detect = false, compression = $compression
                )
            )
            where len(f) > 0
        )
        """,
        {**params, "path": str(path), "compression": shape.compression},
    )


def _insert_csv(con: duckdb.DuckDBPyConnection, path: Path, shape: Shape, params: dict) -> None:
    where = {canon: i for i, canon in enumerate(shape.mapping) if canon is not None}
    types = {
        f"c{i}": ("DOUBLE" if canon in COLUMNS else "VARCHAR")
        for i, canon in enumerate(shape.mapping)
    }
    raw = {c: f"c{where[c]}" for c in COLUMNS}
    loc = f"lower(trim(c{where['location']}))" if shape.kind == "combined" else "$location"
    if shape.kind == "combined":
        params["locations"] = list(LOCATIONS)
    con.execute(
        f"""
        insert into {RAW}
        select $segment, {loc}, {_typed(raw)}, {_bad(shape, raw, loc)}, $file_idx
        from read_csv(
            $path, header = true, columns = $types, delim = ',', quote = '"', escape = '"',
            thousands = ',', auto_detect = false, compression = $compression,
            store_rejects = true, rejects_limit = {_REJECTS_LIMIT}
        )
        """,
        {**params, "path": str(path), "types": types, "compression": shape.compression},
    )


def insert(
    con: duckdb.DuckDBPyConnection,
    path: Path,
    name: str,
    shape: Shape,
    file_idx: int,
    segment: str | None,
    location: str | None,
) -> int:
    """Append one file's rows to the staging table; the number of rows it added."""
    before = con.execute(f"select count(*) from {RAW}").fetchone()[0]
    params: dict = {"file_idx": file_idx, "segment": segment}
    if shape.kind != "combined":
        params["location"] = location
    try:
        if shape.kind == "txt":
            _insert_txt(con, path, shape, params)
        else:
            _insert_csv(con, path, shape, params)
    except duckdb.Error as exc:
        raise_mixed_endings(path, name, shape)  # DuckDB's parser names no line for it
        message = _first_line(str(exc)).replace(f": {path}", "").replace(str(path), name)
        raise InputError(name, f"could not be read: {message}") from None
    try:
        if shape.kind != "txt":
            _raise_rejected(con, path, name, shape)
        added = con.execute(f"select count(*) from {RAW}").fetchone()[0] - before
        if added == 0:
            raise InputError(
                name, "no data rows" + (" after the header" if shape.kind != "txt" else "")
            )
        _raise_bad(con, path, name, shape, before)
        _raise_shared_times(con, path, name, shape, before)
    except InputError:
        # DuckDB's gzip reader does not check the data: a damaged stream reads as bad rows.
        if shape.compression == "gzip" and (damage := gzip_damage(path)) is not None:
            raise InputError(name, f"damaged gzip data ({damage})") from None
        raise
    return added


def gzip_damage(path: Path) -> str | None:
    """What is wrong with a gzip file's stream (bad data, checksum, early end), or None."""
    try:
        with gzip.open(path, "rb") as fh:
            while fh.read(1 << 22):
                pass
    except (OSError, EOFError, zlib.error) as exc:
        return str(exc)
    return None


def _first_line(message: str) -> str:
    return message.strip().splitlines()[0] if message.strip() else message


def _display_column(shape: Shape, canon: str) -> str:
    if shape.kind == "txt":
        return f"{COLUMNS.index(canon) + 1} ({canon})"
    return shape.header[shape.mapping.index(canon)]


def _raise_rejected(con: duckdb.DuckDBPyConnection, path: Path, name: str, shape: Shape) -> None:
    row = con.execute(
        """
        select line_byte_position, column_idx, error_type, csv_line, error_message
        from reject_errors
        where scan_id = (select max(scan_id) from reject_scans)
        order by line
        limit 1
        """
    ).fetchone()
    if row is None:
        return
    line_start, column_idx, error_type, csv_line, message = row
    # DuckDB counts records, not lines (a quoted field may hold a line break): count them here.
    line = line_at_byte(path, shape, int(line_start))
    fields = next(csv.reader([(csv_line or "").strip("\r\n")]), [])
    header_col = (
        shape.header[column_idx - 1] if column_idx and column_idx <= len(shape.header) else None
    )
    if error_type == "CAST" and header_col is not None:
        value = fields[column_idx - 1] if column_idx - 1 < len(fields) else ""
        problem = f"expected a number, got {value!r}"
        raise InputError(name, problem, line=int(line), column=header_col)
    if error_type in ("MISSING COLUMNS", "TOO MANY COLUMNS"):
        hint = " (a truncated line?)" if error_type == "MISSING COLUMNS" else ""
        raise InputError(
            name,
            f"expected {len(shape.header)} comma-separated fields, found {len(fields)}{hint}",
            line=int(line),
        )
    raise InputError(name, f"{error_type.lower()}: {_first_line(message or '')}", line=int(line))


def _field_text(shape: Shape, text: str, canon: str) -> str:
    """The text of column ``canon`` in one line (or CSV record) of the file."""
    if shape.kind == "txt":
        fields, at = text.split(), COLUMNS.index(canon)
    else:
        fields, at = next(csv.reader([text]), []), shape.mapping.index(canon)
    return fields[at] if at < len(fields) else ""


def _checks(shape: Shape) -> list[tuple[str, str, str]]:
    """(column, problem kind, condition on the staged DOUBLEs that flags a bad row), in order."""
    out: list[tuple[str, str, str]] = []
    if shape.kind == "txt":
        out.append(("", "fields", f"n_fields <> {TEXT_FIELDS}"))
    for col in COLUMNS:
        ref = "{raw[" + col + "]}"
        out.append((col, "missing", f"{ref} is null"))
        if col in INTEGER_COLUMNS:
            out.append((col, "integer", f"{ref} <> trunc({ref})"))
            out.append((col, "range", f"abs({ref}) > {_LIMITS[INTEGER_COLUMNS[col]]}"))
            if col in NON_NEGATIVE:
                out.append((col, "negative", f"{ref} < 0"))
            if col == "vehicle_id":  # 0 means "no vehicle" in preceding, following, slots
                out.append((col, "zero", f"{ref} = 0"))
        else:
            out.append((col, "finite", f"not isfinite({ref})"))
    if shape.kind == "combined":
        out.append(
            (
                "location",
                "location",
                "{location} is null or not list_contains($locations, {location})",
            )
        )
    return out


def _raise_bad(
    con: duckdb.DuckDBPyConnection, path: Path, name: str, shape: Shape, lo: int
) -> None:
    first = con.execute(
        f"select rowid, _bad from {RAW} where rowid >= $lo and _bad is not null"
        " order by rowid limit 1",
        {"lo": lo},
    ).fetchone()
    if first is None:
        return
    rowid, which = first
    checks = _checks(shape)
    col, kind, _ = checks[which]
    line_no, text, is_last = physical_line(path, shape, rowid - lo)
    if kind == "fields":
        n = len(text.split())
        hint = " (the file ends mid-line: truncated?)" if is_last and n < TEXT_FIELDS else ""
        raise InputError(
            name,
            f"expected {TEXT_FIELDS} whitespace-separated fields, found {n}{hint}",
            line=line_no,
        )
    value = _field_text(shape, text, col) if col else ""
    column = _display_column(shape, col)
    problems = {
        "missing": f"expected a number, got {value!r}"
        if value.strip()
        else "empty value, expected a number",
        "integer": f"expected an integer, got {value!r}",
        "range": f"expected an integer within ±{_LIMITS[INTEGER_COLUMNS[col]]}, got {value!r}"
        if col in INTEGER_COLUMNS
        else "",
        "negative": f"expected a non-negative id, got {value!r}",
        "zero": f"expected a vehicle id >= 1, got {value!r} (0 means no vehicle)",
        "finite": f"expected a finite number, got {value!r}",
        "location": f"expected one of {', '.join(LOCATIONS)}, got {value!r}",
    }
    raise InputError(name, problems[kind], line=line_no, column=column)


def _raise_shared_times(
    con: duckdb.DuckDBPyConnection, path: Path, name: str, shape: Shape, lo: int
) -> None:
    """Refuse a file whose frames share Global_Time values: printed with too few digits.

    A recording's time is its start plus 100 ms per frame: its frames and times pair off one
    to one, and ``global_time - 100 * frame_id`` takes one value per recording. A Global_Time
    printed like ``1.118847E+12`` gives a stretch of frames one time, and so nearly every
    frame its own "start". (Two recordings of a combined CSV may overlap in time: fewer
    times than frames alone is no fault.)
    """
    ((frames, times, starts),) = con.execute(
        f"select count(distinct frame_id), count(distinct global_time),"
        f" count(distinct global_time - 100 * frame_id) from {RAW} where rowid >= $lo",
        {"lo": lo},
    ).fetchall()
    if times >= frames or 2 * starts <= frames:
        return
    ((rowid, time, first_frame, frame),) = con.execute(
        f"""
        with firsts as (
            select global_time, frame_id, min(rowid) as first_row from {RAW}
            where rowid >= $lo group by all
        ),
        ranked as (
            select *,
                first(frame_id) over (partition by global_time order by first_row) as earlier,
                row_number() over (partition by global_time order by first_row) as nth
            from firsts
        )
        select first_row, global_time, earlier, frame_id from ranked
        where nth = 2 order by first_row limit 1
        """,
        {"lo": lo},
    ).fetchall()
    line_no, text, _ = physical_line(path, shape, rowid - lo)
    column = _display_column(shape, "global_time")
    value = _field_text(shape, text, "global_time")
    raise InputError(
        name,
        f"frames {first_frame} and {frame} share the time {time} ({value!r}): Global_Time was"
        f" printed with too few digits ({times:,} distinct times for {frames:,} frames);"
        " expected whole milliseconds, 100 apart per frame",
        line=line_no,
        column=column,
    )
