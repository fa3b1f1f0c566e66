"""Progress display for long library work, on stderr so stdout stays for results."""

from __future__ import annotations

from typing import Protocol

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Column


class ProgressCallback(Protocol):
    """How library work reports progress: `done` of `total` (None: unknown) in `step`."""

    def __call__(self, step: str, done: float, total: float | None, detail: str = "") -> None:
        """Report that `step` has reached `done` of `total`."""
        ...


progress_console = Console(stderr=True)
LABEL_WIDTH = 32  # a progress label longer than this is cut, so the bars keep their place


def short_label(text: str, width: int = LABEL_WIDTH) -> str:
    """`text` cut to `width` characters, keeping its end (a file name's telling part)."""
    return text if len(text) <= width else "…" + text[-(width - 1) :]


def step_progress(enabled: bool = True) -> Progress:
    """A rich Progress with counts, elapsed time and time left; silent when disabled."""
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        # a detail of fixed width, cut at its end, so the bar keeps its width and place
        TextColumn(
            "{task.fields[detail]}",
            table_column=Column(width=LABEL_WIDTH + 8, no_wrap=True, overflow="ellipsis"),
        ),
        console=progress_console,
        disable=not enabled,
        transient=False,
    )
