"""A full disk under every writing command: one line naming the output, exit 1, nothing
half-written, an earlier output on that disk untouched.

The disk is a real one: a small tmpfs, mounted for each test (root only; skipped where
mounting is not permitted), so that ENOSPC comes from the kernel wherever it is met
(DuckDB's writer, pyarrow's, the zip extraction, torch.save, matplotlib).
"""

from __future__ import annotations

import contextlib
import re
import shutil
import subprocess
import zipfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli.main import app
from ngsim_pipeline import synth
from ngsim_pipeline.build import build
from ngsim_pipeline.ingest import ingest
from ngsim_pipeline.presets import resolve
from tests.support.fault_corpus import STEM
from tests.support.portal_server import PortalData, portal

pytestmark = pytest.mark.slow
NO_SPACE = r"^error: no space left on device (writing|extracting) "


@contextlib.contextmanager
def small_disk(where: Path, size: str) -> Iterator[Path]:
    """A tmpfs of `size` mounted at `where` for the block (skips the test if not permitted)."""
    where.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
        capture_output=True,
        check=False,
    )
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {mounted.stderr.decode().strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=True)


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> dict[str, Path]:
    """A two-minute recording, its database, an STP build and a CS-LSTM build."""
    root = tmp_path_factory.mktemp("full-disk")
    raw = root / "raw" / f"{STEM}.txt"
    raw.parent.mkdir()
    synth.write_recording(synth.simulate(synth.SynthConfig(minutes=2.0, seed=1)), raw, fmt="txt")
    ingest([raw], root / "good.duckdb")
    build([raw], root / "build", progress=False)
    build([raw], root / "cslstm", params=resolve(preset="cslstm"))
    zipped = root / "zip" / "US-101-LosAngeles-CA.zip"
    zipped.parent.mkdir()
    with zipfile.ZipFile(zipped, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.write(raw, f"us-101/{STEM}.txt")
    return {"raw": raw, "db": root / "good.duckdb", "build": root / "build",
            "cslstm": root / "cslstm", "zip": zipped}  # fmt: skip


def room_for(path: Path, share: float = 1.25) -> str:
    """A disk size that holds `path` (a file or folder) and a quarter more: not a second copy."""
    files = [path] if path.is_file() else [p for p in path.rglob("*") if p.is_file()]
    return f"{int(sum(p.stat().st_size for p in files) * share) // 1024 + 64}k"


def listing(folder: Path) -> dict[str, bytes | None]:
    return {
        str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None)
        for p in sorted(folder.rglob("*"))
    }


def one_line_no_space(result, output: Path) -> str:
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        f"{type(result.exception).__name__}: {result.exception}"
    )
    assert result.exit_code == 1, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert re.search(NO_SPACE, lines[0]), lines[0]
    assert str(output) in lines[0], lines[0]
    assert re.search(r"[\d.,]+ (bytes|KB|MB|GB) free\b", lines[0]), lines[0]  # the space left
    assert "Traceback" not in result.output
    return lines[0]


def test_build_on_a_full_disk_keeps_the_old_build(made, tmp_path: Path) -> None:
    with small_disk(tmp_path / "disk", room_for(made["build"])) as disk:
        old = disk / "b"
        shutil.copytree(made["build"], old)  # the new one does not fit beside it
        before = listing(disk)
        argv = ["build", str(made["raw"]), "--out", str(old), "--force", "--quiet"]
        one_line_no_space(CliRunner().invoke(app, argv), old)
        assert listing(disk) == before  # no staged folder, the old build byte-identical


def test_ingest_on_a_full_disk_keeps_the_old_database(made, tmp_path: Path) -> None:
    with small_disk(tmp_path / "disk", room_for(made["db"])) as disk:
        old = disk / "t.duckdb"
        shutil.copy(made["db"], old)
        before = listing(disk)
        argv = ["ingest", str(made["raw"]), "--db", str(old), "--no-progress"]
        line = one_line_no_space(CliRunner().invoke(app, argv), old)
        assert str(made["raw"]) not in line  # the disk is blamed, not the input
        assert listing(disk) == before


