"""The exception types the library raises for problems a user can fix, and full-disk mapping."""

from __future__ import annotations

import errno
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


class NgsimError(Exception):
    """A problem with the user's input or request, with a message meant for people.

    The CLI prints the message (no traceback) and exits with code 1.
    """


class InputError(NgsimError):
    """Bad NGSIM input: names the file, the line or column, and what was expected."""

    def __init__(
        self, path: str, problem: str, *, line: int | None = None, column: str | None = None
    ):
        self.path = str(path)
        self.problem = problem
        self.line = line
        self.column = column
        where = self.path
        if line is not None:
            where += f", line {line}"
        if column is not None:
            where += f", column {column}"
        super().__init__(f"{where}: {problem}")


def first_line(exc: BaseException) -> str:
    """The first line of an exception's message (DuckDB's messages span several lines)."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


class NoSpaceError(NgsimError):
    """A full disk, in one line that names what was being written (and the space free)."""


class Interrupted(NgsimError):
    """Ctrl-C stopped the command; the message says what is left. The CLI exits with 130."""


#: The text of ENOSPC, which DuckDB's and pyarrow's exceptions carry without an errno.
NO_SPACE_TEXT = "no space left on device"


def is_no_space(exc: BaseException | None) -> bool:
    """Whether an exception is a full disk (an OSError's ENOSPC, or a library's text of it),
    also when it was turned into another error (one that blames the input being read)."""
    while exc is not None:
        if isinstance(exc, OSError) and exc.errno == errno.ENOSPC:
            return True
        if NO_SPACE_TEXT in str(exc).lower():
            return True
        exc = exc.__cause__ or exc.__context__
    return False


def _size(n: float) -> str:
    for unit in ("bytes", "KB", "MB", "GB"):
        if n < 1024 or unit == "GB":
            return f"{n:,.0f} {unit}" if unit == "bytes" else f"{n:,.1f} {unit}"
        n /= 1024
    return f"{n:,.1f} TB"  # pragma: no cover


def free_space(path: str | Path) -> int | None:
    """Free bytes on the file system of `path` (or of its nearest existing parent)."""
    here = Path(path).absolute()
    while not here.exists() and here != here.parent:
        here = here.parent
    try:
        return shutil.disk_usage(here).free
    except OSError:
        return None


def no_space_message(path: str | Path, needed: int | None = None, tail: str = "") -> str:
    """One line for a full disk: the output, the space needed where known and what is free."""
    free = free_space(path)
    known = [f"needs about {_size(needed)}"] if needed else []
    if free is not None:
        known.append(f"{_size(free)} free")
    where = f" ({', '.join(known)})" if known else ""
    return f"no space left on device writing {path}{where}; {tail or 'nothing was replaced'}"


@contextmanager
def output_space(path: str | Path, needed: int | None = None, tail: str = "") -> Iterator[None]:
    """Turn a full disk met while writing `path` into one NgsimError naming it."""
    try:
        yield
    except (Interrupted, NoSpaceError):  # the latter already names where the space ran out
        raise
    except Exception as exc:
        if not is_no_space(exc):
            raise
        raise NoSpaceError(no_space_message(path, needed, tail)) from None
