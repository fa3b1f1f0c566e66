"""`ngsim train` (placeholder until its issue lands)."""

import typer

app = typer.Typer()


@app.command("train")
def main() -> None:
    """Not built yet."""
    raise typer.Exit(code=2)
