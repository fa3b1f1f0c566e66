"""`ngsim evaluate`: the paper's Table I for trained runs and the constant-velocity baseline."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from cli._console import console, err_console, run

app = typer.Typer()


@app.command("evaluate")
def main(
    runs: Annotated[list[Path], typer.Argument(help="Run folders written by `ngsim train`.")],
    data: Annotated[
        Path | None, typer.Option(help="Build to evaluate on (default: the runs' own).")
    ] = None,
    split: Annotated[
        str | None, typer.Option(help="train, val or test (default: test if any, else val).")
    ] = None,
    device: Annotated[str, typer.Option(help="cpu or cuda.")] = "cpu",
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of a table.")] = False,
) -> None:
    """RMSE in metres at 1-5 s for each run (best epoch), side by side, with the baseline."""
    from model.errors import ModelError
    from model.evaluate import evaluate

    try:
        result = run(evaluate, runs, data, split, device=device)
    except ModelError as exc:
        err_console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
        raise typer.Exit(code=1) from None
    if as_json:
        typer.echo(json.dumps(result.as_dict(), indent=2, sort_keys=True))
    else:
        console.print(result.to_rich())
