"""`ngsim download`: NGSIM from the US DOT open-data portal, resumable and verified."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

from cli._console import console, err_console, run
from ngsim_pipeline.download import LOCATIONS, PORTAL_URL, RECORD_NAME, DownloadOptions, download
from ngsim_pipeline.progress import short_label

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
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.completed:,.0f}/{task.total:,.0f} {task.fields[unit]}"),
        TextColumn("{task.fields[rate]}"),
        TimeRemainingColumn(),
        console=err_console,
        disable=quiet,
    ) as bar:
        tasks: dict[str, int] = {}

        def progress(name: str, done: int, total: int | None) -> None:
            if name not in tasks:
                unit = "bytes" if name.endswith(".zip") else "rows"
                tasks[name] = bar.add_task(short_label(name), total=total, unit=unit, rate="")
                bar.reset(tasks[name], total=total, completed=done)
            bar.update(tasks[name], completed=done, total=total)
            task = bar.tasks[tasks[name]]
            rate = f"{task.speed:,.0f} {task.fields['unit']}/s" if task.speed else ""
            bar.update(tasks[name], rate=rate)

        done = run(download, out, locations, zips=zips, options=options, progress=progress)
    for item in done:
        what = f"{item.rows:,} rows" if item.rows is not None else f"{item.size:,} bytes"
        note = " (resumed)" if item.resumed else " (already there)" if item.already_there else ""
        console.print(
            f"{out / item.name}: {what}, sha256 {item.sha256[:16]}…{note}", highlight=False
        )
    console.print(f"verified and recorded in {out / RECORD_NAME}", highlight=False)
