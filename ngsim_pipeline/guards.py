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


#: Check with the effective ids and capabilities (those a removal runs with) where possible.
_EFFECTIVE = os.access in os.supports_effective_ids


def read_only_in(folder: Path) -> Path | None:
    """The first folder in `folder` (itself included) whose entries this process cannot remove.

    Replacing a folder removes the old copy after the new one is published: checked first,
    so that a read-only old copy refuses the command before anything changes.
    """
    for root, dirs, _ in os.walk(folder):
        if not os.access(root, os.W_OK | os.X_OK, effective_ids=_EFFECTIVE):
            return Path(root)
        dirs[:] = [d for d in dirs if not os.path.islink(os.path.join(root, d))]
    return None


def check_target(out_dir: Path, force: bool, marker: str, kind: str, flag: str = "--out") -> None:
    """Refuse an output folder that holds anything but an earlier output of the same kind
    (recognised by its `marker` file), one without --force, and one that cannot be replaced.

    `kind` names the output with its article ("a build", "an export").
    """
    if not out_dir.exists():
        return
    if not out_dir.is_dir():
        raise NgsimError(f"{out_dir} exists and is not a folder")
    try:
        empty = not any(out_dir.iterdir())
    except OSError as exc:
        raise NgsimError(f"{flag} {out_dir}: cannot be read ({exc.strerror or exc})") from None
    if empty:
        return
    noun = kind.split(" ", 1)[-1]
    if not (out_dir / marker).exists():
        raise NgsimError(
            f"{out_dir} exists and holds files that are not an ngsim {noun}; "
            f"choose another {flag} (--force only replaces an earlier {noun})"
        )
    if not force:
        raise NgsimError(f"{out_dir} already holds {kind}; pass --force to replace it")
    locked = read_only_in(out_dir)
    if locked is not None:
        raise NgsimError(
            f"{flag} {out_dir}: cannot replace it, {locked} is read-only; make it writable"
            f" or choose another {flag} (nothing was changed)"
        )


def check_replaceable_file(path: Path, flag: str) -> None:
    """Refuse an output file that is read-only: checked before any work, so that the old file
    is kept (a rename would replace a file its owner marked as not to be changed)."""
    if path.is_file() and not os.access(path, os.W_OK, effective_ids=_EFFECTIVE):
        raise NgsimError(
            f"{flag} {path} is read-only; make it writable or choose another {flag}"
            " (nothing was changed)"
        )


def check_writable_folder(folder: Path, flag: str) -> None:
    """Refuse an output folder (or its nearest existing parent) that cannot be written in."""
    here = folder
    while not here.exists() and here != here.parent:
        here = here.parent
    if here.is_dir() and not os.access(here, os.W_OK | os.X_OK, effective_ids=_EFFECTIVE):
        raise NgsimError(
            f"{flag} {folder}: cannot write in {here}, it is read-only; make it writable"
            f" or choose another {flag} (nothing was changed)"
        )
