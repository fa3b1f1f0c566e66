"""Tell an NGSIM file's shape from its first bytes: text, per-segment CSV or combined CSV."""

from __future__ import annotations

import csv
import gzip
import zlib
from dataclasses import dataclass
from pathlib import Path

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


def _utf16(raw: bytes) -> str | None:
    """The text of UTF-16 bytes (with a byte-order mark, or ASCII with every other byte 0)."""
    if raw[:2] in UTF16_BOMS:
        return raw.decode("utf-16", errors="replace")
    sample = raw[:4096]
    if len(sample) >= 8:
        for zeros, encoding in ((sample[1::2], "utf-16-le"), (sample[0::2], "utf-16-be")):
            if zeros.count(0) == len(zeros):
                return sample.decode(encoding, errors="replace")
    return None


def _head(path: Path, name: str) -> tuple[str, str]:
    """First bytes of the file, decompressed, as text; and the compression."""
    with path.open("rb") as fh:
        magic = fh.read(2)
    compression = "gzip" if magic == GZIP_MAGIC else "none"
    try:
        if compression == "gzip":
            with gzip.open(path, "rb") as fh:
                raw = fh.read(SNIFF_BYTES)
        else:
            with path.open("rb") as fh:
                raw = fh.read(SNIFF_BYTES)
    except (OSError, EOFError, zlib.error) as exc:
        raise InputError(name, f"not a readable gzip file ({exc})") from None
    wide = _utf16(raw)
    if wide is not None:
        _refuse_utf16(wide, name)
    text = raw.decode("utf-8", errors="replace")
    return text.removeprefix(_BOM), compression


def _refuse_utf16(text: str, name: str) -> None:
    """UTF-16 holding NGSIM rows stops the run (InputError); other UTF-16 text is no NGSIM."""
    problem = "the file is UTF-16 text, expected UTF-8: re-save it as UTF-8"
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
    if path.stat().st_size == 0:
        raise NotNgsim("the file is empty")
    text, compression = _head(path, name)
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
