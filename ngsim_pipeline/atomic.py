"""Atomic files and folders, fsync and file hashing: a kill at any moment leaves the old or the new.

The one place for these: a file is written beside its target and renamed over it; a folder
is staged beside its target and swapped in; both are flushed to disk before the rename.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import errno
import hashlib
import json
import os
import re
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from ngsim_pipeline.errors import NgsimError

_PARTIAL = ".partial-"
_RENAME_NOREPLACE = 1  # linux/fs.h
_RENAME_EXCHANGE = 2
_HASH_BLOCK = 1 << 22


def file_sha256(path: Path) -> str:
    """sha256 (hex) of a file's bytes, read in 4 MiB blocks (hashlib lets go of the GIL)."""
    digest = hashlib.sha256()
    with Path(path).open("rb") as handle:
        while block := handle.read(_HASH_BLOCK):
            digest.update(block)
    return digest.hexdigest()


def fsync_handle(handle: IO[bytes]) -> None:
    """Flush an open file's buffers and its data to disk."""
    handle.flush()
    os.fsync(handle.fileno())


def fsync_file(path: Path) -> None:
    """Flush a written file's data to disk (before a rename publishes it)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def fsync_tree(folder: Path) -> None:
    """Flush every file under `folder`, so that the rename publishes complete data after a crash."""
    for path in sorted(Path(folder).rglob("*")):
        if path.is_file():
            fsync_file(path)


@contextlib.contextmanager
def atomic_writer(path: Path) -> Iterator[IO[bytes]]:
    """A binary handle whose bytes replace `path` in one rename when the block ends cleanly.

    The bytes go to a temporary file beside `path` (same file system); it is flushed to disk,
    then renamed over `path`. On any error the temporary file is removed and `path` is untouched.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as handle:
            yield handle
            fsync_handle(handle)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Replace `path` with `data` atomically (temporary file, fsync, rename)."""
    with atomic_writer(path) as handle:
        handle.write(data)


def write_text_atomic(path: Path, text: str) -> None:
    """Replace `path` with UTF-8 `text` atomically."""
    write_bytes_atomic(path, text.encode("utf-8"))


def write_json_atomic(path: Path, value: Any) -> None:
    """Replace `path` with `value` as JSON (indent 2, sorted keys, trailing newline) atomically."""
    write_text_atomic(path, json.dumps(value, indent=2, sort_keys=True) + "\n")


def partial_dir(target: Path) -> Path:
    """A fresh staging folder beside `target` (same file system, so renames are atomic)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_partials(target)
    staged = target.parent / f".{target.name}{_PARTIAL}{os.getpid()}"
    if staged.exists():
        shutil.rmtree(staged)
    staged.mkdir()
    return staged


def remove_stale_partials(target: Path) -> None:
    """Delete staging folders left by killed builds (their process is gone)."""
    remove_dead_leftovers(
        target.parent, re.compile(rf"\.{re.escape(target.name)}{_PARTIAL}(?P<pid>\d+)")
    )


def remove_dead_leftovers(folder: Path, pattern: re.Pattern[str]) -> None:
    """Delete entries of `folder` whose name fully matches `pattern` and whose owner is dead.

    The pattern's group `pid` is the process that made the entry; an entry of a process
    that is still running (or whose pid cannot be read from the name) is left alone.
    """
    try:
        entries = list(os.scandir(folder))
    except OSError:  # an unreadable folder: nothing of ours can be in it
        return
    for entry in entries:
        match = pattern.fullmatch(entry.name)
        if match is None or _process_alive(int(match["pid"])):
            continue
        if entry.is_dir(follow_symlinks=False):
            shutil.rmtree(entry.path, ignore_errors=True)
        else:
            with contextlib.suppress(OSError):
                os.unlink(entry.path)


def _process_alive(pid: int) -> bool:
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _renameat2(a: Path, b: Path, flags: int) -> int | None:
    """renameat2(a, b, flags): 0, or the errno of its failure; None if unsupported."""
    libc_name = ctypes.util.find_library("c")
    if libc_name is None:
        return None
    libc = ctypes.CDLL(libc_name, use_errno=True)
    renameat2 = getattr(libc, "renameat2", None)
    if renameat2 is None:
        return None
    at_fdcwd = -100
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), flags) == 0:
        return 0
    code = ctypes.get_errno()
    return None if code in (errno.ENOSYS, errno.EINVAL) else code


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one step with renameat2(RENAME_EXCHANGE); False if unsupported."""
    return _renameat2(a, b, _RENAME_EXCHANGE) == 0


def _create(staged: Path, target: Path) -> None:
    """Rename `staged` to `target`, failing if `target` appeared meanwhile (even empty)."""
    if target.is_dir() and not target.is_symlink():
        with contextlib.suppress(OSError):  # an empty folder the user made: ours to fill
            target.rmdir()
    code = _renameat2(staged, target, _RENAME_NOREPLACE)
    if code is None:  # no renameat2: rename fails onto a folder that is not empty
        try:
            os.rename(staged, target)
            return
        except OSError as exc:
            code = exc.errno
    if code in (errno.EEXIST, errno.ENOTEMPTY):
        raise NgsimError(
            f"{target} was created by another process while this build ran;"
            " nothing was replaced (pass --force to replace it)"
        )
    if code:
        raise OSError(code, os.strerror(code), str(target))


def publish_dir(staged: Path, target: Path, *, replace: bool = True) -> None:
    """Move a finished folder into place, replacing an existing one atomically.

    With `replace=False` the target must not exist when the folder is moved (checked in
    the same step as the move), so that two concurrent builds cannot both publish.
    """
    if not replace:
        _create(staged, target)
        return
    if not target.exists():
        try:
            os.rename(staged, target)
            return
        except OSError as exc:
            if exc.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                raise
            # Another build published meanwhile: --force replaces it, as below.
    if _exchange(staged, target):
        remove_old(staged)  # now holds the old build
        return
    # No atomic exchange here: move the old build aside first; a kill in between
    # leaves it beside the target, named .NAME.old-PID, for the user to restore.
    old = target.parent / f".{target.name}.old-{os.getpid()}"
    os.rename(target, old)
    os.rename(staged, target)
    remove_old(old)


def remove_old(path: Path) -> None:
    """Remove the old copy after a new one is published; never raises (the new one is in place).

    Callers check beforehand that the old copy can be removed; if it still cannot (its
    modes changed meanwhile), folders are made writable once and what stays is left under
    its staging name, which the next run of the command removes.
    """
    if path.is_symlink():  # the target was a link: it was swapped, not its folder
        with contextlib.suppress(OSError):
            path.unlink()
        return

    def unlock(_fn: object, failed: str, _exc: object) -> None:
        with contextlib.suppress(OSError):
            parent = os.path.dirname(failed)
            os.chmod(parent, os.stat(parent).st_mode | 0o700)
            if os.path.isdir(failed) and not os.path.islink(failed):
                os.chmod(failed, os.stat(failed).st_mode | 0o700)
                shutil.rmtree(failed, ignore_errors=True)
            else:
                os.unlink(failed)

    with contextlib.suppress(OSError):
        shutil.rmtree(path, onerror=unlock)
    shutil.rmtree(path, ignore_errors=True)


def discard(staged: Path) -> None:
    """Remove a staging folder after a failed build."""
    with contextlib.suppress(FileNotFoundError):
        shutil.rmtree(staged)
