"""`ngsim explain`: why one vehicle was, or was not, a target (or kept, for CS-LSTM)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from cli._blocks import print_blocks
from cli._console import user_errors

app = typer.Typer()


@app.command("explain")
def main(
    build_dir: Annotated[Path, typer.Argument(help="A folder written by `ngsim build`.")],
    vehicle: Annotated[int, typer.Option(help="Vehicle id.")],
    segment: Annotated[
        str | None, typer.Option(help="Segment, when the id exists in several.")
    ] = None,
) -> None:
    """Every criterion measured against its threshold, and what became of the candidates."""
    with user_errors():
        from ngsim_pipeline.explain import explain

        explanation = explain(build_dir, vehicle, segment)
    print_blocks(explanation.blocks())
