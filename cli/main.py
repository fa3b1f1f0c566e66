"""Entry point of the `ngsim` command: mounts one module per command."""

from __future__ import annotations

from typing import Annotated, Any

import typer
from typer.core import TyperGroup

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


class _OneLineBadValues(TyperGroup):
    """The root group: a value its option's type refuses (``--vehicle abc``) is one line on
    stderr and exit code 2, as every other refusal is one line, instead of a usage panel."""

    def invoke(self, ctx: Any) -> Any:
        """Run the subcommand; a bad parameter value becomes one ``error:`` line."""
        try:
            return super().invoke(ctx)
        except typer.BadParameter as exc:
            from cli._console import say_error

            command = exc.ctx.command_path if exc.ctx is not None else "ngsim"
            say_error(f"{exc.format_message()} (see `{command} -h`)")
            raise typer.Exit(code=2) from None


app = typer.Typer(
    cls=_OneLineBadValues,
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
