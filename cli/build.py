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
        str | None,
        typer.Option(
            help="stp: single-trajectory (SPEC §3); mtp: multi-trajectory (§4);"
            " cslstm: the CS-LSTM protocol (default: the preset's task, else stp)."
        ),
    ] = None,
    preset: Annotated[
        str | None,
        typer.Option(
            help="Parameter preset: paper, paper-mtp or cslstm (default: the task's own)."
        ),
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
) -> None:
    """Select targets, build samples and write shards + manifest.json (atomically)."""
    with user_errors():
        from ngsim_pipeline.build import build
        from ngsim_pipeline.errors import NgsimError
        from ngsim_pipeline.params import PRESETS, TASKS

        if task is not None and task not in TASKS:
            raise NgsimError(f"--task expects one of {', '.join(TASKS)}, got {task!r}")
        preset = preset or {"mtp": "paper-mtp", "cslstm": "cslstm"}.get(task or "stp", "paper")
        if preset not in PRESETS:
            raise NgsimError(f"unknown preset {preset!r}; known: {', '.join(PRESETS)}")
        task = task or PRESETS[preset].task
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
    if manifest["task"] == "cslstm":
        _print_cslstm(manifest, result.out_dir)
        return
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


def _print_cslstm(manifest: dict, out_dir: Path) -> None:
    """Per recording and split: rows, samples, labels, grid occupancy; skipped segments."""
    table = Table(title="CS-LSTM protocol: kept rows (samples) per recording and split")
    for column in ("ds", "segment", "split", "vehicles", "rows", "samples", "lat L/R", "brake"):
        table.add_column(column, justify="left" if column in ("segment", "split") else "right")
    table.add_column("cells / sample", justify="right")
    by_ds = {s["segment"]: s["ds_id"] for s in manifest["segments"]}
    for segment, splits in manifest["counts"]["by_recording"].items():
        for split in ("train", "val", "test"):
            c = splits.get(split)
            if c is None:
                continue
            per_sample = c["occupied_cells"] / c["n_samples"] if c["n_samples"] else 0.0
            table.add_row(
                str(by_ds[segment]),
                segment,
                split,
                f"{c['n_vehicles']:,}",
                f"{c['n_rows']:,}",
                f"{c['n_samples']:,}",
                f"{c['lat_left']:,}/{c['lat_right']:,}",
                f"{c['lon_braking']:,}",
                f"{per_sample:.2f}",
            )
    console.print(table)
    for s in manifest["segments"]:
        if not s["is_built"]:
            console.print(f"skipped {s['segment']}: {s['skip_reason']}")
    counts = manifest["counts"]
    by_split = ", ".join(f"{k} {v:,}" for k, v in counts["samples_by_split"].items())
    console.print(f"samples: {counts['samples']:,} ({by_split or 'none'})")
    console.print(
        f"wrote {len(manifest['shards'])} shard(s), {len(manifest['tracks'])} tracks file(s)"
        f" and manifest.json to {out_dir}"
    )
