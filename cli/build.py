"""`ngsim build`: the STP dataset of SPEC §2-§5 as Parquet shards."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from cli._console import console, user_errors
from cli._report import print_ingest
from ngsim_pipeline.notes import size_text, split_landing_notes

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
        f" T3 track >= {p['min_track_length_ft']:,.12g} ft, T4 lane change in"
        f" [{p['lc_local_y_min_ft']:,.12g}, {p['lc_local_y_max_ft']:,.12g}] ft,"
        f" T5 lateral move > {p['min_lateral_move_ft']:,.12g} ft"
    )


def _read_from(manifest: dict) -> dict[str, str]:
    """segment -> which twin it was read from: `.txt` / `.csv`, or `combined CSV`."""
    names = {"txt": ".txt", "csv": ".csv", "combined": "combined CSV"}
    return {
        s["segment"]: names.get(s["source_shape"], s["source_shape"]) for s in manifest["segments"]
    }


def _print_findings(manifest: dict) -> None:
    """The traps ingest found in the built segments, each saying what it means."""
    from ngsim_pipeline.sources.integrity import integrity_warnings

    p = manifest["params"]
    built = [s for s in manifest["segments"] if s["is_built"]]
    for line in integrity_warnings(
        built, row_limit=p["spreadsheet_row_limit"], max_gap_frames=p["reused_id_max_gap_frames"]
    ):
        console.print(f"[yellow]warning:[/] {line}", highlight=False)


@app.command("build")
def main(
    inputs: Annotated[
        list[Path],
        typer.Argument(
            help="NGSIM files or folders (txt, csv, combined; .gz, .zip), or a database"
            " written by `ngsim ingest`.",
            readable=False,  # the library names an unreadable path in its one-line error
        ),
    ],
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Build folder to write.", readable=False)
    ],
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
    twin: Annotated[
        str,
        typer.Option(
            help="Which twin of each segment in NGSIM's zips to read: txt (complete) or csv"
            " (the US-101 CSVs stop at 1,048,575 rows, a spreadsheet's limit: the paper's input)."
        ),
    ] = "txt",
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
        from ngsim_pipeline.params import PRESETS, TASKS

        if task is not None and task not in TASKS:
            raise NgsimError(f"--task expects one of {', '.join(TASKS)}, got {task!r}")
        preset = preset or {"mtp": "paper-mtp", "cslstm": "cslstm"}.get(task or "stp", "paper")
        if preset not in PRESETS:
            raise NgsimError(f"unknown preset {preset!r}; known: {', '.join(PRESETS)}")
        task = task or PRESETS[preset].task
        overrides = _parse_overrides(set_ or [])
        if "task" in overrides:
            raise NgsimError(
                f"--set task={overrides['task']}: the task is chosen with --task (and its preset)"
            )
        val_size_given = val_size is not None or "val_size" in overrides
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
            twin=twin,
        )
    if result.ingest_report is not None:
        print_ingest(result.skipped, result.ingest_report)
    manifest = result.manifest
    if manifest["task"] == "cslstm":
        _print_cslstm(manifest, result.out_dir)
        if profile:
            _print_profile(result)
        return
    _print_findings(manifest)
    if manifest["task"] == "mtp":
        console.print(_mtp_funnel(manifest))
    else:
        console.print(_target_funnel(manifest))
        source = _read_from(manifest)
        for seg, counts in manifest["funnel"].items():
            console.print(
                f"{seg}: {counts['T5']:,} of {counts['vehicles']:,} vehicles are targets"
                f" (read from the {source.get(seg, '?')} file)"
            )
    counts = manifest["counts"]
    by_split = ", ".join(f"{k} {v:,}" for k, v in counts["samples_by_split"].items())
    console.print(f"samples: {counts['samples']:,} ({by_split or 'none'})")
    split = manifest["split"]
    if counts["samples"] and split["val_fell_back_to_paper_share"] and val_size_given:
        console.print(
            f"[yellow]note:[/] --val-size {size_text(split['requested_val_size'])} is half the"
            f" samples or more; validation uses the paper's share: {split['n_val']:,}"
        )
    for note in split_landing_notes(manifest):
        console.print(f"[yellow]note:[/] {note}")
    console.print(f"wrote {len(manifest['shards'])} shard(s) and manifest.json to {result.out_dir}")
    if profile:
        _print_profile(result)


def _target_funnel(manifest: dict) -> Table:
    """STP: the vehicles still selected after each criterion, per segment."""
    table = Table(
        title="Target funnel: vehicles still selected after each criterion",
        caption=_funnel_caption(manifest["params"]),
    )
    table.add_column("segment", no_wrap=True)
    table.add_column("read from")
    for column in ("vehicles", "T1", "T2", "T3", "T4", "T5"):
        table.add_column(column, justify="right")
    source = _read_from(manifest)
    for seg, counts in manifest["funnel"].items():
        table.add_row(
            seg,
            source.get(seg, ""),
            *(f"{counts[k]:,}" for k in ("vehicles", "T1", "T2", "T3", "T4", "T5")),
        )
    return table


def _mtp_funnel(manifest: dict) -> Table:
    """MTP: ego frames, their slots that became targets (or why not), surrounding vehicles."""
    counts, params = manifest["counts"], manifest["params"]
    table = Table(title="MTP funnel: ego frames to samples")
    table.add_column("step")
    table.add_column("count", justify="right")
    table.add_row(
        f"ego frames (every {params['mtp_frame_step']} frame(s))", f"{counts['ego_frames']:,}"
    )
    table.add_row("ego slots that are targets", f"{counts['targets']:,}")
    for reason, n in counts["ego_slots_not_targets"].items():
        table.add_row(f"  not a target: {reason}", f"{n:,}")
    table.add_row("surrounding vehicles kept", f"{counts['surrounding']:,}")
    table.add_row(
        f"  beyond the cap of {params['mtp_max_surrounding']}", f"{counts['surrounding_dropped']:,}"
    )
    table.add_row(f"samples (>= {params['mtp_min_targets']} target(s))", f"{counts['samples']:,}")
    return table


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
        rows = "(view)" if run.rows is None else f"{run.rows:,}"
        relations.add_row(run.name, rows, f"{run.seconds:.2f}")
    console.print(relations)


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
