"""Tell an NGSIM file's shape from its first bytes: text, per-segment CSV or combined CSV.

The bytes come from a file, or straight from a zip member's stream (nothing extracted).
"""

from __future__ import annotations

import csv
import gzip
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from ngsim_pipeline.columns import COLUMNS
from ngsim_pipeline.errors import InputError

# Ids and counts: a negative value is a data error, not a value.
NON_NEGATIVE = ("vehicle_id", "frame_id", "total_frames", "lane_id", "preceding", "following")

# Header spellings (lower case) of the per-segment CSV and the combined CSV.
ALIASES = {
    "preceeding": "preceding",
    "space_hdwy": "space_headway",
    "time_hdwy": "time_headway",
}
TEXT_FIELDS = len(COLUMNS)
SNIFF_BYTES = 64 * 1024
GZIP_MAGIC = b"\x1f\x8b"
ZIP_MAGIC = b"PK\x03\x04"
EMPTY_ZIP_MAGIC = b"PK\x05\x06"  # an archive with no members: only its end record
UTF16_BOMS = (b"\xff\xfe", b"\xfe\xff")
UTF32_BOMS = (b"\xff\xfe\x00\x00", b"\x00\x00\xfe\xff")  # tested first: FF FE starts both
_BOM = "\ufeff"


@dataclass(frozen=True)
class Shape:
    """What a file holds and how to read it."""

    kind: str  # "txt" | "csv" | "combined"
    compression: str  # "none" | "gzip"
    # For CSV: the header's names, in file order; ``mapping[i]`` is the canonical name of
    # column i or None for a column the tracks do not keep (O_Zone, ... in the combined CSV).
    header: tuple[str, ...] = ()
    mapping: tuple[str | None, ...] = ()
    has_tabs: bool = False


class NotNgsim(Exception):
    """The file is no NGSIM shape; the message says why (skipped inside folders)."""


def canonical_name(header_name: str) -> str:
    """Canonical snake_case name of a header column (case-insensitive, NGSIM's spellings)."""
    low = header_name.strip().strip('"').strip().lower()
    return ALIASES.get(low, low)


def is_zip(path: Path) -> bool:
    """True when the file starts like a zip archive."""
    with path.open("rb") as fh:
        return fh.read(4) in (ZIP_MAGIC, EMPTY_ZIP_MAGIC)


