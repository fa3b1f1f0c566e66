"""Expand the inputs: files, folders and zip archives, into the files to read."""

from __future__ import annotations

import shutil
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ngsim_pipeline.errors import InputError
from ngsim_pipeline.sources.detect import is_zip


@dataclass(frozen=True)
class Candidate:
    """One file that may hold NGSIM rows."""

    name: str  # as reported: a file name, `folder/…/file`, or `archive.zip:member`
    path: Path  # where it lies on disk (zip members are extracted to a temporary folder)
    folders: tuple[str, ...]  # names of the folders and archives holding it, nearest first
    in_container: bool  # found inside a folder or archive: skipped when it is no NGSIM file


def _parents(path: Path) -> tuple[str, ...]:
    return tuple(p.name for p in path.resolve().parents if p.name)


def _expand_zip(
    archive: Path, name: str, folders: tuple[str, ...], scratch: Path, out: list[Candidate]
) -> None:
    try:
        with zipfile.ZipFile(archive) as zf:
            members = sorted((m for m in zf.infolist() if not m.is_dir()), key=lambda m: m.filename)
            for member in members:
                if member.filename.startswith("__MACOSX/"):  # macOS metadata, never data
                    continue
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
                    _expand_zip(target, member_name, member_folders, scratch, out)
                else:
                    out.append(Candidate(member_name, target, member_folders, True))
    except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, OSError) as exc:
        raise InputError(name, f"not a readable zip archive ({exc})") from None


def expand(inputs: Sequence[str | Path], scratch: Path) -> list[Candidate]:
    """Every file named by ``inputs``, in order; folders sorted by path, archives by member."""
    out: list[Candidate] = []
    for given in inputs:
        path = Path(given)
        if not path.exists():
            raise InputError(str(given), "no such file or folder")
        if path.is_dir():
            base = path.resolve().name or str(path)
            for file in sorted(p for p in path.rglob("*") if p.is_file()):
                name = f"{base}/{file.relative_to(path).as_posix()}"
                folders = _parents(file)
                if is_zip(file):
                    _expand_zip(file, name, folders, scratch, out)
                else:
                    out.append(Candidate(name, file, folders, True))
        elif is_zip(path):
            _expand_zip(path, path.name, _parents(path), scratch, out)
        else:
            out.append(Candidate(path.name, path, _parents(path), False))
    return out
