"""The rich progress display of the CLI, fed by the library's progress callbacks."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Column

from ngsim_pipeline.progress import ProgressCallback

LABEL_WIDTH = 32  # a progress label longer than this is cut, so the bars keep their place
_console = Console(stderr=True)  # stdout stays for results


@contextmanager
def rich_progress(enabled: bool = True) -> Iterator[ProgressCallback | None]:
    """A callback drawing one bar per distinct `step` on stderr; None when disabled."""
    if not enabled:
        yield None
        return
    display = Progress(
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
        console=_console,
        transient=False,
    )
    bars: dict[str, TaskID] = {}

    def update(step: str, done: float, total: float | None, detail: str = "") -> None:
        if not bars:  # started at the first report: nothing shows before work begins
            display.start()
        if step not in bars:
            bars[step] = display.add_task(step, total=total, detail=detail)
        display.update(bars[step], completed=done, total=total, detail=detail)

    try:
        yield update
    finally:
        if bars:
            display.stop()