def _wide(raw: bytes) -> tuple[str, str] | None:
    """(encoding name, text) of UTF-32 or UTF-16 bytes (a byte-order mark, or ASCII with
    the other bytes of each character 0), else None. UTF-32 is told first: its bytes
    also have every other byte 0, and its little-endian mark begins with UTF-16's."""
    if raw[:4] in UTF32_BOMS:
        return "UTF-32", raw[: len(raw) // 4 * 4].decode("utf-32", errors="replace")
    if raw[:2] in UTF16_BOMS:
        return "UTF-16", raw[: len(raw) // 2 * 2].decode("utf-16", errors="replace")
    sample = raw[:4096]
    if len(sample) >= 16:
        n = len(sample) // 4 * 4
        for text_at, encoding in ((0, "utf-32-le"), (3, "utf-32-be")):
            zeros = [sample[i:n:4] for i in range(4) if i != text_at]
            if all(z.count(0) == len(z) for z in zeros):
                return "UTF-32", sample[:n].decode(encoding, errors="replace")
    if len(sample) >= 8:
        for zeros, encoding in ((sample[1::2], "utf-16-le"), (sample[0::2], "utf-16-be")):
            if zeros.count(0) == len(zeros):
                return "UTF-16", sample[: len(sample) // 2 * 2].decode(encoding, errors="replace")
    return None


def _head(open_bytes: Callable[[], BinaryIO], name: str) -> tuple[str, str]:
    """First bytes of the stream, decompressed, as text; and the compression."""
    with open_bytes() as fh:
        magic = fh.read(2)
    compression = "gzip" if magic == GZIP_MAGIC else "none"
    with open_bytes() as fh:
        if compression == "gzip":
            try:
                with gzip.GzipFile(fileobj=fh, mode="rb") as gz:
                    raw = gz.read(SNIFF_BYTES)
            except (OSError, EOFError, zlib.error) as exc:
                raise InputError(name, f"not a readable gzip file ({exc})") from None
        else:
            raw = fh.read(SNIFF_BYTES)
    wide = _wide(raw)
    if wide is not None:
        _refuse_wide(*wide, name)
    text = raw.decode("utf-8", errors="replace")
    return text.removeprefix(_BOM), compression


def _refuse_wide(encoding: str, text: str, name: str) -> None:
    """UTF-16/32 holding NGSIM rows stops the run (InputError); other such text is no NGSIM."""
    problem = f"the file is {encoding} text, expected UTF-8: re-save it as UTF-8"
    line = _first_line(text.removeprefix(_BOM)) or ""
    tokens = line.split()
    looks_ngsim = "vehicle_id" in line.lower() or (
        len(tokens) == TEXT_FIELDS and all(_is_number(t) for t in tokens)
    )
    if looks_ngsim:
        raise InputError(name, problem)
    raise NotNgsim(problem)


def _first_line(text: str) -> str | None:
    for line in text.splitlines():
        if line.strip():
            return line
    return None


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def detect(path: Path, name: str) -> Shape:
    """Shape of one (possibly gzipped) file; NotNgsim if it is none of the three."""
    return detect_stream(lambda: path.open("rb"), path.stat().st_size, name)


def detect_stream(open_bytes: Callable[[], BinaryIO], size: int, name: str) -> Shape:
    """Shape of the bytes that ``open_bytes()`` reads (a file or a zip member) of ``size``."""
    if size == 0:
        raise NotNgsim("the file is empty")
    text, compression = _head(open_bytes, name)
    if "\x00" in text[:4096] and compression == "none":
        raise NotNgsim("binary file")
    line = _first_line(text)
    if line is None:
        raise NotNgsim("the file is empty" if not text else "the file holds only blank lines")
    tokens = line.split()
    if tokens and all(_is_number(t) for t in tokens):
        if len(tokens) != TEXT_FIELDS:
            extra = (
                " (24 columns: the Lankershim/Peachtree raw text, read their combined CSV)"
                if len(tokens) == 24
                else ""
            )
            raise NotNgsim(
                f"line 1 has {len(tokens)} whitespace-separated numbers, expected"
                f" {TEXT_FIELDS}{extra}"
            )
        return Shape("txt", compression, has_tabs="\t" in text)
    if "," in line and all(_is_number(t.strip().strip('"')) for t in line.split(",")):
        raise NotNgsim(
            "line 1 is comma-separated numbers without a header: a CSV needs the header line,"
            " the text shape is whitespace-separated"
        )
    header = next(csv.reader([line]))
    names = [canonical_name(h) for h in header]
    if "vehicle_id" not in names or "frame_id" not in names:
        for sep in (";", "\t", "|"):
            if sep in line and "vehicle_id" in (canonical_name(h) for h in line.split(sep)):
                raise InputError(name, f"columns are separated by {sep!r}, expected ','", line=1)
        raise NotNgsim(
            "line 1 is neither an NGSIM CSV header (Vehicle_ID,Frame_ID,...) nor"
            f" {TEXT_FIELDS} whitespace-separated numbers"
        )
    wanted = set(COLUMNS)
    seen: dict[str, str] = {}
    mapping: list[str | None] = []
    for raw, canon in zip(header, names, strict=True):
        if canon in wanted or canon == "location":
            if canon in seen:
                raise InputError(
                    name, f"columns {seen[canon]!r} and {raw!r} are both {canon}", line=1
                )
            seen[canon] = raw
            mapping.append(canon)
        else:
            mapping.append(None)
    missing = [c for c in COLUMNS if c not in seen]
    if missing:
        spell = {v: k for k, v in ALIASES.items()}
        expected = ", ".join(f"{c} (or {spell[c]})" if c in spell else c for c in missing)
        raise InputError(name, f"header lacks column(s) {expected}", line=1)
    kind = "combined" if "location" in seen else "csv"
    return Shape(kind, compression, header=tuple(h.strip() for h in header), mapping=tuple(mapping))
