"""`ngsim build`: the STP dataset of SPEC §2-§5 as Parquet shards."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from cli._console import console, user_errors

app = typer.Typer()


def _parse_overrides(pairs: list[str]) -> dict[str, str]:
    from ngsim_pipeline.errors import NgsimError

    overrides = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        if not sep or not name.strip():
            raise NgsimError(f"--set expects NAME=VALUE, got {pair!r}")
        overrides[name.strip()] = value.strip()
    return overrides


def _funnel_caption(p: dict) -> str:
    """The five criteria with the thresholds this build used (from its manifest)."""
    return (
        f"T1 lane <= {p['max_lane_id']}, T2 {p['required_lane_changes']} lane change,"
        f" T3 track >= {p['min_track_length_ft']:g} ft, T4 lane change in"
        f" [{p['lc_local_y_min_ft']:g}, {p['lc_local_y_max_ft']:g}] ft,"
        f" T5 lateral move > {p['min_lateral_move_ft']:g} ft"
    )


@app.command("build")
def main(
    inputs: Annotated[
        list[Path],
        typer.Argument(
            help="NGSIM files or folders (txt, csv, combined; .gz, .zip), or a database"
            " written by `ngsim ingest`."
        ),
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="Build folder to write.")],
    task: Annotated[
        str, typer.Option(help="stp: single-trajectory (SPEC §3); mtp: multi-trajectory (§4).")
    ] = "stp",
    preset: Annotated[
        str | None, typer.Option(help="Parameter preset (default: paper, or paper-mtp for mtp).")
    ] = None,
    split: Annotated[
        str | None, typer.Option(help="random (paper) or vehicle (no target in two splits).")
    ] = None,
    val_size: Annotated[
        float | None, typer.Option(help="Validation samples: a count, or a fraction below 1.")
    ] = None,
    test_size: Annotated[
        float | None, typer.Option(help="Test samples, held out after validation.")
    ] = None,
    seed: Annotated[int | None, typer.Option(help="Seed of the split's hashes.")] = None,
    location: Annotated[
        str | None,
        typer.Option(
            help="Site of per-segment files that do not tell it; for a combined CSV,"
            " the location to build (default us-101)."
        ),
    ] = None,
    segment: Annotated[
        str | None, typer.Option(help="Segment name for a single per-segment file.")
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override one rule: NAME=VALUE (see `ngsim_pipeline.params`)."),
    ] = None,
    force: Annotated[bool, typer.Option(help="Replace an existing build in --out.")] = False,
    quiet: Annotated[bool, typer.Option(help="No progress display.")] = False,
    profile: Annotated[
        bool, typer.Option(help="Print the seconds of every phase and every relation.")
    ] = False,
) -> None:
    """Select targets, build samples and write shards + manifest.json (atomically)."""
    with user_errors():
        from ngsim_pipeline.build import build
        from ngsim_pipeline.errors import NgsimError
        from ngsim_pipeline.params import PRESETS

        if task not in ("stp", "mtp"):
            raise NgsimError(f"--task expects stp or mtp, got {task!r}")
        preset = preset or ("paper" if task == "stp" else "paper-mtp")
        if preset not in PRESETS:
            raise NgsimError(f"unknown preset {preset!r}; known: {', '.join(PRESETS)}")
        overrides = _parse_overrides(set_ or [])
        for name, value in (
            ("split", split),
            ("val_size", val_size),
            ("test_size", test_size),
            ("seed", seed),
        ):
            if value is not None:
                overrides[name] = str(value)
        params = PRESETS[preset].with_overrides(overrides | {"task": task})
        result = build(
            inputs,
            out,
            params=params,
            location=location,
            segment=segment,
            force=force,
            progress=not quiet,
        )
    manifest = result.manifest
    table = Table(
        title="Target funnel: vehicles still selected after each criterion",
        caption=_funnel_caption(manifest["params"]),
    )
    table.add_column("segment", no_wrap=True)
    for column in ("vehicles", "T1", "T2", "T3", "T4", "T5"):
        table.add_column(column, justify="right")
    for seg, counts in manifest["funnel"].items():
        table.add_row(seg, *(f"{counts[k]:,}" for k in ("vehicles", "T1", "T2", "T3", "T4", "T5")))
    console.print(table)
    if manifest["task"] == "stp":
        for seg, counts in manifest["funnel"].items():
            console.print(f"{seg}: {counts['T5']:,} of {counts['vehicles']:,} vehicles are targets")
    counts = manifest["counts"]
    if manifest["task"] == "mtp":
        console.print(
            f"MTP: {counts['ego_frames']:,} ego frames, {counts['targets']:,} targets,"
            f" {counts['surrounding']:,} surrounding vehicles"
            f" ({counts['surrounding_dropped']:,} beyond the cap)"
        )
    by_split = ", ".join(f"{k} {v:,}" for k, v in counts["samples_by_split"].items())
    console.print(f"samples: {counts['samples']:,} ({by_split or 'none'})")
    if counts["samples"] and manifest["split"]["val_fell_back_to_paper_share"]:
        console.print(
            f"[yellow]note:[/] --val-size {manifest['split']['requested_val_size']:g} is half the"
            f" samples or more; validation uses the paper's share: {manifest['split']['n_val']:,}"
        )
    console.print(f"wrote {len(manifest['shards'])} shard(s) and manifest.json to {result.out_dir}")
    if profile:
        _print_profile(result)


def _print_profile(result) -> None:
    """Where the build's time went: seconds per phase, then per relation (slowest first)."""
    total = sum(seconds for _, seconds in result.phase_seconds) or 1e-9
    phases = Table(title="Build phases")
    for column in ("phase", "seconds", "share"):
        phases.add_column(column, justify="left" if column == "phase" else "right")
    for name, seconds in result.phase_seconds:
        phases.add_row(name, f"{seconds:.2f}", f"{seconds / total:.0%}")
    phases.add_row("total", f"{total:.2f}", "100%")
    console.print(phases)
    relations = Table(title="Relations (the 'relations' phase), slowest first")
    for column in ("relation", "rows", "seconds"):
        relations.add_column(column, justify="left" if column == "relation" else "right")
    for run in sorted(result.relation_runs, key=lambda r: -r.seconds):
        relations.add_row(run.name, f"{run.rows:,}", f"{run.seconds:.2f}")
    console.print(relations)
