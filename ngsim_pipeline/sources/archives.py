"""Expand the inputs: files, folders and zip archives, into the files to read.

A zip is read as a stream. Each member's first bytes are sniffed (``detect_stream``) before
anything is written, so a member that is no NGSIM file (a PDF, a photo) is skipped without
being extracted; an encrypted member is refused. A member that is an NGSIM file, or another
zip, is then extracted to the scratch folder under two limits that stop a zip bomb:

* ``max_extract_bytes``: the bytes extracted from all the inputs of one run together;
* ``max_ratio``: how many times a member may expand (checked from the archive's directory,
  for members above ``RATIO_FLOOR_BYTES``: a small file of blanks may expand a thousand-fold
  harmlessly).

They are safety limits, not build rules: they never change what a build holds, only whether
it is attempted, so they are not ``BuildParams`` fields and are not in the manifest. The
defaults fit NGSIM's largest files with room to spare (the combined CSV is about 1.5 GB; its
text, and the per-segment files, compress 3 to 10-fold). ``ZipLimits`` is the parameter of
``expand``; where the caller gives none, the environment variables named in ``ENV_*`` raise
or lower them, and a refusal says which one to set. (A little over 300 lines: the stream
sniffing, the limits and the member naming are one walk over a zip and read best together.)
"""

from __future__ import annotations

import os
import stat
import zipfile
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from ngsim_pipeline.errors import (
    InputError,
    NgsimError,
    NoSpaceError,
    is_no_space,
    no_space_message,
)
from ngsim_pipeline.sources.detect import (
    EMPTY_ZIP_MAGIC,
    ZIP_MAGIC,
    NotNgsim,
    detect_stream,
    is_zip,
)

MAX_EXTRACT_BYTES = 64 * 2**30  # 64 GiB: some forty times NGSIM's largest file
MAX_RATIO = 100.0  # deflate's own limit is about 1,032-fold; NGSIM's text stays below 10
RATIO_FLOOR_BYTES = 2**20
ENV_MAX_EXTRACT_BYTES = "NGSIM_ZIP_MAX_EXTRACT_BYTES"
ENV_MAX_RATIO = "NGSIM_ZIP_MAX_RATIO"
_ENCRYPTED = 0x1  # general-purpose flag bit 0 of a zip entry
_CHUNK = 1 << 20


@dataclass(frozen=True)
class ZipLimits:
    """How much extracting zip members may write, in all and per member's expansion."""

    max_extract_bytes: int = MAX_EXTRACT_BYTES
    max_ratio: float = MAX_RATIO

    @classmethod
    def from_env(cls) -> ZipLimits:
        """The defaults, or what ``NGSIM_ZIP_MAX_EXTRACT_BYTES`` / ``NGSIM_ZIP_MAX_RATIO`` say."""
        values: dict[str, float] = {}
        for field, env, kind in (
            ("max_extract_bytes", ENV_MAX_EXTRACT_BYTES, int),
            ("max_ratio", ENV_MAX_RATIO, float),
        ):
            text = os.environ.get(env)
            if text is None:
                continue
            try:
                value = kind(text)
            except ValueError:
                value = -1
            if not value > 0 or value == float("inf"):
                raise NgsimError(f"{env}={text}: expected a positive {kind.__name__}")
            values[field] = value
        return cls(**values)


@dataclass(frozen=True)
class Candidate:
    """One file that may hold NGSIM rows."""

    name: str  # as recorded: a file name, `folder/…/file`, or `archive.zip:member`
    path: Path  # where it lies on disk (zip members are extracted to a temporary folder)
    folders: tuple[str, ...]  # names of the folders and archives holding it, nearest first
    in_container: bool  # found inside a folder or archive: skipped when it is no NGSIM file
    shown: str = ""  # the path as the user gave it, for messages (defaults to `name`)
    # Why it is skipped, for a zip member whose first bytes are no NGSIM file: never
    # extracted, its `path` is the archive that holds it.
    skip: str | None = None

    def __post_init__(self) -> None:
        if not self.shown:
            object.__setattr__(self, "shown", self.name)


