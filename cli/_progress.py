"""Rich progress bars on stderr for the library's ProgressCallback (stdout stays for results)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from rich.progress import (
    BarColumn,
    Progress,
    ProgressColumn,
    Task,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Column
from rich.text import Text

from cli._console import err_console
from ngsim_pipeline.progress import LABEL_WIDTH, ProgressCallback, short_label


class _Count(ProgressColumn):
    """`done/total` with thousands separators; a step out of 100 shows as a percentage."""

    def render(self, task: Task) -> Text:
        """The count of one bar."""
        if task.total is None:
            return Text(f"{task.completed:,.0f}", style="progress.download")
        if task.total == 100:
            return Text(f"{task.percentage:>3.0f}%", style="progress.percentage")
        return Text(f"{task.completed:,.0f}/{task.total:,.0f}", style="progress.download")


def step_progress_display(enabled: bool = True) -> Progress:
    """A rich Progress with counts, elapsed time, time left and a detail; silent when disabled."""
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(bar_width=20),
        _Count(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        # the detail last and cut at its end: the bar (of fixed width) keeps its place
        TextColumn(
            "{task.fields[detail]}",
            table_column=Column(max_width=LABEL_WIDTH + 8, no_wrap=True, overflow="ellipsis"),
        ),
        console=err_console,
        disable=not enabled,
        transient=False,
    )


@contextmanager
def rich_progress(enabled: bool = True) -> Iterator[ProgressCallback | None]:
    """A ProgressCallback drawing one rich bar per distinct step on stderr; None when disabled.

    Steps reported out of a total of 100 (DuckDB's query progress) show as a percentage.
    """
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
