"""Progress of long library work, reported through a plain callback (the CLI draws it)."""

from __future__ import annotations

from typing import Protocol

LABEL_WIDTH = 32  # a progress label longer than this is cut, so the bars keep their place


class ProgressCallback(Protocol):
    """Told how far one named step is: `done` of `total` (None: unknown), and a short detail."""

    def __call__(self, step: str, done: float, total: float | None, detail: str = "") -> None: ...


def short_label(text: str, width: int = LABEL_WIDTH) -> str:
    """`text` cut to `width` characters, keeping its end (a file name's telling part)."""
    return text if len(text) <= width else "…" + text[-(width - 1) :]
