"""`ngsim explain`: why one vehicle was, or was not, a target."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from cli._console import console, user_errors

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
        from ngsim_pipeline.explain import explain_vehicle

        ex = explain_vehicle(build_dir, vehicle, segment)
    verdict = "a target" if ex.is_target else f"not a target (first failed: {ex.first_failed})"
    console.print(f"[bold]vehicle {ex.vehicle_id}[/] in {ex.segment}: {verdict}")
    colour = {"pass": "green", "fail": "red", "n/a": "dim"}
    for check in ex.criteria:
        console.print(f"  [{colour[check.verdict]}]{check.line()}[/]", highlight=False)
    if len(ex.id_runs) > 1:
        console.print(
            f"  [yellow]id {ex.id_runs[0].track_id} has {len(ex.id_runs)} runs in {ex.segment}"
            " (one id for several vehicles?):[/]"
        )
        for run in ex.id_runs:
            console.print(f"    {run.line()}", highlight=False)
    elif ex.id_runs:
        console.print(f"  rows: one run, {ex.id_runs[0].span()}", highlight=False)
    if ex.lane_change:
        console.print(f"  lane change: {ex.lane_change}")
    if ex.is_target:
        console.print(f"  candidate frames: {ex.candidates:,}, samples: {ex.samples:,}")
        for reason, n in sorted(ex.rejected.items()):
            console.print(f"    rejected, {reason.replace('_', ' ')}: {n:,}")
        if ex.samples_by_split:
            split = ", ".join(f"{k} {v:,}" for k, v in ex.samples_by_split.items())
            console.print(f"  samples by split: {split}")
