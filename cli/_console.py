"""Consoles and the one place where library errors become exit codes."""

from __future__ import annotations

import signal
import threading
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


#: DuckDB's words for a query that Ctrl-C stopped: a plain RuntimeError when its wait for the
#: query saw the signal; "INTERRUPT Error: ..." when the query itself was interrupted.
_QUERY_INTERRUPTED = "query interrupted"
_INTERRUPT_ERROR = "interrupt error"


class _CtrlC:
    """Whether Ctrl-C was pressed in the current command."""

    seen = False


def _is_interrupt(exc: BaseException | None) -> bool:
    """Ctrl-C, as Python raises it or as DuckDB reports a query it stopped, also when a
    library turned it into another error (one that blames the file being read)."""
    if _CtrlC.seen:
        return True
    while exc is not None:
        if isinstance(exc, KeyboardInterrupt):
            return True
        if type(exc).__name__ == "InterruptException" and type(exc).__module__.startswith(
            ("duckdb", "_duckdb")
        ):
            return True
        text = str(exc).strip().lower()
        if text == _QUERY_INTERRUPTED or text.startswith(_INTERRUPT_ERROR):
            return True
        # an error raised `from None` stands for itself (a --timeout's own message)
        exc = exc.__cause__ if exc.__suppress_context__ else (exc.__cause__ or exc.__context__)
    return False


def _first_ctrl_c_only(signum: int, frame: object) -> None:
    """Raise KeyboardInterrupt once; later Ctrl-Cs are ignored, so that the clean-up that the
    first one starts (removing a staged folder, a temporary database) runs to its end.

    It is also recorded: a KeyboardInterrupt raised inside a module's import or a library's
    callback comes out as another error (an AttributeError of a half-imported module, DuckDB's
    RuntimeError), which is then reported as the interruption it is.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _CtrlC.seen = True
    raise KeyboardInterrupt


@contextmanager
def _one_ctrl_c() -> Iterator[None]:
    """Install :func:`_first_ctrl_c_only` for the block (in the main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, _first_ctrl_c_only)
    _CtrlC.seen = False
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _say(text: str, prefix: str = "[bold red]error:[/] ") -> None:
    err_console.print(f"{prefix}{escape(text)}", highlight=False, soft_wrap=True)


def say_error(text: str) -> None:
    """Print one ``error:`` line on stderr (the text is printed as it is, not as markup)."""
    _say(text)


@contextmanager
def user_errors() -> Iterator[None]:
    """Turn a library's user error into a one-line message on stderr and exit code 1.

    Ctrl-C gives one line and exit code 130; a full disk that no library call named gives
    one line with the file the system names.
    """
    try:
        with warnings.catch_warnings(), _one_ctrl_c():
            warnings.showwarning = _notes_as_lines(warnings.showwarning)
            yield
    except (typer.Exit, typer.Abort):  # a command's own exit (it has said why)
        raise
    except (Interrupted, ModelInterrupted) as exc:
        _say(str(exc), prefix="")
        raise typer.Exit(code=INTERRUPTED_EXIT) from None
    except (NgsimError, ModelError) as exc:
        if _is_interrupt(exc):  # a query Ctrl-C stopped, reported as a failed relation
            _say(INTERRUPTED, prefix="")
            raise typer.Exit(code=INTERRUPTED_EXIT) from None
        err_console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
        raise typer.Exit(code=1) from None
    except KeyboardInterrupt:
        _say(INTERRUPTED, prefix="")
        raise typer.Exit(code=INTERRUPTED_EXIT) from None
    except Exception as exc:
        if _is_interrupt(exc):
            _say(INTERRUPTED, prefix="")
            raise typer.Exit(code=INTERRUPTED_EXIT) from None
        package = (exc.name or "").split(".")[0] if isinstance(exc, ModuleNotFoundError) else ""
        if package in MODEL_EXTRA:
            hint = (
                f"this command needs {package}, which is not installed; install the model"
                ' extra: pip install torch && pip install -e ".[model]" (README, Set up and run)'
            )
            _say(hint)
            raise typer.Exit(code=1) from None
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
