"""`ngsim build`, `ngsim sql` and `ngsim explain` end to end, on files written in NGSIM's shape."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import polars as pl
import pytest
from typer.testing import CliRunner

from cli.main import app
from ngsim_pipeline.inspect import open_build
from ngsim_pipeline.shards import shard_paths
from tests.support.segment_files import case_tracks, write_segment_csv
from tests.support.stp_cases import DEFAULT_SEGMENT

runner = CliRunner()


def build_cli(*args: str):
    return runner.invoke(app, ["build", *args, "--quiet"])


def test_build_prints_the_funnel_and_writes_shards(input_csv, tmp_path) -> None:
    out = tmp_path / "b"
    result = build_cli(str(input_csv), "--out", str(out), "--val-size", "0.25")
    assert result.exit_code == 0, result.output
    assert "us-101/0750am-0805am: 2 of 8 vehicles are targets" in result.output
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["funnel"] == {
        "us-101/0750am-0805am": {"vehicles": 8, "T1": 8, "T2": 3, "T3": 2, "T4": 2, "T5": 2}
    }
    # 121 samples of target 10 (slot case) + 121 of target 110 (T3 case, no neighbours)
    assert manifest["counts"]["samples"] == 242
    assert manifest["counts"]["samples_by_split"] == {"train": 181, "val": 61}
    assert manifest["inputs"][0]["name"] == "trajectories-0750am-0805am.csv"
    assert "samples: 242 (train 181, val 61)" in result.output
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == [
        "inspect.duckdb",
        "manifest.json",
        "shards",
        "shards/part-00000.parquet",
    ]


def test_two_builds_are_byte_identical(input_csv, tmp_path) -> None:
    outs = [tmp_path / "one", tmp_path / "two"]
    for out in outs:
        assert build_cli(str(input_csv), "--out", str(out)).exit_code == 0
    for name in ("manifest.json", "shards/part-00000.parquet"):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes()


def test_existing_build_needs_force_and_survives_errors(input_csv, tmp_path) -> None:
    out = tmp_path / "b"
    assert build_cli(str(input_csv), "--out", str(out)).exit_code == 0
    before = {
        str(p.relative_to(out)): p.read_bytes()
        for p in out.rglob("*")
        if p.is_file() and p.suffix != ".duckdb"
    }

    again = build_cli(str(input_csv), "--out", str(out))
    assert again.exit_code == 1
    assert "already holds a build; pass --force" in again.output

    missing = build_cli(str(tmp_path / "nope.txt"), "--out", str(out), "--force")
    assert missing.exit_code == 1
    assert "nope.txt" in missing.output and "Traceback" not in missing.output

    bad = tmp_path / "bad" / "trajectories-0750am-0805am.csv"
    bad.parent.mkdir()
    bad.write_text(input_csv.read_text().replace("\n1", "\nx", 1))
    broken = build_cli(str(bad), "--out", str(out), "--force")
    assert broken.exit_code == 1 and "line 2" in broken.output

    after = {
        str(p.relative_to(out)): p.read_bytes()
        for p in out.rglob("*")
        if p.is_file() and p.suffix != ".duckdb"
    }
    assert after == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".b.partial")]

    forced = build_cli(str(input_csv), "--out", str(out), "--force", "--seed", "5")
    assert forced.exit_code == 0
    assert json.loads((out / "manifest.json").read_text())["params"]["seed"] == 5


def test_a_folder_that_is_no_build_is_never_replaced(input_csv, tmp_path) -> None:
    out = tmp_path / "precious"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    result = build_cli(str(input_csv), "--out", str(out), "--force")
    assert result.exit_code == 1 and "not an ngsim build" in result.output
    assert (out / "notes.txt").read_text() == "keep me"


def test_a_recording_without_targets_gives_an_empty_valid_build(tmp_path) -> None:
    tracks = case_tracks("t2_zero_two_and_flicker")
    out = tmp_path / "empty"
    result = build_cli(str(write_segment_csv(tracks, tmp_path / "raw")), "--out", str(out))
    assert result.exit_code == 0, result.output
    manifest = json.loads((out / "manifest.json").read_text())
    (funnel,) = manifest["funnel"].values()
    # by hand (stp_cases): 4 vehicles fail T2, one T3, one T4
    assert funnel == {"vehicles": 6, "T1": 6, "T2": 2, "T3": 1, "T4": 0, "T5": 0}
    assert manifest["counts"]["samples"] == 0
    shard = pl.read_parquet(out / "shards" / "part-00000.parquet")
    assert shard.height == 0 and "hist" in shard.columns


def test_overrides_are_bound_and_recorded(input_csv, tmp_path) -> None:
    out = tmp_path / "b"
    result = build_cli(str(input_csv), "--out", str(out), "--set", "min_track_length_ft=999.99")
    assert result.exit_code == 0, result.output
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["params"]["min_track_length_ft"] == 999.99
    assert manifest["funnel"][DEFAULT_SEGMENT]["T3"] == 3  # the 999.99 ft track now passes
    unknown = build_cli(str(input_csv), "--out", str(tmp_path / "c"), "--set", "nope=1")
    assert unknown.exit_code == 1 and "unknown parameter 'nope'" in unknown.output


def test_sql_and_explain(input_csv, tmp_path) -> None:
    out = tmp_path / "b"
    assert build_cli(str(input_csv), "--out", str(out)).exit_code == 0
    query = "select vehicle_id, first_failed_criterion from int_targets_selected order by 1"
    result = runner.invoke(app, ["sql", str(out), query, "--format", "csv"])
    assert result.exit_code == 0
    lines = result.output.strip().splitlines()
    assert lines[0] == "vehicle_id,first_failed_criterion"
    assert "10," in lines and "111,T3" in lines

    explained = runner.invoke(app, ["explain", str(out), "--vehicle", "111"])
    assert explained.exit_code == 0
    assert "T3 track length 1,000.0 ft >= 1,000 ft: fail" in explained.output

    target = runner.invoke(app, ["explain", str(out), "--vehicle", "10"])
    assert "a target" in target.output
    assert "candidate frames: 200, samples: 121" in target.output
    assert "rejected, target history: 30" in target.output

    absent = runner.invoke(app, ["explain", str(out), "--vehicle", "999"])
    assert absent.exit_code == 1 and "vehicle 999 is not in the build" in absent.output


def test_python_inspection_returns_polars(input_csv, tmp_path) -> None:
    out = tmp_path / "b"
    assert build_cli(str(input_csv), "--out", str(out)).exit_code == 0
    with open_build(out) as built:
        funnel = built.relation("int_funnel")
        slots = built.sql(
            "select slot, slot_vehicle_id from int_slots where vehicle_id = $t and frame = $f"
            " order by slot",
            {"t": 10, "f": 1030},
        )
        assert "stp_shard_samples" in built.relations()
    assert isinstance(funnel, pl.DataFrame) and funnel["t5_vehicles"].to_list() == [2]
    assert slots["slot_vehicle_id"].to_list() == [10, 0, 41, 30, 40, 31, 0, 0, 41]


KILL_SCRIPT = """
import sys
from ngsim_pipeline.build import build
build([sys.argv[1]], sys.argv[2], force=True, progress=False)
"""


@pytest.mark.slow
def test_sigkill_leaves_the_old_build_or_the_new_one(tmp_path) -> None:
    synth = pytest.importorskip("ngsim_pipeline.synth")
    raw = tmp_path / "raw" / "trajectories-0750am-0805am.txt"
    raw.parent.mkdir()
    synth.write_recording(synth.simulate(synth.SynthConfig(minutes=2.0, seed=1)), raw, fmt="txt")
    out = tmp_path / "b"
    first = build_cli(str(raw), "--out", str(out))
    assert first.exit_code == 0, first.output
    old = (out / "manifest.json").read_bytes()
    started = time.perf_counter()
    subprocess.run([sys.executable, "-c", KILL_SCRIPT, str(raw), str(out)], check=True)
    full = time.perf_counter() - started
    for fraction in (0.1, 0.3, 0.5, 0.7, 0.9, 0.97):
        proc = subprocess.Popen([sys.executable, "-c", KILL_SCRIPT, str(raw), str(out)])
        time.sleep(full * fraction)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        manifest = json.loads((out / "manifest.json").read_text())
        assert (out / "manifest.json").read_bytes() == old  # same input: same bytes
        for shard in manifest["shards"]:
            assert pl.read_parquet(out / shard["name"]).height == shard["rows"]
        assert [str(p.relative_to(out)) for p in shard_paths(out)] == [
            s["name"] for s in manifest["shards"]
        ]


def test_build_from_an_ingested_database(input_csv, tmp_path) -> None:
    db = tmp_path / "tracks.duckdb"
    ingested = runner.invoke(app, ["ingest", str(input_csv), "--db", str(db)])
    assert ingested.exit_code == 0, ingested.output
    from_db, from_csv = tmp_path / "from-db", tmp_path / "from-csv"
    assert build_cli(str(db), "--out", str(from_db)).exit_code == 0
    assert build_cli(str(input_csv), "--out", str(from_csv)).exit_code == 0
    assert (from_db / "shards/part-00000.parquet").read_bytes() == (
        from_csv / "shards/part-00000.parquet"
    ).read_bytes()
    manifest = json.loads((from_db / "manifest.json").read_text())
    assert manifest["inputs"] == json.loads((from_csv / "manifest.json").read_text())["inputs"]
