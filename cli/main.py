"""Entry point of the `ngsim` command: mounts one module per command."""

from __future__ import annotations

from typing import Annotated

import typer

from cli import (
    build,
    demo,
    download,
    evaluate,
    explain,
    export,
    ingest,
    plot,
    quality,
    sql,
    synth,
    train,
)

app = typer.Typer(
    name="ngsim",
    help="NGSIM trajectories to trajectory-prediction datasets, and the GNN-RNN that uses them.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _print_version(value: bool) -> None:
    if value:
        from ngsim_pipeline import __version__

        typer.echo(f"ngsim {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", "-V", callback=_print_version, is_eager=True, help="Print the version."
        ),
    ] = False,
) -> None:
    """NGSIM trajectories to trajectory-prediction datasets, and the GNN-RNN that uses them."""


for module in (
    demo,
    synth,
    download,
    ingest,
    build,
    sql,
    explain,
    export,
    train,
    evaluate,
    plot,
    quality,
):
    app.add_typer(module.app)

if __name__ == "__main__":
    app()