class _Scratch:
    """The scratch folder members are extracted to, and the bytes extracted so far."""

    def __init__(self, folder: Path, limits: ZipLimits) -> None:
        self.folder = folder
        self.limits = limits
        self.made = 0  # files extracted
        self.written = 0

    def extract(self, zf: zipfile.ZipFile, member: zipfile.ZipInfo, shown: str) -> Path:
        """Write one member to a file of its own; refuse it over the limits."""
        size, packed = member.file_size, member.compress_size
        if size > RATIO_FLOOR_BYTES and size > self.limits.max_ratio * max(packed, 1):
            raise InputError(
                shown,
                f"expands {size / max(packed, 1):,.0f}-fold ({packed:,} to {size:,} bytes),"
                f" over the limit of {self.limits.max_ratio:g}-fold for a zip member"
                f" (a zip bomb?); {ENV_MAX_RATIO} sets the limit",
            )
        self._check_total(self.written + size, shown)
        # Files side by side, told apart by a counter: no folder per member (removing
        # thousands of folders costs seconds), no listing (that made the cost quadratic).
        # Only the base name: a member path never decides where a file is written.
        base = Path(member.filename).name[-200:] or "member"  # within a name's 255 bytes
        target = self.folder / f"{self.made}-{base}"
        self.made += 1
        try:
            dst = target.open("xb")
        except OSError as exc:
            raise self._cannot_write(shown, exc, size) from None
        with dst, zf.open(member) as src:
            while chunk := src.read(_CHUNK):
                # The directory's size bounds what zipfile gives; counted all the same.
                self._check_total(self.written + len(chunk), shown)
                try:
                    dst.write(chunk)
                except OSError as exc:
                    raise self._cannot_write(shown, exc, size) from None
                self.written += len(chunk)
        return target

    def _check_total(self, total: int, shown: str) -> None:
        limit = self.limits.max_extract_bytes
        if total > limit:
            raise InputError(
                shown,
                f"extracting it brings the bytes taken out of zip archives to {total:,},"
                f" over the limit of {limit:,}; {ENV_MAX_EXTRACT_BYTES} sets the limit",
            )

    def _cannot_write(self, shown: str, exc: OSError, size: int) -> NgsimError:
        if is_no_space(exc):  # the scratch disk is full, not the archive damaged
            return NoSpaceError(
                no_space_message(
                    self.folder,
                    size,
                    f"{shown} could not be extracted; free space there or point TMPDIR at a"
                    " folder with room",
                )
            )
        return NgsimError(
            f"{shown}: cannot extract it to the temporary folder {self.folder}"
            f" ({exc.strerror or exc}; the member is {size:,} bytes): free space there"
            " or point TMPDIR at a folder with room"
        )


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
    scratch: _Scratch,
    out: list[Candidate],
    shown: str,
) -> None:
    try:
        zf = zipfile.ZipFile(archive)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, OSError) as exc:
        raise InputError(shown, f"not a readable zip archive ({exc})") from None
    with zf:
        members = sorted((m for m in zf.infolist() if not m.is_dir()), key=lambda m: m.filename)
        if not members:
            raise InputError(shown, "the zip archive is empty")
        for member in members:
            if member.filename.startswith("__MACOSX/"):  # macOS metadata, never data
                continue
            member_shown = f"{shown}:{member.filename}"
            try:
                _expand_member(zf, member, name, folders, scratch, out, member_shown)
            except zlib.error as exc:
                raise InputError(
                    member_shown, f"damaged compressed data in the zip archive ({exc})"
                ) from None
            except NotImplementedError as exc:  # a compression method zipfile cannot read
                raise InputError(
                    member_shown, f"cannot be read ({exc}): re-zip it with deflate"
                ) from None
            except (zipfile.BadZipFile, EOFError, OSError) as exc:
                raise InputError(member_shown, f"damaged zip archive member ({exc})") from None


def _expand_member(
    zf: zipfile.ZipFile,
    member: zipfile.ZipInfo,
    name: str,
    folders: tuple[str, ...],
    scratch: _Scratch,
    out: list[Candidate],
    member_shown: str,
) -> None:
    """Sniff one member from its stream; extract it only if it is NGSIM data or a zip."""
    if member.flag_bits & _ENCRYPTED:
        raise InputError(
            member_shown,
            "the member is encrypted (a password-protected zip): extract it with its"
            " password, then give the extracted files",
        )
    inner = tuple(reversed(Path(member.filename).parent.parts))
    member_name = f"{name}:{member.filename}"
    member_folders = (*inner, Path(name).name, *folders)
    with zf.open(member) as fh:
        nested = fh.read(4) in (ZIP_MAGIC, EMPTY_ZIP_MAGIC)
    if not nested:
        try:
            detect_stream(lambda: zf.open(member), member.file_size, member_shown)
        except NotNgsim as exc:
            archive = Path(str(zf.filename))
            out.append(
                Candidate(member_name, archive, member_folders, True, member_shown, skip=str(exc))
            )
            return
    target = scratch.extract(zf, member, member_shown)
    if nested:
        _expand_zip(target, member_name, member_folders, scratch, out, member_shown)
    else:
        out.append(Candidate(member_name, target, member_folders, True, member_shown))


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


def _given_before(path: Path, shown: str, seen: dict[tuple[int, int], str]) -> str | None:
    """Where this file (or a link to it) was given before, else None (and it is now seen)."""
    try:
        info = path.stat()
    except OSError as exc:
        raise _unreadable(shown, exc) from None
    key = (info.st_dev, info.st_ino)
    if key in seen:
        return seen[key]
    seen[key] = shown
    return None


def expand(
    inputs: Sequence[str | Path], scratch: Path, limits: ZipLimits | None = None
) -> list[Candidate]:
    """Every file named by ``inputs``, in order; folders sorted by path, archives by member.

    Zip members are extracted to ``scratch`` under ``limits`` (default: ``ZipLimits.from_env``).
    A file given twice (itself, through a link, or inside a folder given too) is read once:
    the second time it is a skipped candidate that says so.
    """
    extractor = _Scratch(scratch, limits if limits is not None else ZipLimits.from_env())
    out: list[Candidate] = []
    seen: dict[tuple[int, int], str] = {}

    def add(file: Path, name: str, folders: tuple[str, ...], in_folder: bool, shown: str) -> None:
        first = _given_before(file, shown, seen)
        if first is not None:
            why = f"the same file as {first}, given twice: read once"
            out.append(Candidate(name, file, folders, in_folder, shown, skip=why))
        elif _is_zip(file, shown):
            _expand_zip(file, name, folders, extractor, out, shown)
        else:
            out.append(Candidate(name, file, folders, in_folder, shown))

    for given in inputs:
        path = Path(given)
        if not path.exists():
            raise InputError(str(given), "no such file or folder")
        if path.is_dir():
            base = path.resolve().name or str(path)
            root = path.stat()
            for file in _walk(path, {(root.st_dev, root.st_ino)}):
                rel = file.relative_to(path).as_posix()
                add(file, f"{base}/{rel}", _parents(file), True, str(file))
        elif not path.is_file():
            raise InputError(str(given), "not a regular file or folder (a pipe, socket or device)")
        else:
            add(path, path.name, _parents(path), False, str(given))
    return out
