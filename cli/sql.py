"""`ngsim sql`: query a build's relations.

The result is written as DuckDB makes it, batch by batch (csv and json rows as they come; a
table keeps only the rows it shows), so memory stays bounded whatever the result's size.
`--timeout` and Ctrl-C interrupt the DuckDB connection itself.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import signal
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console
from rich.table import Table
from typer.core import TyperCommand

from cli._console import console, err_console, user_errors

if TYPE_CHECKING:
    from ngsim_pipeline.inspect import Build, Streamed

app = typer.Typer()
_UNCUT_WIDTH = 100_000  # wide enough that no cell is cut; a table is only as wide as its cells
TABLE_ROWS = 50  # rows a table shows unless --max-rows says
_COUNT_UP_TO = 1_000_000  # rows a table counts past those it shows, to say how many there are
FORMATS = ("table", "csv", "json")
_OPTION = re.compile(r"--[A-Za-z][\w-]*(=.*)?", re.DOTALL)
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports a command stopped by Ctrl-C


class _SqlCommand(TyperCommand):
    """Reads an argument that begins with an SQL comment (`-- ...`) as the query, not an option."""

    def parse_args(self, ctx: typer.Context, args: list[str]) -> list[str]:
        """Click's parse, after a leading blank (nothing to SQL) shields a comment's `--`."""
        return super().parse_args(ctx, [f" {a}" if _is_sql_comment(a) else a for a in args])


def _is_sql_comment(arg: str) -> bool:
    return arg.startswith("--") and arg != "--" and _OPTION.fullmatch(arg) is None


@app.command("sql", cls=_SqlCommand)
def main(
    build_dir: Annotated[Path, typer.Argument(help="A folder written by `ngsim build`.")],
    query: Annotated[
        str | None,
        typer.Argument(help="SQL over the build's relations (read-only); - reads it from stdin."),
    ] = None,
    file: Annotated[
        Path | None, typer.Option("--file", help="Read the query from this file.")
    ] = None,
    format_: Annotated[str, typer.Option("--format", help="table, csv or json.")] = "table",
    max_rows: Annotated[
        int | None,
        typer.Option(help=f"At most this many rows, in every format (a table shows {TABLE_ROWS})."),
    ] = None,
    timeout: Annotated[
        float | None, typer.Option(help="Stop the query after this many seconds.")
    ] = None,
) -> None:
    """Run SQL on a build, e.g. `ngsim sql build "select * from int_funnel"`."""
    with user_errors():
        from ngsim_pipeline.errors import NgsimError
        from ngsim_pipeline.inspect import open_build

        text = _query_text(query, file)
        if format_ not in FORMATS:
            raise NgsimError(f"--format expects table, csv or json, got {format_!r}")
        if max_rows is not None and max_rows < 0:
            raise NgsimError(f"--max-rows expects a count >= 0, got {max_rows}")
        if timeout is not None and not (math.isfinite(timeout) and timeout > 0):
            raise NgsimError(f"--timeout expects a number of seconds > 0, got {timeout:g}")
        with open_build(build_dir) as built, _Stop(built, timeout) as stop:
            try:
                result = built.stream(text)
                _write(result, format_, max_rows)
            except BrokenPipeError:
                # The reader stopped reading (`| head`): stop too, quietly, with the exit
                # code that Python and rich give a closed pipe.
                _quiet_stdout()
                raise typer.Exit(code=1) from None
            except (NgsimError, KeyboardInterrupt):
                if stop.interrupted:
                    err_console.print("[bold red]error:[/] interrupted", highlight=False)
                    raise typer.Exit(code=EXIT_INTERRUPTED) from None
                if stop.timed_out:
                    raise NgsimError(
                        f"the query ran past --timeout {timeout:g} s and was stopped"
                    ) from None
                raise


def _query_text(query: str | None, file: Path | None) -> str:
    """The query: the argument, the file's text, or stdin's (for `-`)."""
    from ngsim_pipeline.errors import NgsimError

    if query is not None and file is not None:
        raise NgsimError("give the query as an argument or with --file, not both")
    if file is not None:
        try:
            return file.read_text(encoding="utf-8")
        except OSError as exc:
            raise NgsimError(f"--file {file}: cannot be read ({exc.strerror or exc})") from None
        except UnicodeDecodeError as exc:
            raise NgsimError(f"--file {file}: not UTF-8 text ({exc.reason})") from None
    if query is None:
        raise NgsimError("no query: give one as an argument, with --file PATH, or - for stdin")
    if query == "-":
        return sys.stdin.read()
    return query


class _Stop:
    """Interrupts the build's connection on --timeout or Ctrl-C, and says which it was."""

    def __init__(self, built: Build, timeout: float | None) -> None:
        self.built = built
        self.timeout = timeout
        self.timed_out = False
        self.interrupted = False
        self._timer: threading.Timer | None = None
        self._previous = None

    def _on_timeout(self) -> None:
        self.timed_out = True
        self.built.interrupt()

    def _on_sigint(self, signum: int, frame: object) -> None:
        self.interrupted = True
        self.built.interrupt()
        raise KeyboardInterrupt  # stops a write blocked on a full pipe, too

    def __enter__(self) -> _Stop:
        if self.timeout is not None:
            self._timer = threading.Timer(self.timeout, self._on_timeout)
            self._timer.daemon = True
            self._timer.start()
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._on_sigint)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._timer is not None:
            self._timer.cancel()
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)


