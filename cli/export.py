"""`ngsim export`: a build in another tool's file format (CS-LSTM's `.mat` files)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from cli._console import console, user_errors

app = typer.Typer()


@app.command("export")
def main(
    build_dir: Annotated[Path, typer.Argument(help="A folder written by `ngsim build`.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder to write the files into.")],
    fmt: Annotated[
        str,
        typer.Option(
            "--format", help="cslstm-mat: TrainSet/ValSet/TestSet.mat of CS-LSTM's script."
        ),
    ] = "cslstm-mat",
    force: Annotated[bool, typer.Option(help="Replace what --out holds.")] = False,
) -> None:
    """Write a `--preset cslstm` build as CS-LSTM's three `.mat` files (atomically)."""
    with user_errors():
        from ngsim_pipeline.export import export

        def done(split: str, rows: int) -> None:
            console.print(f"{split}: {rows:,} rows")

        paths = export(build_dir, out, fmt, force=force, on_split=done)
    console.print(f"wrote {', '.join(p.name for p in paths)} to {out}")
