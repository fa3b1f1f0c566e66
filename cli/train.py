"""`ngsim train`: train R, G or GR on a build's shards."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from cli._console import console, user_errors

app = typer.Typer()


@app.command("train")
def main(
    data: Annotated[Path, typer.Argument(help="A build folder written by `ngsim build`.")],
    out: Annotated[Path, typer.Option("--out", help="Run folder; resumed when it has last.pt.")],
    model: Annotated[
        str,
        typer.Option(
            help="gr (two channels), g (interaction) or r (dynamics); on a cslstm build also "
            "cslstm-m, cslstm or vlstm (the CS-LSTM paper's)."
        ),
    ] = "gr",
    epochs: Annotated[
        int | None, typer.Option(help="Total epochs (default: the recipe's, else the paper's 50).")
    ] = None,
    batch_size: Annotated[
        int | None, typer.Option(help="Samples per step (default: the recipe's, else 32).")
    ] = None,
    device: Annotated[str, typer.Option(help="cpu or cuda.")] = "cpu",
    seed: Annotated[int, typer.Option(help="Seeds weights and shuffling.")] = 0,
    lr: Annotated[
        float | None, typer.Option(help="Adam's (peak) learning rate (default: the recipe's).")
    ] = None,
    recipe: Annotated[
        str | None,
        typer.Option(
            help="default (standardised, offset from constant velocity, one-cycle lr: "
            "measured best), paper (Adam 1e-3 on raw feet, docs/selection.md §6) or released "
            "(the CS-LSTM release: 5 of 8 epochs MSE then NLL, batch 128; CS-LSTM's default)."
        ),
    ] = None,
    threads: Annotated[int, typer.Option(help="CPU threads for torch (0: all).")] = 1,
    task: Annotated[
        str | None,
        typer.Option(help="stp, mtp or cslstm; checked against the build (default: its own)."),
    ] = None,
) -> None:
    """Train on the build's train split, validating on its val split, into RUN.

    The build's manifest says its task: an MTP build (`ngsim build --task mtp`) trains the
    GR network that predicts every target of a sample at once (the paper's Table II).
    On several processes: `torchrun --standalone --nproc-per-node=N --no-python ngsim train
    ...` (gloo on the CPU, nccl on GPUs); the same global --batch-size and order as one.
    """
    with user_errors():
        from model.train import train

        train(
            data,
            out,
            model=model.lower(),
            epochs=epochs,
            batch_size=batch_size,
            device=device,
            seed=seed,
            lr=lr,
            recipe=None if recipe is None else recipe.lower(),
            threads=threads,
            console=console,
            task=task,
        )
