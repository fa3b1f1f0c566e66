"""`verify_build_files`: a build's shards and tracks checked against its manifest's sha256."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from ngsim_pipeline.build import build
from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.params import CSLSTM_PRESET
from ngsim_pipeline.synth import synthesize
from ngsim_pipeline.verify import verify_build_files

DAMAGED = "the build is damaged; rebuild it"


@pytest.fixture(scope="module")
def cslstm_build(tmp_path_factory) -> Path:
    raw = tmp_path_factory.mktemp("raw")
    synthesize(raw / "trajectories-0805am-0820am.txt", location="us-101", minutes=0.3, seed=5)
    out = tmp_path_factory.mktemp("cslstm") / "b"
    build([raw], out, params=CSLSTM_PRESET, progress=False)
    return out


def _flip(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01
    path.write_bytes(bytes(data))


def test_a_sound_build_passes_and_each_damage_is_named(cslstm_build: Path, tmp_path: Path) -> None:
    verify_build_files(cslstm_build)
    for kind in ("shards", "tracks"):
        copy = Path(shutil.copytree(cslstm_build, tmp_path / kind))
        part = copy / kind / "part-00000.parquet"
        _flip(part)
        with pytest.raises(NgsimError, match=rf"^{part}: does not match the manifest's sha256"):
            verify_build_files(copy)
    copy = Path(shutil.copytree(cslstm_build, tmp_path / "extra"))
    extra = copy / "tracks" / "part-00007.parquet"
    shutil.copy(copy / "tracks" / "part-00000.parquet", extra)
    with pytest.raises(NgsimError, match=rf"^{extra}: not listed in the manifest's tracks"):
        verify_build_files(copy)
    extra.unlink()
    (copy / "shards" / "part-00000.parquet").unlink()
    with pytest.raises(
        NgsimError, match=rf"part-00000\.parquet: listed in the manifest but missing: {DAMAGED}"
    ):
        verify_build_files(copy)


def test_a_manifest_without_lists_is_not_checked(cslstm_build: Path, tmp_path: Path) -> None:
    copy = Path(shutil.copytree(cslstm_build, tmp_path / "b"))
    manifest = json.loads((copy / "manifest.json").read_text())
    del manifest["shards"], manifest["tracks"]
    (copy / "manifest.json").write_text(json.dumps(manifest))
    _flip(copy / "shards" / "part-00000.parquet")
    verify_build_files(copy)


def test_a_damaged_build_is_not_exported(cslstm_build: Path, tmp_path: Path) -> None:
    pytest.importorskip("scipy")
    from ngsim_pipeline.export import export

    copy = Path(shutil.copytree(cslstm_build, tmp_path / "b"))
    part = copy / "tracks" / "part-00000.parquet"
    _flip(part)
    out = tmp_path / "mat"
    with pytest.raises(NgsimError, match=rf"^{part}: does not match the manifest's sha256"):
        export(copy, out, "cslstm-mat")
    assert not out.exists()
    assert export(cslstm_build, out, "cslstm-mat")  # the sound build still exports
