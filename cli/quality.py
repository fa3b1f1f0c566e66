"""`ngsim quality`: the plausibility report of a build's positions, as a table or JSON."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from cli._console import console, err_console, user_errors

app = typer.Typer()
_UNCUT_WIDTH = 200
OF_TEXT = {
    "hard_acceleration": "interior rows",
    "backward_motion": "interior rows",
    "speed_disagreement": "interior rows",
    "overlap": "rows",
    "lane_flicker": "lane changes",
}


@app.command("quality")
def main(
    build_dir: Annotated[Path, typer.Argument(help="A folder written by `ngsim build`.")],
    json_: Annotated[bool, typer.Option("--json", help="Print the report as JSON.")] = False,
    plot: Annotated[
        Path | None,
        typer.Option(help="Also draw the accelerations per recording to this PNG file."),
    ] = None,
) -> None:
    """Per recording: hard accelerations, backward motion, speed disagreement, overlaps, flicker."""
    with user_errors():
        from ngsim_pipeline.errors import NgsimError
        from ngsim_pipeline.manifest import read_manifest
        from ngsim_pipeline.quality import CHECKS, rows_from_manifest

        manifest = read_manifest(build_dir)
        if "quality" not in manifest:
            raise NgsimError(
                f"{build_dir}: the build has no quality report (made by an older version);"
                " rebuild it"
            )
        rows = rows_from_manifest(manifest)
        written = None
        if plot is not None:
            from ngsim_pipeline.quality_plot import plot_accelerations

            written = plot_accelerations(build_dir, plot)
    smoothing = manifest.get("smoothing", {"method": "none"})
    if json_:
        out = {"smoothing": smoothing, "recordings": [row.as_dict() for row in rows]}
        typer.echo(json.dumps(out, indent=2))
    else:
        table = Table("recording", "positions", "check", "count", "of", "share")
        for row in rows:
            for i, name in enumerate(CHECKS):
                count, of = row.counts[name]
                share = row.share(name)
                table.add_row(
                    row.segment if i == 0 else "",
                    row.positions if i == 0 else "",
                    name.replace("_", " "),
                    f"{count:,}",
                    f"{of:,} {OF_TEXT[name]}",
                    "-" if share is None else f"{share:.2%}",
                    end_section=i == len(CHECKS) - 1,
                )
        # a terminal gets a table that fits it; a pipe or file gets every cell whole
        out = console if console.is_terminal else Console(width=_UNCUT_WIDTH, highlight=False)
        out.print(table)
        if smoothing["method"] != "none":
            out.print(f"smoothed: {smoothing['method']}, T = {smoothing['window_s']:g} s")
    if written is not None:  # beside JSON on stdout, on stderr
        (err_console if json_ else console).print(f"wrote {written}", highlight=False)
