"""Publishing a folder so that a kill at any moment leaves the old one or the new one."""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import shutil
from pathlib import Path

_PARTIAL = ".partial-"
_RENAME_EXCHANGE = 2  # linux/fs.h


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
    for leftover in target.parent.glob(f".{target.name}{_PARTIAL}*"):
        pid = leftover.name.rsplit("-", 1)[-1]
        if pid.isdigit() and not _process_alive(int(pid)):
            shutil.rmtree(leftover, ignore_errors=True)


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


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one step with renameat2(RENAME_EXCHANGE); False if unsupported."""
    libc_name = ctypes.util.find_library("c")
    if libc_name is None:
        return False
    libc = ctypes.CDLL(libc_name, use_errno=True)
    renameat2 = getattr(libc, "renameat2", None)
    if renameat2 is None:
        return False
    at_fdcwd = -100
    result = renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), _RENAME_EXCHANGE)
    return result == 0


def publish_dir(staged: Path, target: Path) -> None:
    """Move a finished folder into place, replacing an existing one atomically."""
    if not target.exists():
        os.rename(staged, target)
        return
    if _exchange(staged, target):
        shutil.rmtree(staged)  # now holds the old build
        return
    # No atomic exchange here: move the old build aside first; a kill in between
    # leaves it beside the target, named .NAME.old-PID, for the user to restore.
    old = target.parent / f".{target.name}.old-{os.getpid()}"
    os.rename(target, old)
    os.rename(staged, target)
    shutil.rmtree(old)


def discard(staged: Path) -> None:
    """Remove a staging folder after a failed build."""
    with contextlib.suppress(FileNotFoundError):
        shutil.rmtree(staged)
