"""`ngsim download`: NGSIM from the US DOT open-data portal, resumable and verified."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from cli._console import console, run
from cli._progress import rich_progress
from ngsim_pipeline.download import PORTAL_URL, RECORD_NAME, DownloadOptions, download
from ngsim_pipeline.progress import ProgressCallback
from ngsim_pipeline.sources.segments import LOCATIONS

app = typer.Typer()


@app.command("download")
def main(
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder to download into.")],
    location: Annotated[
        list[str] | None,
        typer.Option(help=f"Site(s): {', '.join(LOCATIONS)} (default us-101)."),
    ] = None,
    more_locations: Annotated[
        list[str] | None,
        typer.Argument(help="More sites, as in --location us-101 i-80.", show_default=False),
    ] = None,
    zips: Annotated[
        bool, typer.Option(help="The per-site zip files (per-segment .txt/.csv) instead of rows.")
    ] = False,
    page_size: Annotated[int, typer.Option(help="Rows per API request.")] = 50_000,
    base_url: Annotated[str, typer.Option(help="The portal, or a mirror of its API.")] = PORTAL_URL,
    retries: Annotated[int, typer.Option(help="Retries of a dropped request.")] = 3,
    quiet: Annotated[bool, typer.Option(help="No progress display.")] = False,
) -> None:
    """Fetch NGSIM (dataset 8ect-6jqj) per location; rerun the same command to resume."""
    locations = [*(location or []), *(more_locations or [])] or ["us-101"]
    options = DownloadOptions(base_url=base_url, page_size=page_size, retries=retries)
    with rich_progress(not quiet) as shown:
        done = run(
            download,
            out,
            locations,
            zips=zips,
            options=options,
            on_progress=None if shown is None else _with_rate(shown),
        )
    for item in done:
        what = f"{item.rows:,} rows" if item.rows is not None else f"{item.size:,} bytes"
        note = " (resumed)" if item.resumed else " (already there)" if item.already_there else ""
        console.print(
            f"{out / item.name}: {what}, sha256 {item.sha256[:16]}…{note}", highlight=False
        )
    console.print(f"verified and recorded in {out / RECORD_NAME}", highlight=False)


def _with_rate(shown: ProgressCallback) -> ProgressCallback:
    """The download's progress, with its unit and rate (rows/s or bytes/s) as the detail."""
    started: dict[str, tuple[float, float]] = {}

    def on_progress(step: str, done: float, total: float | None, detail: str = "") -> None:
        t0, done0 = started.setdefault(step, (time.monotonic(), done))
        unit = "bytes" if step.endswith(".zip") else "rows"
        seconds = time.monotonic() - t0
        rate = f", {(done - done0) / seconds:,.0f} {unit}/s" if done > done0 else ""
        shown(step, done, total, f"{unit}{rate}")

    return on_progress
