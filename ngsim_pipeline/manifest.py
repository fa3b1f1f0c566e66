"""The build's manifest.json: parameters, inputs, the task's sections, files; reproducible."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import duckdb

from ngsim_pipeline import quality
from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.shards import SCHEMA_VERSION, ShardFile, params_fingerprint, shard_schema
from ngsim_pipeline.tasks import get_task

MANIFEST_NAME = "manifest.json"


def _files(files: Sequence[ShardFile]) -> list[dict[str, Any]]:
    return [{"name": f.name, "rows": f.rows, "sha256": f.sha256} for f in files]


def build_manifest(
    *,
    con: duckdb.DuckDBPyConnection,
    params: BuildParams,
    inputs: Sequence[dict[str, Any]],
    shards: Sequence[ShardFile],
    package_version: str,
    more_files: Mapping[str, Sequence[ShardFile]] | None = None,
) -> dict[str, Any]:
    """Everything a reader of the shards needs to know about how they were made.

    The head is the same for every task; the task adds its sections (segments, counts,
    split, ...) and ``more_files`` its other files by manifest key (CS-LSTM's "tracks").
    """
    task = get_task(params.task)
    head = {
        "schema_version": SCHEMA_VERSION,
        "task": params.task,
        "package": {"name": "ngsim-pipeline", "version": package_version},
        "params": quality.fingerprint_fields(params)
        | {"history_points": params.history_points, "future_points": params.future_points}
        | task.derived_params(params),
        "params_sha256": params_fingerprint(params),
        "inputs": sorted(inputs, key=lambda item: item["name"]),
        "shards": _files(shards),
        "columns": {field.name: str(field.type) for field in shard_schema(params)},
    }
    more = {key: _files(files) for key, files in (more_files or {}).items()}
    # every task's build also reports how plausible its positions are (docs/quality.md)
    return (
        head | task.manifest_sections(con, params) | more | quality.manifest_sections(con, params)
    )


def write_manifest(manifest: dict[str, Any], out_dir: Path) -> Path:
    """Write manifest.json with sorted keys and a trailing newline."""
    path = out_dir / MANIFEST_NAME
    # allow_nan=False: a NaN or infinity would make the file invalid JSON; fail instead.
    text = json.dumps(manifest, indent=2, sort_keys=True, allow_nan=False)
    path.write_text(text + "\n", encoding="utf-8")
    return path


def read_manifest(build_dir: Path) -> dict[str, Any]:
    """Load a build's manifest.json."""
    path = build_dir / MANIFEST_NAME
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise NgsimError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise NgsimError(f"{path}: not valid JSON, the build is damaged ({exc})") from None
    if not isinstance(manifest, dict) or "params" not in manifest:
        raise NgsimError(f"{path}: not an ngsim build manifest (no params)")
    return manifest
