"""Prints the library's report blocks (lines and tables) with rich."""

from __future__ import annotations

from collections.abc import Iterable

from rich.markup import escape
from rich.table import Table as RichTable

from cli._console import console
from ngsim_pipeline.report import Block, Line, Table


def _markup(line: Line) -> str:
    return "".join(
        f"[{style}]{escape(text)}[/]" if style else escape(text) for text, style in line.parts
    )


def _table(table: Table) -> RichTable:
    out = RichTable(title=table.title, caption=table.caption)
    for column in table.columns:
        if column.no_wrap:
            out.add_column(column.name, justify=column.justify, no_wrap=True)  # type: ignore[arg-type]
        else:
            out.add_column(column.name, justify=column.justify)  # type: ignore[arg-type]
    for row in table.rows:
        out.add_row(*row)
    return out


def print_blocks(blocks: Iterable[Block]) -> None:
    """Each block on the console: a line with its styles, a table as a rich table."""
    for block in blocks:
        if isinstance(block, Table):
            console.print(_table(block))
        else:
            console.print(_markup(block), highlight=block.highlight)
