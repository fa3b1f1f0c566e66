"""Checkpoint files (``best.pt``, ``last.pt``) that carry the digest of what they hold.

:func:`save_checkpoint` adds a ``digest`` key: the sha256 of everything else in the file,
tensors by their bytes, plain values by their type and ``repr``. :func:`load_checkpoint`
loads with ``weights_only`` (no code runs from a file), recomputes the digest and refuses, in
one line, a file that is not a checkpoint, is cut short, has changed bytes, holds weights that
are not finite, or was written for another run (its task, model, recipe or future points).
A checkpoint written before digests existed still loads, with one :class:`ModelNote`.
"""

from __future__ import annotations

import hashlib
import io
import os
import pickle
import warnings
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import torch

from model.errors import ModelError, ModelNote

#: The key of the payload's digest in a checkpoint's dict.
DIGEST_KEY = "digest"
#: What a checkpoint's recorded ``config`` must share with the run it is loaded into.
IDENTITY_KEYS = ("task", "model", "recipe", "future_points")
#: What these keys meant in checkpoints written before the keys existed.
_LEGACY = {"task": "stp"}


def payload_digest(obj: Any) -> str:
    """The sha256 of a checkpoint's payload: deterministic for the same values."""
    digest = hashlib.sha256()
    for chunk in _canonical(obj):
        digest.update(chunk)
    return digest.hexdigest()


def _canonical(obj: Any) -> Iterator[bytes]:
    """The bytes the digest covers, in a fixed order (dict keys sorted)."""
    if isinstance(obj, torch.Tensor):
        t = obj.detach().cpu().contiguous()
        yield f"T{t.dtype}{tuple(t.shape)}:".encode()
        yield t.reshape(-1).view(torch.uint8).numpy().tobytes()
    elif isinstance(obj, Mapping):
        yield b"{"
        for key in sorted(obj, key=lambda k: (type(k).__name__, repr(k))):
            yield repr(key).encode() + b":"
            yield from _canonical(obj[key])
        yield b"}"
    elif isinstance(obj, list | tuple):
        yield b"[" if isinstance(obj, list) else b"("
        for item in obj:
            yield from _canonical(item)
            yield b","
        yield b"]"
    else:
        yield f"{type(obj).__name__}:{obj!r};".encode()


def save_checkpoint(state: dict[str, Any], path: Path) -> None:
    """``torch.save`` ``state`` with its digest to a temporary file, then rename (kill-safe)."""
    tmp = path.with_name(path.name + ".tmp")
    # serialised in memory first: torch's own file writer reports a full disk as "unexpected
    # pos" (no errno); a plain write raises OSError(ENOSPC), which is named as a full disk
    buffer = io.BytesIO()
    torch.save({**state, DIGEST_KEY: payload_digest(state)}, buffer)
    try:
        with open(tmp, "wb") as handle:
            handle.write(buffer.getbuffer())
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def load_checkpoint(
    path: Path, device: torch.device | str = "cpu", expect: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """The checkpoint at ``path``, checked (a one-line ModelError if it is not sound).

    ``expect`` is the run's config: the checkpoint's own ``config`` must agree with it on
    :data:`IDENTITY_KEYS` (an MTP checkpoint copied into an STP run is refused).
    """
    state = _read(path, device)
    if not isinstance(state, dict) or not isinstance(state.get("model"), Mapping):
        raise ModelError(f"{path}: not a checkpoint written by `ngsim train` (no weights)")
    recorded = state.pop(DIGEST_KEY, None)
    if recorded is None:
        warnings.warn(
            f"{path}: written before checkpoints carried a digest; loaded unchecked",
            ModelNote,
            stacklevel=2,
        )
    elif recorded != payload_digest(state):
        raise ModelError(
            f"{path}: its bytes do not match the digest it was saved with: the checkpoint is "
            "damaged; use the other checkpoint of the run, or train again"
        )
    if not isinstance(state.get("epoch"), int):
        raise ModelError(f"{path}: records no epoch (not a checkpoint written by `ngsim train`)")
    for name, value in state["model"].items():
        if not isinstance(value, torch.Tensor):
            raise ModelError(f"{path}: weight {name!r} is not a tensor (not from `ngsim train`)")
        if value.is_floating_point() and not bool(torch.isfinite(value).all()):
            raise ModelError(
                f"{path}: weight {name!r} holds NaN or infinite values (the run diverged, or the "
                "file was altered); train again"
            )
    if expect is not None:
        _check_identity(path, state.get("config"), expect)
    return state


def _read(path: Path, device: torch.device | str) -> Any:
    """``torch.load`` with ``weights_only``; any failure becomes one line naming ``path``."""
    try:
        with path.open("rb") as handle:
            head = handle.read(len(_ZIP_MAGIC))
    except FileNotFoundError:
        raise ModelError(f"{path}: missing") from None
    except OSError as exc:
        raise ModelError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if head != _ZIP_MAGIC:
        raise ModelError(f"{path}: not a checkpoint written by `ngsim train` (not a torch archive)")
    try:
        return torch.load(path, map_location=device, weights_only=True)
    except pickle.UnpicklingError as exc:
        if "weights only" in str(exc).lower():
            raise ModelError(
                f"{path}: refused: it holds objects other than tensors and plain values "
                "(not a checkpoint written by `ngsim train`; loading it could run code)"
            ) from None
        raise ModelError(f"{path}: {_DAMAGED.format(type(exc).__name__)}") from None
    except Exception as exc:  # a damaged archive raises what its bytes make it raise
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ModelError(f"{path}: {_DAMAGED.format(first)}") from None


#: What every torch archive (``torch.save``'s zip format) starts with.
_ZIP_MAGIC = b"PK\x03\x04"
_DAMAGED = (
    "cannot load (cut short or damaged: {}); use the other checkpoint of the run, or train again"
)


def _check_identity(path: Path, config: Any, expect: Mapping[str, Any]) -> None:
    """A ModelError when the checkpoint's recorded config is another run's."""
    if not isinstance(config, Mapping):
        raise ModelError(f"{path}: records no config (not written by `ngsim train`)")
    for key in IDENTITY_KEYS:
        ours = expect.get(key, _LEGACY.get(key))
        theirs = config.get(key, _LEGACY.get(key))
        if key not in config and key not in _LEGACY:
            continue  # a checkpoint older than the key
        if ours != theirs:
            raise ModelError(
                f"{path}: written by a run with {key}={theirs!r}, but this run's config.json "
                f"says {key}={ours!r}; the checkpoint belongs to another run"
            )
