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
        from ngsim_pipeline.inspect import open_build
        from ngsim_pipeline.quality import describe_positions

        with open_build(build_dir) as built:
            task = built.manifest["task"]
            if built.params.smoothing != "none":  # a smoothed build says so first
                console.print(describe_positions(built.params), highlight=False)
        if task == "cslstm":
            from ngsim_pipeline.cslstm_explain import explain_cslstm_vehicle

            _print_cslstm(explain_cslstm_vehicle(build_dir, vehicle, segment))
            return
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


_LAT = {1: "keep", 2: "left", 3: "right"}
_LON = {1: "normal", 2: "braking"}


def _print_cslstm(ex) -> None:
    console.print(
        f"[bold]vehicle {ex.vehicle_id}[/] in {ex.segment} (ds_id {ex.ds_id}): {ex.split}"
        f" ({ex.split_rule()}; top id {ex.top_id:,})"
    )
    console.print(f"  rows: {ex.n_rows:,}, frames {ex.first_frame} .. {ex.last_frame}")
    if ex.kept_frames:
        first, last = ex.kept_frames
        console.print(f"  [green]kept: {ex.kept:,} rows, frames {first} .. {last}[/]")
    else:
        console.print("  [red]kept: none[/]")
    for run in ex.dropped:
        console.print(
            f"  [red]dropped, {run.reason}: {run.rows:,} row(s), frames"
            f" {run.first_frame} .. {run.last_frame}[/]"
        )
    lat = ", ".join(f"{_LAT[k]} {n:,}" for k, n in ex.lat_counts.items())
    lon = ", ".join(f"{_LON[k]} {n:,}" for k, n in ex.lon_counts.items())
    if ex.kept:
        console.print(f"  labels of kept rows: lateral {lat}; longitudinal {lon}")
