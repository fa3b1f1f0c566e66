"""`ngsim plot`: box plots, scenes and training curves as PNG files."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from cli._console import console, user_errors
from cli.evaluate import print_note

app = typer.Typer()


@app.command("plot")
def main(
    runs: Annotated[list[Path], typer.Argument(help="Run folders written by `ngsim train`.")],
    out: Annotated[Path, typer.Option("--out", help="Folder for the PNG files.")] = Path("plots"),
    kind: Annotated[
        list[str] | None, typer.Option(help="boxes, scenes or curves; repeat for several.")
    ] = None,
    data: Annotated[
        Path | None, typer.Option(help="Build to draw from (default: the runs' own).")
    ] = None,
    split: Annotated[str | None, typer.Option(help="Split to draw from.")] = None,
    scenes: Annotated[int, typer.Option(help="Panels in scenes.png.")] = 4,
    device: Annotated[str, typer.Option(help="cpu or cuda.")] = "cpu",
    other_build: Annotated[
        bool,
        typer.Option("--other-build", help="Draw from a build other than the runs recorded."),
    ] = False,
) -> None:
    """Fig. 2 (boxes.png), Fig. 3 (scenes.png) and the training curves (curves.png)."""
    with user_errors():
        from model.plots import KINDS, plot

        written = plot(
            runs,
            out,
            data,
            kind or list(KINDS),
            split,
            scenes,
            device=device,
            other_build=other_build,
            note=print_note,
        )
    for path in written:
        console.print(f"wrote {path}", highlight=False)
