"""`ngsim plot` (placeholder until its issue lands)."""

import typer

app = typer.Typer()


@app.command("plot")
def main() -> None:
    """Not built yet."""
    raise typer.Exit(code=2)
