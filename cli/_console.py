"""Consoles and the one place where library errors become exit codes."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TypeVar

import typer
from rich.console import Console
from rich.markup import escape

from model.errors import ModelError, ModelNote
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
        with warnings.catch_warnings():
            warnings.showwarning = _notes_as_lines(warnings.showwarning)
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


def _notes_as_lines(previous: Callable[..., None]) -> Callable[..., None]:
    """``warnings.showwarning`` printing a :class:`ModelNote` as one ``note:`` line."""

    def show(message: Warning | str, category: type[Warning], *args: object, **kw: object) -> None:
        if issubclass(category, ModelNote):
            text = f"[yellow]note:[/] {escape(str(message))}"
            err_console.print(text, highlight=False, soft_wrap=True)
        else:
            previous(message, category, *args, **kw)

    return show


def run(fn: Callable[..., T], *args: object, **kwargs: object) -> T:
    """Call one library function, with user errors handled as above."""
    with user_errors():
        return fn(*args, **kwargs)
