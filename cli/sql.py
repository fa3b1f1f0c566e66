"""`ngsim sql`: query a build's relations."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from cli._console import console, user_errors

app = typer.Typer()
_UNCUT_WIDTH = 100_000  # wide enough that no cell is cut; a table is only as wide as its cells


@app.command("sql")
def main(
    build_dir: Annotated[Path, typer.Argument(help="A folder written by `ngsim build`.")],
    query: Annotated[str, typer.Argument(help="SQL over the build's relations (read-only).")],
    format_: Annotated[str, typer.Option("--format", help="table, csv or json.")] = "table",
    max_rows: Annotated[int, typer.Option(help="Rows shown as a table.")] = 50,
) -> None:
    """Run SQL on a build, e.g. `ngsim sql build "select * from int_funnel"`."""
    with user_errors():
        from ngsim_pipeline.errors import NgsimError
        from ngsim_pipeline.inspect import open_build

        if format_ not in ("table", "csv", "json"):
            raise NgsimError(f"--format expects table, csv or json, got {format_!r}")
        with open_build(build_dir) as built:
            frame = built.sql(query)
    if format_ == "csv":
        typer.echo(frame.write_csv(), nl=False)
    elif format_ == "json":
        typer.echo(json.dumps(frame.to_dicts(), default=str, indent=2))
    else:
        table = Table(*frame.columns)
        for row in frame.head(max_rows).iter_rows():
            table.add_row(*("NULL" if v is None else str(v) for v in row))
        # A terminal gets a table that fits it; a pipe or file gets every cell whole.
        out = console if console.is_terminal else Console(width=_UNCUT_WIDTH, highlight=False)
        out.print(table)
        if frame.height > max_rows:
            out.print(f"({frame.height:,} rows, {max_rows} shown)")
