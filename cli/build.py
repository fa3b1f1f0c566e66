"""`ngsim build` (placeholder until its issue lands)."""

import typer

app = typer.Typer()


@app.command("build")
def main() -> None:
    """Not built yet."""
    raise typer.Exit(code=2)
