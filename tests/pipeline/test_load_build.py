"""The docs' "Load a build" one-liners (docs/output.md), run as written, and the metadata every
shard carries."""

from __future__ import annotations

import hashlib
import json
import re
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from model.errors import ModelError
from model.stp.data import StarGraphShards
from ngsim_pipeline.build import build
from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.inspect import open_build
from ngsim_pipeline.params import BuildParams
from tests.support.segment_files import case_tracks, write_segment_csv

PAGE = Path(__file__).resolve().parents[2] / "docs" / "output.md"


def section_code(title: str) -> str:
    """The Python blocks of one section of the page, joined."""
    text = PAGE.read_text(encoding="utf-8")
    body = text.split(f"\n## {title}\n", 1)[1].split("\n## ", 1)[0]
    return "\n".join(re.findall(r"```python\n(.*?)```", body, flags=re.S))


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory) -> Path:
    raw = write_segment_csv(
        case_tracks("slot_ties_smaller_id_and_duplicates"), tmp_path_factory.mktemp("raw")
    )
    out = tmp_path_factory.mktemp("work") / "us101"
    params = BuildParams().replace(val_size=0.25)
    build([raw], out, params=params, progress=False)
    return out


def test_docs_load_a_build_runs_as_written(build_dir: Path, monkeypatch) -> None:
    code = section_code("Load a build")
    assert "pd.read_parquet" in code and "duckdb.sql" in code
    manifest = json.loads((build_dir / "manifest.json").read_text())
    samples = manifest["counts"]["samples"]
    assert samples > 0
    monkeypatch.chdir(build_dir.parent)
    scope: dict = {}
    exec(compile(code, str(PAGE), "exec"), scope)
    assert len(scope["frame"]) == samples
    assert scope["lazy"].collect().height == samples
    assert scope["dataset"].count_rows() == samples
    assert scope["table"].num_rows == samples
    assert scope["n"] == samples
    assert scope["meta"][b"ngsim.task"] == b"stp"
    # every reader saw the same rows, in shard order
    assert list(scope["frame"]["target_id"]) == scope["table"].column("target_id").to_pylist()


def test_each_shard_says_what_it_holds(build_dir: Path) -> None:
    manifest = json.loads((build_dir / "manifest.json").read_text())
    params = manifest["params"]
    own = {k: v for k, v in params.items() if k not in ("history_points", "future_points")}
    canonical = json.dumps(own, sort_keys=True, separators=(",", ":")).encode()
    fingerprint = hashlib.sha256(canonical).hexdigest()
    assert manifest["params_sha256"] == fingerprint
    for shard in manifest["shards"]:
        assert shard["name"].startswith("shards/part-")
        meta = pq.read_schema(build_dir / shard["name"]).metadata
        got = {k.decode(): v.decode() for k, v in meta.items() if k.startswith(b"ngsim.")}
        assert got == {
            "ngsim.schema_version": "1",
            "ngsim.task": "stp",
            "ngsim.units": "ft",
            "ngsim.source_rate_hz": "10",
            "ngsim.history_frames": "30",
            "ngsim.history_step_frames": "2",
            "ngsim.history_points": "16",
            "ngsim.future_frames": "50",
            "ngsim.future_step_frames": "5",
            "ngsim.future_points": "10",
            "ngsim.params_sha256": fingerprint,
        }


def test_an_old_layout_is_told_to_rebuild(build_dir: Path, tmp_path: Path) -> None:
    old = tmp_path / "old"
    shutil.copytree(build_dir, old)
    for part in (old / "shards").iterdir():
        part.rename(old / part.name)
    (old / "shards").rmdir()
    with pytest.raises(NgsimError, match="old build .* rebuild"):
        open_build(old)
    with pytest.raises(ModelError, match="old build .* rebuild"):
        StarGraphShards(old)
