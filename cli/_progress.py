"""Rich progress bars on stderr for the library's ProgressCallback (stdout stays for results)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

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

from cli._console import err_console
from ngsim_pipeline.progress import LABEL_WIDTH, ProgressCallback, short_label


def step_progress_display(enabled: bool = True) -> Progress:
    """A rich Progress with counts, elapsed time, time left and a detail; silent when disabled."""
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
        console=err_console,
        disable=not enabled,
        transient=False,
    )


@contextmanager
def rich_progress(enabled: bool = True) -> Iterator[ProgressCallback | None]:
    """A ProgressCallback drawing one rich bar per distinct step on stderr; None when disabled."""
    if not enabled:
        yield None
        return
    with step_progress_display(True) as bar:
        tasks: dict[str, TaskID] = {}

        def on_progress(step: str, done: float, total: float | None, detail: str = "") -> None:
            if step not in tasks:
                tasks[step] = bar.add_task(short_label(step), total=total, detail=detail)
            bar.update(tasks[step], completed=done, total=total, detail=detail)

        yield on_progress
