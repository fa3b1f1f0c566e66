"""Consoles and the one place where library errors become exit codes."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TypeVar

import typer
from rich.console import Console
from rich.markup import escape

from model.errors import Interrupted as ModelInterrupted
from model.errors import ModelError, ModelNote
from ngsim_pipeline.errors import Interrupted, NgsimError, is_no_space

console = Console()
err_console = Console(stderr=True)

T = TypeVar("T")

#: Packages of the `model` extra: a command that needs a missing one says how to get it.
MODEL_EXTRA = ("torch", "torch_geometric", "matplotlib")
#: The exit code of a command stopped by Ctrl-C (128 + SIGINT), as shells report it.
INTERRUPTED_EXIT = 130
INTERRUPTED = "interrupted; nothing was replaced"


def _is_interrupt(exc: BaseException) -> bool:
    """Ctrl-C, as Python raises it or as DuckDB reports a query it stopped."""
    if isinstance(exc, KeyboardInterrupt):
        return True
    return type(exc).__name__ == "InterruptException" and type(exc).__module__.startswith("duckdb")


def _say(text: str, prefix: str = "[bold red]error:[/] ") -> None:
    err_console.print(f"{prefix}{escape(text)}", highlight=False, soft_wrap=True)


@contextmanager
def user_errors() -> Iterator[None]:
    """Turn a library's user error into a one-line message on stderr and exit code 1.

    Ctrl-C gives one line and exit code 130; a full disk that no library call named gives
    one line with the file the system names.
    """
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _notes_as_lines(warnings.showwarning)
            yield
    except (Interrupted, ModelInterrupted) as exc:
        _say(str(exc), prefix="")
        raise typer.Exit(code=INTERRUPTED_EXIT) from None
    except (NgsimError, ModelError) as exc:
        err_console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
        raise typer.Exit(code=1) from None
    except KeyboardInterrupt:
        _say(INTERRUPTED, prefix="")
        raise typer.Exit(code=INTERRUPTED_EXIT) from None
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
    except Exception as exc:
        if _is_interrupt(exc):
            _say(INTERRUPTED, prefix="")
            raise typer.Exit(code=INTERRUPTED_EXIT) from None
        if not is_no_space(exc):
            raise
        where = getattr(exc, "filename", None)
        _say(f"no space left on device{f' writing {where}' if where else ''}; nothing was replaced")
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
