"""`ngsim evaluate`: one table of trained runs beside the constant-velocity baseline."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from cli._console import console, user_errors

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
    predictions: Annotated[
        Path | None,
        typer.Option(
            help="Write the one run's prediction of every scored sample to this Parquet file "
            "(docs/predictions.md)."
        ),
    ] = None,
) -> None:
    """RMSE, ADE and FDE in metres at 1-5 s (and both NLLs for a model that predicts a
    distribution) for each run (best epoch), side by side, with the baseline.

    Runs trained on different builds are refused: one table compares one split of one build.
    """
    with user_errors():
        from model.evaluate import evaluate_with_data

        if predictions is not None and len(runs) != 1:
            from model.errors import ModelError

            raise ModelError(f"--predictions writes one run's predictions; {len(runs)} given")
        result, loaded, task = evaluate_with_data(
            runs, data, split, device=device, keep_mixture=predictions is not None
        )
        written = None
        if predictions is not None:
            from model.predictions import write_predictions

            written = write_predictions(result, task, loaded, predictions)
    if as_json:
        typer.echo(json.dumps(result.as_dict(), indent=2, sort_keys=True))
    else:
        console.print(result.to_rich())
    if written is not None and not as_json:
        console.print(f"{written[1]:,} predictions written to {written[0]}", highlight=False)
