"""`ngsim evaluate`: the paper's Table I for trained runs and the constant-velocity baseline."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from cli._console import console, err_console, user_errors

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
    other_build: Annotated[
        bool,
        typer.Option(
            "--other-build", help="Evaluate on a build other than the one the runs recorded."
        ),
    ] = False,
    predictions: Annotated[
        Path | None,
        typer.Option(
            help="Write the one run's prediction of every scored sample to this Parquet file "
            "(docs/output.md, the predictions file)."
        ),
    ] = None,
) -> None:
    """RMSE, ADE and FDE in metres at 1-5 s (and both NLLs for a model that predicts a
    distribution) for each run (best epoch), side by side, with the baseline.

    Runs trained on different builds are refused: one table compares one split of one build.
    """
    with user_errors():
        from model.evaluate import evaluate

        result = evaluate(
            runs,
            data,
            split,
            device=device,
            other_build=other_build,
            note=print_note,
            predictions=predictions,
        )
    if as_json:
        typer.echo(json.dumps(result.as_dict(), indent=2, sort_keys=True))
    else:
        console.print(result.to_rich())


def print_note(text: str) -> None:
    """A note on the build, on stderr (so ``--json`` stays one JSON document)."""
    err_console.print(f"note: {text}", highlight=False, soft_wrap=True)
