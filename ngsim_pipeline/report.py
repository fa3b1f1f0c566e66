"""What the library has to say to a person, as plain blocks; `cli/` decides how they look.

A task's build report and an explanation are lists of blocks: lines made of parts, each
with a style name ("bold", "green", "red", "yellow", "dim" or none), and tables.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Line:
    """One printed line: parts of text, each with a style name ("" for none)."""

    parts: tuple[tuple[str, str], ...]
    highlight: bool = True  # whether a printer may colour numbers and the like

    @property
    def text(self) -> str:
        """The line without styles."""
        return "".join(text for text, _ in self.parts)


def line(text: str, style: str = "", *, highlight: bool = True) -> Line:
    """A line of one part."""
    return Line(((text, style),), highlight)


def labelled(label: str, style: str, text: str, *, highlight: bool = True) -> Line:
    """e.g. `warning: ...` with only the label styled."""
    return Line(((label, style), (text, "")), highlight)


@dataclass(frozen=True)
class Column:
    """A table column: its heading, alignment and whether it may wrap."""

    name: str
    justify: str = "left"
    no_wrap: bool = False


@dataclass(frozen=True)
class Table:
    """A table with a title, an optional caption, columns and rows of text."""

    title: str
    columns: tuple[Column, ...]
    rows: tuple[tuple[str, ...], ...]
    caption: str | None = None


Block = Line | Table


def samples_line(counts: dict[str, Any]) -> Line:
    """`samples: N (train N, val N)`, as every task's build report says it."""
    by_split = ", ".join(f"{k} {v:,}" for k, v in counts["samples_by_split"].items())
    return line(f"samples: {counts['samples']:,} ({by_split or 'none'})")
