"""`ngsim build`: a task's dataset (STP, MTP or the CS-LSTM protocol) as Parquet shards."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from cli._blocks import print_blocks
from cli._console import console, user_errors
from cli._progress import rich_progress
from cli._report import print_ingest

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
            help="stp: single-trajectory (docs/selection.md §3); mtp: multi-trajectory (§4);"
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
        from ngsim_pipeline.notes import build_report
        from ngsim_pipeline.presets import resolve

        overrides = _parse_overrides(set_ or [])
        params = resolve(
            task=task,
            preset=preset,
            overrides=overrides,
            split=split,
            val_size=val_size,
            test_size=test_size,
            seed=seed,
        )
        with rich_progress(not quiet) as on_progress:
            result = build(
                inputs,
                out,
                params=params,
                location=location,
                segment=segment,
                force=force,
                on_progress=on_progress,
                twin=twin,
            )
        val_size_given = val_size is not None or "val_size" in overrides
        blocks = build_report(result.manifest, result.out_dir, val_size_given=val_size_given)
    if result.ingest_report is not None:
        print_ingest(result.skipped, result.ingest_report)
    print_blocks(blocks)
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
        rows = "(view)" if run.rows is None else f"{run.rows:,}"
        relations.add_row(run.name, rows, f"{run.seconds:.2f}")
    console.print(relations)
