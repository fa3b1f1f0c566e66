"""What was read: each input file's name, size, content hash and shape."""

from __future__ import annotations

from dataclasses import dataclass

from ngsim_pipeline.atomic import file_sha256
from ngsim_pipeline.errors import InputError
from ngsim_pipeline.ingest.plan import Planned
from ngsim_pipeline.sources.readers import gzip_damage


@dataclass(frozen=True)
class InputFile:
    """One file that was read: its name (no absolute path), size, content hash and shape."""

    name: str
    size: int
    sha256: str
    shape: str  # "txt" | "csv" | "combined"


def checked_sha256(item: Planned) -> str:
    """The file's hash; for a gzip file, also its stream checked (DuckDB does not check it)."""
    digest = file_sha256(item.cand.path)
    if item.shape.compression == "gzip":
        damage = gzip_damage(item.cand.path)
        if damage is not None:
            raise InputError(item.cand.shown, f"damaged gzip data ({damage})")
    return digest


def input_file(item: Planned, sha256: str) -> InputFile:
    """The record of one file read."""
    return InputFile(item.cand.name, item.cand.path.stat().st_size, sha256, item.shape.kind)
