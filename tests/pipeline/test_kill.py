"""kill -9 of `ingest` and `build` at a dozen moments: the old output survives each kill,
the next run succeeds, and after it nothing of the killed runs is left anywhere."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import duckdb
import polars as pl
import pytest

from ngsim_pipeline import synth
from ngsim_pipeline.build import build
from ngsim_pipeline.ingest import ingest

REPO = Path(__file__).resolve().parents[2]
STEM = "trajectories-0750am-0805am"
# The child says when its imports are done, so that the kill moments fall in the work.
CHILD = """
import sys, time
from ngsim_pipeline.build import build
from ngsim_pipeline.ingest import ingest
command, source, out = sys.argv[1:]
print("ready", flush=True)
started = time.perf_counter()
if command == "ingest":
    ingest([source], out)
else:
    build([source], out, force=True, progress=False)
print(time.perf_counter() - started, flush=True)
"""
# Moments, as fractions of an uninterrupted run's work: early, throughout, and at the end.
KILL_AT = (0.02, 0.2, 0.45, 0.7, 0.9, 1.0)


def _child(command: str, source: Path, out: Path, temp: Path) -> subprocess.Popen:
    env = os.environ | {"TMPDIR": str(temp), "PYTHONPATH": str(REPO)}
    return subprocess.Popen(
        [sys.executable, "-c", CHILD, command, str(source), str(out)],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
        cwd=REPO,
    )


def _uninterrupted(command: str, source: Path, out: Path, temp: Path) -> float:
    """Run once to the end; seconds of work after the imports."""
    child = _child(command, source, out, temp)
    lines, _ = child.communicate(timeout=300)
    assert child.returncode == 0
    return float(lines.split()[-1])


def _kill_at(command: str, source: Path, out: Path, temp: Path, seconds: float) -> None:
    child = _child(command, source, out, temp)
    assert child.stdout.readline().strip() == "ready"
    time.sleep(seconds)
    os.kill(child.pid, signal.SIGKILL)
    child.wait()


def _db_content(db: Path) -> tuple:
    with duckdb.connect(str(db), read_only=True) as con:
        return (
            con.execute("select count(*), sum(vehicle_id), sum(local_y) from tracks").fetchall(),
            con.execute("select * from ingest_report").fetchall(),
            con.execute("select * from ingest_files").fetchall(),
        )


def _check_build(out: Path, manifest: bytes) -> None:
    assert (out / "manifest.json").read_bytes() == manifest  # same input: same bytes
    shards = json.loads(manifest)["shards"]
    # By base name: the shards lie in the build folder or in its `shards/` sub-folder.
    on_disk = {p.name: p for p in out.rglob("part-*.parquet")}
    assert sorted(on_disk) == sorted(Path(s["name"]).name for s in shards)
    for shard in shards:
        assert pl.read_parquet(on_disk[Path(shard["name"]).name]).height == shard["rows"]


@pytest.mark.slow
def test_kill_9_keeps_old_outputs_and_the_next_run_cleans_up(tmp_path, monkeypatch) -> None:
    raw = tmp_path / "raw" / f"{STEM}.txt"
    raw.parent.mkdir()
    synth.write_recording(synth.simulate(synth.SynthConfig(minutes=1.0, seed=1)), raw, fmt="txt")
    source = tmp_path / "raw" / "US-101-LosAngeles-CA.zip"  # extracted to the temp folder
    with zipfile.ZipFile(source, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.write(raw, raw.name)
    out = tmp_path / "out"
    out.mkdir()
    temp = tmp_path / "temp"  # the children's temp folder
    temp.mkdir()
    db, built = out / "tracks.duckdb", out / "build"

    ingest_seconds = _uninterrupted("ingest", source, db, temp)
    old_db = _db_content(db)
    for fraction in KILL_AT:
        _kill_at("ingest", source, db, temp, ingest_seconds * fraction)
        assert _db_content(db) == old_db  # the old database, or the complete new one

    build_seconds = _uninterrupted("build", source, built, temp)
    manifest = (built / "manifest.json").read_bytes()
    for fraction in KILL_AT:
        _kill_at("build", source, built, temp, build_seconds * fraction)
        _check_build(built, manifest)

    # The next runs succeed, and remove what the killed ones left (their pids are gone).
    monkeypatch.setattr("tempfile.tempdir", str(temp))
    ingest([source], db)
    assert _db_content(db) == old_db
    build([source], built, force=True, progress=False)
    _check_build(built, manifest)
    assert sorted(os.listdir(out)) == ["build", "tracks.duckdb"]
    assert os.listdir(temp) == []
