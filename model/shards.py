"""Where a build's files are and what its manifest says: the one place that knows the layout.

Every loader of every task finds its shards through :func:`shard_files` and its manifest
through :func:`read_manifest`; nothing else in ``model/`` globs a build folder. Both file
lists are checked against the manifest's sha256 of each file (:func:`verify_files`), so a
damaged build is refused before anything trains or evaluates on it.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from model.errors import ModelError
from model.typing import StrPath

#: NGSIM records at 10 Hz.
FRAMES_PER_SECOND = 10.0
#: The shard schema version this package reads (docs/selection.md §5).
SCHEMA_VERSION = 1
#: The task of a manifest without a ``task`` key (builds made before MTP existed).
DEFAULT_TASK = "stp"


#: Files already hashed by this process, by (path, size, mtime, inode): a build opened twice
#: (evaluate, then plot; a CS-LSTM build's three splits) is hashed once.
_VERIFIED: set[tuple[str, int, int, int]] = set()


def shard_files(root: StrPath) -> list[Path]:
    """The build's shard files in order: ``root/shards/part-*.parquet``, verified."""
    root = Path(root)
    files = sorted((root / "shards").glob("part-*.parquet"))
    if files:
        return verify_files(root, "shards", files)
    if any(root.glob("part-*.parquet")):
        raise ModelError(f"{root}: an old build (shards beside manifest.json); rebuild it")
    raise ModelError(f"{root}: no shards (expected {root / 'shards'}/part-NNNNN.parquet)")


def track_files(root: StrPath) -> list[Path]:
    """A CS-LSTM build's tracks files in order, ``root/tracks/part-*.parquet``, verified."""
    files = sorted((Path(root) / "tracks").glob("part-*.parquet"))
    if not files:
        raise ModelError(f"{root}: no tracks (expected {Path(root) / 'tracks'}/part-NNNNN.parquet)")
    return verify_files(Path(root), "tracks", files)


def file_sha256(path: Path) -> str:
    """sha256 of a file's bytes, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def verify_files(root: Path, kind: str, files: list[Path]) -> list[Path]:
    """``files`` (the ``kind`` files found in ``root``), checked against the manifest's list.

    Every file must be listed with the sha256 of its bytes, and every listed file present;
    anything else is a one-line ModelError naming the file. A manifest without a ``kind``
    list (written by hand, or by a test's factory) is not checked.
    """
    listed = read_manifest(root).get(kind)
    if listed is None:
        return files
    damaged = "the build is damaged; rebuild it"
    try:
        expected = {(root / entry["name"]).resolve(): str(entry["sha256"]) for entry in listed}
    except (TypeError, KeyError):
        raise ModelError(
            f"{root / 'manifest.json'}: {kind} entries need a name and a sha256"
        ) from None
    for path in files:
        sha = expected.pop(path.resolve(), None)
        if sha is None:
            raise ModelError(f"{path}: not listed in the manifest's {kind}: {damaged}")
        try:
            st = path.stat()
            key = (str(path.resolve()), st.st_size, st.st_mtime_ns, st.st_ino)
            if key in _VERIFIED:
                continue
            found = file_sha256(path)
        except OSError as exc:
            raise ModelError(f"{path}: cannot read ({exc.strerror or exc})") from None
        if found != sha:
            raise ModelError(f"{path}: does not match the manifest's sha256: {damaged}")
        _VERIFIED.add(key)
    if expected:
        missing = min(expected)
        raise ModelError(f"{missing}: listed in the manifest but missing: {damaged}")
    return files


def read_json_object(path: Path) -> dict[str, Any]:
    """A JSON file holding an object (a one-line ModelError naming the file and line if not)."""
    try:
        value = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ModelError(f"{path}, line {exc.lineno}: not valid JSON ({exc.msg})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelError(f"{path}: cannot read ({exc})") from None
    if not isinstance(value, dict):
        raise ModelError(f"{path}: expected a JSON object")
    return value


def read_manifest(root: StrPath) -> dict[str, Any]:
    """The parsed ``manifest.json`` of a build folder, its schema version checked."""
    path = Path(root) / "manifest.json"
    if not Path(root).is_dir():
        raise ModelError(f"{root}: not a build folder (no such directory)")
    if not path.is_file():
        raise ModelError(f"{path}: missing; is {root} the output folder of `ngsim build`?")
    manifest = read_json_object(path)
    if manifest.get("schema_version") != SCHEMA_VERSION:
        raise ModelError(
            f"{path}: schema_version is {manifest.get('schema_version')!r}, "
            f"expected {SCHEMA_VERSION}"
        )
    return manifest


def manifest_task(manifest: dict[str, Any]) -> str:
    """The task a manifest was built for (``stp`` when it does not say)."""
    return str(manifest.get("task", DEFAULT_TASK))


def check_task(root: StrPath, manifest: dict[str, Any], task: str, hint: str) -> None:
    """A ModelError when ``root`` is not a ``task`` build; ``hint`` says how to make one."""
    found = manifest_task(manifest)
    if found != task:
        raise ModelError(
            f"{Path(root) / 'manifest.json'}: task is {found!r}; {task.upper()} needs {hint}"
        )


def step_seconds(manifest: dict[str, Any]) -> tuple[float, float]:
    """Seconds between history points and between future points, from the build's params."""
    params = manifest.get("params", {})
    return (
        float(params.get("history_step_frames", 2)) / FRAMES_PER_SECOND,
        float(params.get("future_step_frames", 5)) / FRAMES_PER_SECOND,
    )


def check_points(root: StrPath, manifest: dict[str, Any], history: int, future: int) -> None:
    """A ModelError when the manifest's point counts disagree with the shards' widths."""
    params = manifest.get("params", {})
    for key, width in (("history_points", history), ("future_points", future)):
        if key in params and int(params[key]) != width:
            raise ModelError(
                f"{Path(root) / 'manifest.json'}: params.{key} is {params[key]} but the "
                f"shards hold {width} points"
            )
