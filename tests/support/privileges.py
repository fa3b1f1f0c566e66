"""Running a check as a user whom file permissions bind, also when the tests run as root.

Root reads and writes any file through two capabilities (CAP_DAC_OVERRIDE and
CAP_DAC_READ_SEARCH). Linux keeps capabilities per thread, so the calling thread can drop
them from its effective set for one check and raise them again afterwards: inside, a
file of mode 000 is unreadable even to root. Threads started inside (DuckDB's, the
hasher's) inherit the reduced set. A subprocess gets the same through `setpriv`, with the
two capabilities dropped from its bounding set (so that `access(2)` says no as well).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

_CAP_DAC_OVERRIDE = 1
_CAP_DAC_READ_SEARCH = 2
_OVERRIDES = (1 << _CAP_DAC_OVERRIDE) | (1 << _CAP_DAC_READ_SEARCH)
_CAPABILITY_VERSION_3 = 0x20080522


class _Header(ctypes.Structure):
    _fields_ = [("version", ctypes.c_uint32), ("pid", ctypes.c_int)]


class _Data(ctypes.Structure):
    _fields_ = [
        ("effective", ctypes.c_uint32),
        ("permitted", ctypes.c_uint32),
        ("inheritable", ctypes.c_uint32),
    ]


def _set_effective(libc: ctypes.CDLL, change) -> int:
    header = _Header(_CAPABILITY_VERSION_3, 0)
    data = (_Data * 2)()
    if libc.capget(ctypes.byref(header), data) != 0:
        raise OSError(ctypes.get_errno(), "capget failed")
    before = data[0].effective
    data[0].effective = change(before)
    if libc.capset(ctypes.byref(header), data) != 0:
        raise OSError(ctypes.get_errno(), "capset failed")
    return before


@contextlib.contextmanager
def without_root_override() -> Iterator[None]:
    """Inside, this thread (and threads it starts) is bound by file permissions."""
    if os.geteuid() != 0:
        yield
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        before = _set_effective(libc, lambda eff: eff & ~_OVERRIDES)
    except (OSError, AttributeError) as exc:
        pytest.skip(f"running as root and cannot drop root's file-permission override: {exc}")
    try:
        yield
    finally:
        _set_effective(libc, lambda eff: eff | (before & _OVERRIDES))


def unprivileged_command() -> list[str]:
    """Prefix that runs a command bound by file permissions (empty when not root)."""
    if os.geteuid() != 0:
        return []
    setpriv = shutil.which("setpriv")
    if setpriv is None:
        pytest.skip("running as root without `setpriv`: root would read any file")
    return [setpriv, "--bounding-set=-dac_override,-dac_read_search"]


def assert_unreadable(path: Path) -> None:
    """Check that the permission trick works here (else the test would prove nothing)."""
    with without_root_override():
        try:
            if path.is_dir():
                os.listdir(path)
            else:
                path.read_bytes()
        except PermissionError:
            return
    pytest.skip(f"{path} stays readable even without root's override (file system ignores modes)")
