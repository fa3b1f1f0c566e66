"""A build whose shards a test rewrote on purpose, vouched for again in its manifest."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pyarrow.parquet as pq


def relist_files(build_dir: Path) -> None:
    """List every ``shards/`` and ``tracks/`` file with its sha256, as `ngsim build` does."""
    path = Path(build_dir) / "manifest.json"
    manifest = json.loads(path.read_text())
    for kind in ("shards", "tracks"):
        files = sorted((Path(build_dir) / kind).glob("part-*.parquet"))
        if kind in manifest or files:
            manifest[kind] = [
                {
                    "name": f"{kind}/{f.name}",
                    "rows": pq.ParquetFile(f).metadata.num_rows,
                    "sha256": hashlib.sha256(f.read_bytes()).hexdigest(),
                }
                for f in files
            ]
    path.write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
