"""Expand the inputs: files, folders and zip archives, into the files to read."""

from __future__ import annotations

import os
import shutil
import stat
import zipfile
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from ngsim_pipeline.errors import InputError
from ngsim_pipeline.sources.detect import is_zip


@dataclass(frozen=True)
class Candidate:
    """One file that may hold NGSIM rows."""

    name: str  # as recorded: a file name, `folder/…/file`, or `archive.zip:member`
    path: Path  # where it lies on disk (zip members are extracted to a temporary folder)
    folders: tuple[str, ...]  # names of the folders and archives holding it, nearest first
    in_container: bool  # found inside a folder or archive: skipped when it is no NGSIM file
    shown: str = ""  # the path as the user gave it, for messages (defaults to `name`)

    def __post_init__(self) -> None:
        if not self.shown:
            object.__setattr__(self, "shown", self.name)


def _parents(path: Path) -> tuple[str, ...]:
    return tuple(p.name for p in path.resolve().parents if p.name)


def _unreadable(shown: str, exc: OSError) -> InputError:
    return InputError(shown, f"cannot be read ({exc.strerror or exc})")


def _is_zip(path: Path, shown: str) -> bool:
    try:
        return is_zip(path)
    except OSError as exc:
        raise _unreadable(shown, exc) from None


def _expand_zip(
    archive: Path,
    name: str,
    folders: tuple[str, ...],
    scratch: Path,
    out: list[Candidate],
    shown: str,
) -> None:
    member_shown = shown
    try:
        with zipfile.ZipFile(archive) as zf:
            members = sorted((m for m in zf.infolist() if not m.is_dir()), key=lambda m: m.filename)
            if not members:
                raise InputError(shown, "the zip archive is empty")
            for member in members:
                if member.filename.startswith("__MACOSX/"):  # macOS metadata, never data
                    continue
                member_shown = f"{shown}:{member.filename}"
                target_dir = scratch / f"z{len(list(scratch.iterdir()))}"
                target_dir.mkdir()
                # Only the base name: a member path never decides where a file is written.
                target = target_dir / Path(member.filename).name
                with zf.open(member) as src, target.open("wb") as dst:
                    shutil.copyfileobj(src, dst, length=1 << 20)
                inner = tuple(reversed(Path(member.filename).parent.parts))
                member_name = f"{name}:{member.filename}"
                member_folders = (*inner, Path(name).name, *folders)
                if is_zip(target):
                    _expand_zip(target, member_name, member_folders, scratch, out, member_shown)
                else:
                    out.append(Candidate(member_name, target, member_folders, True, member_shown))
    except zlib.error as exc:
        raise InputError(
            member_shown, f"damaged compressed data in the zip archive ({exc})"
        ) from None
    except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, OSError) as exc:
        raise InputError(shown, f"not a readable zip archive ({exc})") from None


def _walk(folder: Path, seen: set[tuple[int, int]]) -> Iterator[Path]:
    """Every file under `folder`, sorted by path; an unreadable entry stops with its path.

    Links to folders are followed once each (a loop of links is read once, not forever).
    """
    try:
        entries = sorted(os.scandir(folder), key=lambda e: e.name)
    except OSError as exc:
        raise _unreadable(str(folder), exc) from None
    for entry in entries:
        path = Path(entry.path)
        try:
            info = path.stat()
        except OSError as exc:
            raise _unreadable(str(path), exc) from None
        if stat.S_ISDIR(info.st_mode):
            if (info.st_dev, info.st_ino) not in seen:
                seen.add((info.st_dev, info.st_ino))
                yield from _walk(path, seen)
        elif stat.S_ISREG(info.st_mode):
            yield path
        else:
            raise InputError(str(path), "not a regular file or folder (a pipe, socket or device)")


def expand(inputs: Sequence[str | Path], scratch: Path) -> list[Candidate]:
    """Every file named by ``inputs``, in order; folders sorted by path, archives by member."""
    out: list[Candidate] = []
    for given in inputs:
        path = Path(given)
        if not path.exists():
            raise InputError(str(given), "no such file or folder")
        if path.is_dir():
            base = path.resolve().name or str(path)
            root = path.stat()
            for file in _walk(path, {(root.st_dev, root.st_ino)}):
                rel = file.relative_to(path).as_posix()
                name = f"{base}/{rel}"
                folders = _parents(file)
                if _is_zip(file, str(file)):
                    _expand_zip(file, name, folders, scratch, out, str(file))
                else:
                    out.append(Candidate(name, file, folders, True, str(file)))
        elif not path.is_file():
            raise InputError(str(given), "not a regular file or folder (a pipe, socket or device)")
        elif _is_zip(path, str(given)):
            _expand_zip(path, path.name, _parents(path), scratch, out, str(given))
        else:
            out.append(Candidate(path.name, path, _parents(path), False, str(given)))
    return out
