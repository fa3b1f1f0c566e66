"""Entry point of the `ngsim` command: mounts one module per command."""

from __future__ import annotations

import typer

from cli import build, demo, evaluate, explain, export, ingest, plot, sql, synth, train

app = typer.Typer(
    name="ngsim",
    help="NGSIM trajectories to trajectory-prediction datasets, and the GNN-RNN that uses them.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
for module in (demo, synth, ingest, build, sql, explain, export, train, evaluate, plot):
    app.add_typer(module.app)

if __name__ == "__main__":
    app()
