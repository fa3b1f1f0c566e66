"""Where a data row lies in its file: its physical line, for messages that name it.

DuckDB counts records, not lines, and reports few positions; Python reads the file only
when a row is bad, to name that row's line.
"""

from __future__ import annotations

import csv
import gzip
import zlib
from collections.abc import Iterator
from pathlib import Path

from ngsim_pipeline.errors import InputError
from ngsim_pipeline.sources.detect import Shape


def lines_of(path: Path, shape: Shape) -> Iterator[bytes]:
    """The file's physical lines (decompressed), line breaks kept."""
    opener = gzip.open if shape.compression == "gzip" else open
    with opener(path, "rb") as fh:
        yield from fh


def line_at_byte(path: Path, shape: Shape, offset: int) -> int:
    """1-based number of the physical line that starts at byte ``offset`` (decompressed)."""
    ended = 0  # lines that end at or before the offset (DuckDB may point just past a start)
    read = 0
    for raw in lines_of(path, shape):
        read += len(raw)
        if read > offset:
            break
        ended += 1
    return ended + 1


def _csv_record(path: Path, shape: Shape, index: int) -> tuple[int, str, bool]:
    """Like ``physical_line`` for a CSV, whose quoted fields may hold line breaks."""
    numbered = (
        (n, raw.decode("utf-8", errors="replace"))
        for n, raw in enumerate(lines_of(path, shape), start=1)
    )
    consumed: list[tuple[int, str]] = []

    def feed() -> Iterator[str]:
        for number, text in numbered:
            consumed.append((number, text))
            yield text

    reader = csv.reader(feed())
    seen = -2  # the header is record -1
    found: tuple[int, str] | None = None
    for record in reader:
        lines, consumed[:] = list(consumed), []
        if not record:  # an empty line: the reader skips it too
            continue
        if found is not None:
            return (*found, False)
        seen += 1
        if seen == index:
            text = "".join(t for _, t in lines).removeprefix("\ufeff").rstrip("\r\n")
            found = (lines[0][0], text)
    if found is None:  # cannot happen unless the file changed while being read
        return (0, "", True)
    return (*found, True)


def physical_line(path: Path, shape: Shape, index: int) -> tuple[int, str, bool]:
    """1-based line number and text of data row ``index`` (0-based), and whether it is last.

    Mirrors what the readers skip: the header line, and blank lines. A CSV row is a
    record, which starts on the line returned and may span several.
    """
    if shape.kind != "txt":
        return _csv_record(path, shape, index)
    seen = -1
    found: tuple[int, str] | None = None
    for number, raw in enumerate(lines_of(path, shape), start=1):
        if found is not None:
            if raw.strip():
                return (*found, False)
            continue
        if shape.kind != "txt" and number == 1:
            continue
        if not raw.strip():
            continue
        seen += 1
        if seen == index:
            text = raw.decode("utf-8", errors="replace").removeprefix("\ufeff")
            found = (number, text.rstrip("\r\n"))
    if found is None:  # cannot happen unless the file changed while being read
        return (0, "", True)
    return (*found, True)


def raise_mixed_endings(path: Path, name: str, shape: Shape) -> None:
    """Name the first line that ends otherwise (LF, CRLF) than the line before it.

    A file that cannot be read to its end (damaged gzip) is left to the caller's message.
    """
    before = None
    try:
        for number, raw in enumerate(lines_of(path, shape), start=1):
            if not raw.endswith(b"\n"):  # the last line, without a line break
                return
            ending = "CRLF" if raw.endswith(b"\r\n") else "LF"
            if before is not None and ending != before:
                raise InputError(
                    name,
                    f"the line ends with {ending}, the lines before it with {before}: one file"
                    " mixes line endings; convert it to one (e.g. with dos2unix)",
                    line=number,
                )
            before = ending
    except (OSError, EOFError, zlib.error):
        return
