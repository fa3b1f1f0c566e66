"""Consoles and the one place where library errors become exit codes."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TypeVar

import typer
from rich.console import Console
from rich.markup import escape

from model.errors import ModelError
from ngsim_pipeline.errors import NgsimError

console = Console()
err_console = Console(stderr=True)

T = TypeVar("T")

#: Packages of the `model` extra: a command that needs a missing one says how to get it.
MODEL_EXTRA = ("torch", "torch_geometric", "matplotlib")


@contextmanager
def user_errors() -> Iterator[None]:
    """Turn a library's user error into a one-line message on stderr and exit code 1."""
    try:
        yield
    except (NgsimError, ModelError) as exc:
        err_console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
        raise typer.Exit(code=1) from None
    except ModuleNotFoundError as exc:
        package = (exc.name or "").split(".")[0]
        if package not in MODEL_EXTRA:
            raise
        hint = (
            f"this command needs {package}, which is not installed; install the model extra: "
            'pip install torch && pip install -e ".[model]" (README, Set up and run)'
        )
        err_console.print(f"[bold red]error:[/] {escape(hint)}", highlight=False, soft_wrap=True)
        raise typer.Exit(code=1) from None


def run(fn: Callable[..., T], *args: object, **kwargs: object) -> T:
    """Call one library function, with user errors handled as above."""
    with user_errors():
        return fn(*args, **kwargs)
