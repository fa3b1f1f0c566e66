"""Checks on output paths, made before any work starts, so that no input is overwritten."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from ngsim_pipeline.errors import NgsimError


def _same(a: Path, b: Path) -> bool:
    """Whether two paths name one file or folder (through links, or as hard links)."""
    if a.resolve() == b.resolve():
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet)
        return False


def refuse_output_among_inputs(output: Path, inputs: Sequence[str | Path], flag: str) -> None:
    """NgsimError if `output` is one of the inputs, or a folder holding one of them."""
    for given in inputs:
        path = Path(given)
        if _same(output, path):
            raise NgsimError(f"{flag} {output} is the input {given}: choose another {flag}")
        if output.resolve() in path.resolve().parents:
            raise NgsimError(f"{flag} {output} holds the input {given}: choose another {flag}")
