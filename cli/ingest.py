"""`ngsim ingest INPUT... --db FILE`: NGSIM files in any shape into a DuckDB database."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from cli._console import console, err_console, run
from cli._progress import rich_progress
from cli._report import print_ingest
from ngsim_pipeline.ingest import ingest

app = typer.Typer()


@app.command("ingest")
def main(
    inputs: Annotated[
        list[Path],
        typer.Argument(
            help="NGSIM files (.txt, .csv, combined CSV; plain, .gz or .zip) or folders.",
            show_default=False,
            readable=False,  # the library names an unreadable path in its one-line error
        ),
    ],
    db: Annotated[
        Path, typer.Option("--db", help="DuckDB database file to write.", readable=False)
    ],
    location: Annotated[
        str | None,
        typer.Option(
            help="Site of per-segment files (us-101, i-80, lankershim, peachtree) when their"
            " name and folder do not tell it; for a combined CSV, the only site to keep."
        ),
    ] = None,
    segment: Annotated[
        str | None,
        typer.Option(help="Segment name of a single per-segment file, e.g. us-101/0750am-0805am."),
    ] = None,
    progress: Annotated[bool, typer.Option(help="Show progress while reading.")] = True,
    twin: Annotated[
        str,
        typer.Option(
            help="Which twin of each segment in NGSIM's zips to read: txt (complete) or csv"
            " (cut at a spreadsheet's row limit in the US-101 zip)."
        ),
    ] = "txt",
) -> None:
    """Read NGSIM trajectories into table `tracks` (and `ingest_report`) of a DuckDB file."""
    from ngsim_pipeline.params import PAPER_PRESET
    from ngsim_pipeline.sources.integrity import integrity_warnings

    with rich_progress(progress) as on_progress:
        result = run(
            ingest,
            inputs,
            db,
            location=location,
            segment=segment,
            on_progress=on_progress,
            twin=twin,
        )
    print_ingest(result.skipped, result.report)
    for line in integrity_warnings(
        result.report.iter_rows(named=True),
        row_limit=PAPER_PRESET.spreadsheet_row_limit,
        max_gap_frames=PAPER_PRESET.reused_id_max_gap_frames,
    ):
        err_console.print(f"[yellow]warning:[/] {line}", highlight=False)
    total = int(result.report["rows"].sum())
    console.print(
        f"wrote {db}: {total:,} rows in {result.report.height} segment(s)"
        f" from {len(result.files)} file(s)",
        highlight=False,
    )
