"""`ngsim synth`: write a realistic synthetic NGSIM recording in one of NGSIM's file shapes."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from cli._console import console, err_console, run

app = typer.Typer()


@app.command("synth")
def main(
    out: Annotated[Path, typer.Option(help="Output file, or a folder to get NGSIM's file name.")],
    location: Annotated[str, typer.Option(help="Site: us-101 or i-80.")] = "us-101",
    minutes: Annotated[float, typer.Option(help="Minutes of recorded traffic.")] = 15.0,
    seed: Annotated[int, typer.Option(help="Random seed; the same seed gives the same bytes.")] = 0,
    fmt: Annotated[
        str, typer.Option("--format", help="txt (original), csv (per-segment), combined.")
    ] = "txt",
    recordings: Annotated[
        int, typer.Option(help="Recordings in one file (1-3; more than 1 needs combined).")
    ] = 1,
    bom: Annotated[bool, typer.Option(help="Start the file with a byte-order mark.")] = False,
    crlf: Annotated[bool, typer.Option(help="End lines with CRLF.")] = False,
    thousands: Annotated[
        bool, typer.Option(help='Quote numbers >= 1000 with separators ("1,156"); CSV only.')
    ] = False,
    shuffle: Annotated[bool, typer.Option(help="Write the rows in random order.")] = False,
    duplicate_rows: Annotated[int, typer.Option(help="Repeat this many random rows.")] = 0,
    portal: Annotated[
        bool, typer.Option(help="All the portal export's quirks: BOM, CRLF, thousands, shuffle.")
    ] = False,
) -> None:
    """Simulate highway traffic and write it exactly as NGSIM ships it."""
    from ngsim_pipeline.synth import synthesize

    if portal:
        bom = crlf = thousands = shuffle = True
    with Progress(
        TextColumn("[bold]simulating[/] {task.description}"),
        BarColumn(),
        TextColumn("{task.completed:,.0f}/{task.total:,.0f} steps"),
        TextColumn("{task.fields[rate]}"),
        TimeRemainingColumn(),
        console=err_console,  # stdout stays for the summary
        transient=True,
        disable=not err_console.is_terminal,  # on a pipe it would only leave an empty line
    ) as bar:
        task = bar.add_task(location, total=1, rate="")

        def progress(done: int, total: int) -> None:
            elapsed = bar.tasks[task].elapsed or 0.0
            rate = f"{done / elapsed:,.0f} steps/s" if elapsed > 0 else ""
            # a recording's last step: the file is written next (or the next recording runs)
            label = location if done < total else f"{location}, writing the {fmt} file"
            bar.update(task, completed=done, total=total, rate=rate, description=label)

        summary = run(
            synthesize,
            out,
            location=location,
            minutes=minutes,
            seed=seed,
            fmt=fmt,
            recordings=recordings,
            progress=progress,
            bom=bom,
            crlf=crlf,
            thousands=thousands,
            shuffle=shuffle,
            duplicate_rows=duplicate_rows,
        )
    table = Table(title=f"{summary.path} ({summary.fmt})")
    table.add_column("statistic")
    for s in summary.recordings:
        table.add_column(s["segment"], justify="right")
    lines = [
        ("rows", lambda s: f"{s['rows']:,}"),
        ("vehicles", lambda s: f"{s['vehicles']:,}"),
        ("frames", lambda s: f"{s['frames']:,}"),
        ("lane changes per vehicle", lambda s: f"{s['lane_changes_per_vehicle']:.2f}"),
        ("vehicles with one lane change", lambda s: f"{s['vehicles_with_one_lane_change']:,}"),
        ("mean speed (ft/s)", lambda s: f"{s['mean_speed_fps']:.1f}"),
        (
            "speed p10 / p90 (ft/s)",
            lambda s: f"{s['p10_speed_fps']:.1f} / {s['p90_speed_fps']:.1f}",
        ),
        ("rows stopped", lambda s: f"{100 * s['stopped_share']:.1f} %"),
        ("on-ramp users (lane 7)", lambda s: f"{s['on_ramp_vehicles']:,}"),
        ("off-ramp users (lane 8)", lambda s: f"{s['off_ramp_vehicles']:,}"),
        ("trucks / motorcycles", lambda s: f"{s['trucks']:,} / {s['motorcycles']:,}"),
        ("simulation (s)", lambda s: f"{s['simulate_s']:.1f}"),
    ]
    for name, cell in lines:
        table.add_row(name, *(cell(s) for s in summary.recordings))
    console.print(table)
    console.print(
        f"wrote {summary.rows:,} rows in {summary.simulate_s:.1f} s simulation "
        f"+ {summary.write_s:.1f} s writing"
    )
