"""Which build a run used: its digest, recorded by ``train`` and checked by evaluate and plot.

A build's digest is the manifest's parameter hash and the sha256 of each shard (and tracks)
file as the manifest lists them, plus one sha256 over the lot that names the build in
messages. :func:`build_digest` computes it; :func:`check_build_digest` compares a run's
recorded digest with the build about to be used. A build rebuilt under the same path with
another seed or another history step has another digest, so a run is never scored on
samples it may have trained on without the user saying so (``--other-build``).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from model.errors import ModelError
from model.shards import file_sha256, read_manifest, shard_files
from model.typing import StrPath

#: The hex digits of a digest shown in messages.
SHORT = 12
#: The flag of `ngsim evaluate` and `ngsim plot` that accepts another build on purpose.
OTHER_BUILD_FLAG = "--other-build"


def _sha256_json(value: Any) -> str:
    text = json.dumps(value, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _params_sha256(root: Path, manifest: dict[str, Any]) -> str:
    """The manifest's ``params_sha256``; else the one each shard's metadata carries."""
    if isinstance(manifest.get("params_sha256"), str):
        return manifest["params_sha256"]
    import pyarrow.parquet as pq

    # a CS-LSTM manifest keeps it only in the shards' key-value metadata
    try:
        meta = pq.read_schema(shard_files(root)[0]).metadata or {}
    except (OSError, ValueError):
        meta = {}
    value = meta.get(b"ngsim.params_sha256")
    if value:
        return value.decode("ascii")
    # a build written by hand (the tests' factories): the parameters it states
    return _sha256_json(manifest.get("params", {}))


def _listed(root: Path, manifest: dict[str, Any], kind: str) -> list[dict[str, str]]:
    """``[{name, sha256}]`` of the manifest's ``kind`` list (the shards hashed if unlisted)."""
    listed = manifest.get(kind)
    if isinstance(listed, list) and listed:
        try:
            return [{"name": str(e["name"]), "sha256": str(e["sha256"])} for e in listed]
        except (KeyError, TypeError):
            raise ModelError(
                f"{root / 'manifest.json'}: {kind} entries need 'name' and 'sha256'"
            ) from None
    if kind != "shards":
        return []
    return [
        {"name": p.relative_to(root).as_posix(), "sha256": file_sha256(p)}
        for p in shard_files(root)
    ]


def build_digest(data_dir: StrPath) -> dict[str, Any]:
    """The digest of the build in ``data_dir``: ``{sha256, params_sha256, shards, tracks}``.

    The files' sha256 are the manifest's (reading them is not needed to name the build);
    a manifest that lists no shards has them hashed here.
    """
    root = Path(data_dir)
    manifest = read_manifest(root)
    parts: dict[str, Any] = {
        "params_sha256": _params_sha256(root, manifest),
        "shards": _listed(root, manifest, "shards"),
        "tracks": _listed(root, manifest, "tracks"),
    }
    return {"sha256": _sha256_json(parts), **parts}


def short(digest: dict[str, Any]) -> str:
    """The digest as it is named in messages (its first hex digits)."""
    return str(digest.get("sha256", "?"))[:SHORT]


def build_identity(run: Path, config: dict[str, Any]) -> tuple[str, ...]:
    """What names the build a run was trained on: runs of one table must share it.

    The run's ``build_digest`` (manifest parameters and shard hashes) when it records one;
    otherwise the build's recorded path and the sha256 of its ``manifest.json``.
    """
    digest = config.get("build_digest")
    if isinstance(digest, dict) and digest.get("sha256"):
        return ("digest", str(digest["sha256"]))
    # the recorded path, not the folder found now: a run's identity never depends on the disk
    path = config.get("data_absolute") or str((run / config.get("data", "")).resolve())
    return ("path", str(path), str(config.get("data_manifest_sha256", "")))


def check_build_digest(
    run: StrPath,
    recorded: Any,
    current: dict[str, Any],
    data_dir: StrPath,
    other_build: bool = False,
) -> str | None:
    """Compare a run's recorded digest with the build's: a ModelError if they differ.

    Returns a note to print once (the run records no digest, or ``other_build`` accepted a
    different build), or None when the build is the one the run was trained on.
    """
    if not isinstance(recorded, dict) or not isinstance(recorded.get("sha256"), str):
        return (
            f"{run}: records no build digest (trained before digests were recorded); "
            f"{data_dir} is used unchecked"
        )
    if recorded["sha256"] == current["sha256"]:
        return None
    changed = [k for k in ("params_sha256", "shards", "tracks") if recorded.get(k) != current[k]]
    what = " and ".join(
        {"params_sha256": "parameters", "shards": "shards"}.get(k, k) for k in changed
    )
    if other_build:
        return (
            f"{run}: trained on build {short(recorded)}, evaluated on build {short(current)} "
            f"in {data_dir} ({OTHER_BUILD_FLAG})"
        )
    raise ModelError(
        f"{run}: trained on build {short(recorded)}, but {data_dir} holds build "
        f"{short(current)} (its {what or 'files'} differ); rebuild the same build, or pass "
        f"{OTHER_BUILD_FLAG} to use this one on purpose"
    )