def test_zip_extraction_on_a_full_scratch_disk_names_the_disk(
    made, tmp_path: Path, monkeypatch
) -> None:
    import tempfile

    with small_disk(tmp_path / "disk", "256k") as disk:
        monkeypatch.setattr(tempfile, "tempdir", str(disk))
        db = tmp_path / "z.duckdb"
        argv = ["ingest", str(made["zip"]), "--db", str(db), "--no-progress"]
        line = one_line_no_space(CliRunner().invoke(app, argv), disk)
        assert "not a readable zip" not in line and "could not be extracted" in line
        assert listing(disk) == {}
        assert not db.exists()


def test_export_on_a_full_disk_writes_nothing(made, tmp_path: Path) -> None:
    with small_disk(tmp_path / "disk", "64k") as disk:
        out = disk / "mat"
        argv = ["export", str(made["cslstm"]), "--out", str(out)]
        one_line_no_space(CliRunner().invoke(app, argv), out)
        assert listing(disk) == {}


def test_synth_on_a_full_disk_writes_nothing(tmp_path: Path) -> None:
    with small_disk(tmp_path / "disk", "256k") as disk:
        out = disk / f"{STEM}.txt"
        argv = ["synth", "--out", str(out), "--minutes", "1"]
        one_line_no_space(CliRunner().invoke(app, argv), out)
        assert listing(disk) == {}


def test_quality_plot_on_a_full_disk_writes_nothing(made, tmp_path: Path) -> None:
    with small_disk(tmp_path / "disk", "16k") as disk:
        out = disk / "q.png"
        argv = ["quality", str(made["build"]), "--plot", str(out)]
        one_line_no_space(CliRunner().invoke(app, argv), out)
        assert listing(disk) == {}


def test_download_on_a_full_disk_names_the_folder(tmp_path: Path) -> None:
    csv = synth.synthesize(tmp_path / "us.csv", location="us-101", minutes=1, fmt="combined")
    data = PortalData(rows=PortalData.from_combined_csv(csv.path).rows)
    with small_disk(tmp_path / "disk", "64k") as disk, portal(data) as url:
        out = disk / "dl"
        argv = ["download", "--out", str(out), "--base-url", url, "--quiet"]
        line = one_line_no_space(CliRunner().invoke(app, argv), out)
        assert "the same command resumes" in line  # what is there is kept for the resume


@pytest.fixture(scope="module")
def trained(made, tmp_path_factory) -> Path:
    import torch

    from model.train import train

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        run = tmp_path_factory.mktemp("full-disk-run") / "run"
        train(made["build"], run, "gr", epochs=1, batch_size=64)
    finally:
        torch.set_num_threads(threads)
    return run


def test_train_on_a_full_disk_writes_nothing_half(made, tmp_path: Path) -> None:
    with small_disk(tmp_path / "disk", "64k") as disk:
        out = disk / "run"
        argv = ["train", str(made["build"]), "--out", str(out), "--epochs", "1"]
        one_line_no_space(CliRunner().invoke(app, argv), out)
        left = [p for p in disk.rglob("*") if p.is_file()]
        # no checkpoint cut short: whatever is left loads (or nothing is left)
        for path in left:
            assert not path.name.endswith((".tmp", ".partial")), left


def test_plot_on_a_full_disk_writes_nothing(trained: Path, tmp_path: Path) -> None:
    with small_disk(tmp_path / "disk", "16k") as disk:
        out = disk / "plots"
        argv = ["plot", str(trained), "--out", str(out), "--kind", "curves"]
        one_line_no_space(CliRunner().invoke(app, argv), out)
        assert [p for p in disk.rglob("*") if p.is_file()] == []
