"""Progress of long library work, reported through a plain callback (the CLI draws it)."""

from __future__ import annotations

from typing import Any, Protocol

LABEL_WIDTH = 32  # a progress label longer than this is cut, so the bars keep their place


class ProgressCallback(Protocol):
    """Told how far one named step is: `done` of `total` (None: unknown), and a short detail."""

    def __call__(self, step: str, done: float, total: float | None, detail: str = "") -> None: ...


def short_label(text: str, width: int = LABEL_WIDTH) -> str:
    """`text` cut to `width` characters, keeping its end (a file name's telling part)."""
    return text if len(text) <= width else "…" + text[-(width - 1) :]


def step_progress(enabled: bool = True) -> Any:
    """Transitional: build.py's rich display until its build() reports through a ProgressCallback.

    Kept (rich imported lazily) only so that this module's callback API can land before
    build.py moves to it; delete it then: the display is cli/_progress.py's `rich_progress`.
    """
    from cli._progress import step_progress_display  # noqa: PLC0415 (transitional)

    return step_progress_display(enabled)
