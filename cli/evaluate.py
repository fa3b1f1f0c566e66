"""`ngsim evaluate` (placeholder until its issue lands)."""

import typer

app = typer.Typer()


@app.command("evaluate")
def main() -> None:
    """Not built yet."""
    raise typer.Exit(code=2)
