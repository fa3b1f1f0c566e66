"""The one exception type the library raises for problems a user can fix."""

from __future__ import annotations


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