def _quiet_stdout() -> None:
    """Point stdout at the null device, so that the exit's flush meets no closed pipe."""
    with contextlib.suppress(OSError, ValueError):
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def _rows(result: Streamed, limit: int | None) -> Iterator:
    """The result's batches as polars frames, cut at ``limit`` rows."""
    import polars as pl

    left = limit
    for batch in result.batches:
        if left is not None:
            if left <= 0:
                return
            batch = batch.slice(0, left)
            left -= batch.num_rows
        yield pl.from_arrow(batch)


def _write(result: Streamed, format_: str, max_rows: int | None) -> None:
    if format_ == "csv":
        _write_csv(result, max_rows)
    elif format_ == "json":
        _write_json(result, max_rows)
    else:
        _write_table(result, TABLE_ROWS if max_rows is None else max_rows)


def _write_csv(result: Streamed, max_rows: int | None) -> None:
    import polars as pl

    header = True
    for frame in _rows(result, max_rows):
        typer.echo(frame.write_csv(include_header=header), nl=False)
        header = False
    if header and result.columns:  # no rows: the header alone, as for an empty frame
        typer.echo(pl.DataFrame(schema=result.columns).write_csv(), nl=False)


def _write_json(result: Streamed, max_rows: int | None) -> None:
    """A JSON list of row objects, as ``json.dumps(rows, indent=2)`` gives, row by row."""
    first = True
    for frame in _rows(result, max_rows):
        for row in frame.to_dicts():
            item = json.dumps(row, default=str, indent=2).replace("\n", "\n  ")
            typer.echo(("[\n  " if first else ",\n  ") + item, nl=False)
            first = False
    typer.echo("[]" if first else "\n]")


def _write_table(result: Streamed, shown: int) -> None:
    import polars as pl

    table = Table(*result.columns)
    kept = total = 0
    counted_all = True
    for batch in result.batches:
        if kept < shown:
            for row in pl.from_arrow(batch.slice(0, shown - kept)).iter_rows():
                table.add_row(*("NULL" if v is None else str(v) for v in row))
                kept += 1
        elif total >= _COUNT_UP_TO:  # counting further would cost time (never memory)
            counted_all = False
            break
        total += batch.num_rows
    # A terminal gets a table that fits it; a pipe or file gets every cell whole.
    out = console if console.is_terminal else Console(width=_UNCUT_WIDTH, highlight=False)
    out.print(table)
    if not counted_all:
        out.print(f"(first {kept} rows shown; the result has more than {total:,} rows)")
    elif total > kept:
        out.print(f"({total:,} rows, {kept} shown)")
