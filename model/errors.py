"""The exception types the model package raises for problems a user can fix."""

from __future__ import annotations

import errno
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


class ModelError(Exception):
    """A problem with shards, a run folder or a request, with a message meant for people.

    The CLI prints the message (no traceback) and exits with code 1, as it does for
    ``ngsim_pipeline.errors.NgsimError``; ``model`` does not import ``ngsim_pipeline``.
    """


class ModelNote(UserWarning):
    """Something a user should know that does not stop the command (the CLI prints ``note:``)."""


class Interrupted(ModelError):
    """Ctrl-C stopped the command; the message says what is left. The CLI exits with 130."""


def is_no_space(exc: BaseException | None) -> bool:
    """Whether an exception is a full disk (ENOSPC, or a library's text of it), or came of one."""
    while exc is not None:
        if isinstance(exc, OSError) and exc.errno == errno.ENOSPC:
            return True
        if "no space left on device" in str(exc).lower():
            return True
        exc = exc.__cause__ or exc.__context__
    return False


@contextmanager
def output_space(path: str | Path, tail: str = "nothing was replaced") -> Iterator[None]:
    """Turn a full disk met while writing `path` into one ModelError naming it."""
    try:
        yield
    except Interrupted:
        raise
    except Exception as exc:
        if not is_no_space(exc):
            raise
        raise ModelError(no_space_message(path, tail)) from None


def no_space_message(path: str | Path, tail: str) -> str:
    """One line for a full disk met writing ``path``: the space left there, and ``tail``."""
    here = Path(path).absolute()
    while not here.exists() and here != here.parent:
        here = here.parent
    try:
        free = f" ({shutil.disk_usage(here).free / 2**20:,.1f} MB free)"
    except OSError:
        free = ""
    return f"no space left on device writing {path}{free}; {tail}"
