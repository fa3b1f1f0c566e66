"""`ngsim demo`: the main job end to end on a built-in default (a synthetic recording)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from cli._console import console, user_errors

app = typer.Typer()


@app.command("demo")
def main(
    out: Annotated[
        Path, typer.Option("--out", help="Folder for everything the demo makes.")
    ] = Path("demo"),
    minutes: Annotated[float, typer.Option(help="Length of the synthetic recording.")] = 5.0,
    epochs: Annotated[int, typer.Option(help="Training epochs (the paper trains 50).")] = 8,
    seed: Annotated[int, typer.Option(help="Seed of the recording and of the training.")] = 0,
) -> None:
    """Synthesise a US-101 recording, build the paper's dataset, train GR, evaluate, plot.

    GR trains with the default recipe (`ngsim train --recipe default`), which passes
    constant velocity within a few epochs.
    """
    with user_errors():
        from model.evaluate import evaluate
        from model.plots import plot
        from model.train import train
        from ngsim_pipeline.build import build
        from ngsim_pipeline.params import PAPER_PRESET
        from ngsim_pipeline.synth import synthesize

        console.rule("1/5 ngsim synth: a synthetic US-101 recording in NGSIM's text format")
        raw = out / "raw"
        raw.mkdir(parents=True, exist_ok=True)
        recording = synthesize(raw, minutes=minutes, seed=seed, fmt="txt")
        console.print(f"{recording.rows:,} rows, {recording.vehicles:,} vehicles: {recording.path}")

        console.rule("2/5 ngsim build: targets, samples, shards (docs/selection.md §2-§5)")
        # validation: the paper's share of the samples, since a short recording has few
        params = PAPER_PRESET.replace(val_size=PAPER_PRESET.fallback_val_fraction)
        built = build([recording.path], out / "build", params=params, force=True)
        for segment, funnel in built.manifest["funnel"].items():
            console.print(
                f"{segment}: {funnel['T5']:,} of {funnel['vehicles']:,} vehicles are targets"
            )
        split = ", ".join(
            f"{k} {v:,}" for k, v in built.manifest["counts"]["samples_by_split"].items()
        )
        console.print(f"{built.manifest['counts']['samples']:,} samples ({split}): {built.out_dir}")

        console.rule(f"3/5 ngsim train: GR for {epochs} epochs, the default recipe")
        run_dir = out / "runs" / "gr"
        train(
            built.out_dir,
            run_dir,
            model="gr",
            epochs=epochs,
            seed=seed,
            console=console,
            recipe="default",
        )

        console.rule("4/5 ngsim evaluate: Table I (RMSE in metres)")
        evaluation = evaluate([run_dir], built.out_dir)
        console.print(evaluation.to_rich())
        behind = evaluation.horizons_not_below("GR")
        if not behind:
            console.print(
                f"GR is below constant velocity at every horizon after {epochs} epochs "
                "(the default recipe; `--recipe paper`, the paper's Adam at 1e-3 on raw feet, "
                "needs far more: docs/models.md, Training recipes)."
            )
        else:
            console.print(
                f"[yellow]note:[/] after {epochs} epochs on a {minutes:g}-minute recording GR "
                f"is not yet below constant velocity at {', '.join(f'{h} s' for h in behind)}:"
                " too few samples or epochs; raise --minutes or --epochs (docs/models.md, Table I)."
            )

        console.rule("5/5 ngsim plot: Fig. 2 boxes, Fig. 3 scenes, training curves")
        for path in plot([run_dir], out / "plots"):
            console.print(f"wrote {path}")
    console.rule("done")
    console.print(
        f"recording {raw}, build {out / 'build'} (query it: ngsim sql {out / 'build'}"
        f' "select * from int_funnel"), run {run_dir}, plots {out / "plots"}'
    )
