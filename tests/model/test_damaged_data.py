"""A damaged build is refused before anything trains or evaluates on it.

The manifest records every shard's and tracks file's sha256; opening a build for training
or evaluation checks them (:func:`model.shards.verify_files`), once per file per process.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

import model.shards as shards
from model.cslstm.data import CslstmSplit
from model.errors import ModelError
from model.evaluate import evaluate
from model.registry import task_of_build
from model.train import train
from ngsim_pipeline import synth
from ngsim_pipeline.build import build
from ngsim_pipeline.params import CSLSTM_PRESET
from ngsim_pipeline.synth import synthesize

pytestmark = pytest.mark.usefixtures("one_thread")
DAMAGED = "does not match the manifest's sha256: the build is damaged; rebuild it"


@pytest.fixture(scope="module")
def stp_build(tmp_path_factory) -> Path:
    raw = tmp_path_factory.mktemp("raw") / "trajectories-0750am-0805am.txt"
    synth.write_recording(synth.simulate(synth.SynthConfig(minutes=2.0, seed=1)), raw, fmt="txt")
    out = tmp_path_factory.mktemp("stp") / "b"
    build([raw], out, progress=False)
    return out


@pytest.fixture(scope="module")
def cslstm_build(tmp_path_factory) -> Path:
    raw = tmp_path_factory.mktemp("raw")
    synthesize(raw / "trajectories-0805am-0820am.txt", location="us-101", minutes=0.3, seed=5)
    out = tmp_path_factory.mktemp("cslstm") / "b"
    build([raw], out, params=CSLSTM_PRESET, progress=False)
    return out


def _copy(build_dir: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(build_dir, tmp_path / "copy"))


def _flip(path: Path, offset: int) -> None:
    """One byte of ``path`` changed (the file stays the same size)."""
    data = bytearray(path.read_bytes())
    data[offset] ^= 0x5A
    path.write_bytes(bytes(data))


def test_a_flipped_byte_in_a_shard_stops_training(stp_build: Path, tmp_path: Path) -> None:
    copy = _copy(stp_build, tmp_path)
    shard = copy / "shards" / "part-00000.parquet"
    _flip(shard, shard.stat().st_size // 2)
    with pytest.raises(ModelError, match=rf"^{shard}: {DAMAGED}$"):
        train(copy, tmp_path / "run", "r", epochs=1, batch_size=64)
    assert not (tmp_path / "run").exists()


def test_a_shard_damaged_after_training_stops_evaluation(stp_build: Path, tmp_path: Path) -> None:
    copy = _copy(stp_build, tmp_path)
    run = train(copy, tmp_path / "run", "r", epochs=1, batch_size=64).run
    assert evaluate([run]).results  # sound: evaluates
    shard = copy / "shards" / "part-00000.parquet"
    _flip(shard, 100)
    with pytest.raises(ModelError, match=DAMAGED):
        evaluate([run])


def test_a_shard_not_in_the_manifest_and_a_missing_one(stp_build: Path, tmp_path: Path) -> None:
    copy = _copy(stp_build, tmp_path)
    extra = copy / "shards" / "part-00001.parquet"
    shutil.copy(copy / "shards" / "part-00000.parquet", extra)
    with pytest.raises(ModelError, match=rf"{extra}: not listed in the manifest's shards"):
        task_of_build(copy).load(copy)
    extra.unlink()
    manifest = json.loads((copy / "manifest.json").read_text())
    listed = manifest["shards"][0]
    manifest["shards"].append({**listed, "name": "shards/part-00009.parquet"})
    (copy / "manifest.json").write_text(json.dumps(manifest))
    missing = r"part-00009\.parquet: listed in the manifest but missing"
    with pytest.raises(ModelError, match=missing):
        task_of_build(copy).load(copy)


def test_a_damaged_tracks_file_is_named(cslstm_build: Path, tmp_path: Path) -> None:
    copy = _copy(cslstm_build, tmp_path)
    assert CslstmSplit(copy, "train").ds_id.size > 0
    tracks = copy / "tracks" / "part-00000.parquet"
    _flip(tracks, tracks.stat().st_size // 3)
    with pytest.raises(ModelError, match=rf"^{tracks}: {DAMAGED}$"):
        CslstmSplit(copy, "val")


def test_each_file_is_hashed_once_until_it_changes(
    stp_build: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    copy = _copy(stp_build, tmp_path)
    hashed: list[Path] = []
    real = shards.file_sha256
    monkeypatch.setattr(shards, "file_sha256", lambda p: hashed.append(p) or real(p))
    files = shards.shard_files(copy)
    shards.shard_files(copy)
    assert hashed == files  # the second opening is free
    # changed in place, same size: its new modification time has it hashed again
    stat = files[0].stat()
    _flip(files[0], 10)
    os.utime(files[0], ns=(stat.st_atime_ns, stat.st_mtime_ns + 1))
    with pytest.raises(ModelError, match=DAMAGED):
        shards.shard_files(copy)


def test_a_manifest_without_file_lists_is_not_checked(tmp_path: Path) -> None:
    from tests.support.shard_factory import write_build

    root = write_build(tmp_path / "fake", num_targets=2, samples_per_target=10)
    assert "shards" not in json.loads((root / "manifest.json").read_text())
    assert shards.shard_files(root) == sorted((root / "shards").glob("part-*.parquet"))
