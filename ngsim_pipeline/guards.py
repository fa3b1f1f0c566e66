"""Checks on the paths of a run, made before any work starts, so that no input is overwritten."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from ngsim_pipeline.errors import InputError, NgsimError


def _same(a: Path, b: Path) -> bool:
    """Whether two paths name one file or folder (through links, or as hard links)."""
    if a.resolve() == b.resolve():
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet)
        return False


def _stat(path: Path) -> os.stat_result | None:
    """`os.stat` of a path, None if it does not exist; OSError if it cannot be looked at."""
    try:
        return path.stat()
    except (FileNotFoundError, NotADirectoryError):
        return None


def check_paths(output: Path, inputs: Sequence[str | Path], flag: str) -> None:
    """Refuse an output that is one of the inputs (or holds one), and paths that cannot be
    looked at (in a folder without the right to read it)."""
    for given in inputs:
        try:
            _stat(Path(given))
        except OSError as exc:
            raise InputError(str(given), f"cannot be read ({exc.strerror or exc})") from None
    try:
        _stat(output)
    except OSError as exc:
        raise NgsimError(f"{flag} {output}: cannot be looked at ({exc.strerror or exc})") from None
    for given in inputs:
        path = Path(given)
        if _same(output, path):
            raise NgsimError(f"{flag} {output} is the input {given}: choose another {flag}")
        if output.resolve() in path.resolve().parents:
            raise NgsimError(f"{flag} {output} holds the input {given}: choose another {flag}")
