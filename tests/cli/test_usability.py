"""What a new user sees: version and help, honest notes, whole tables, one name per recording."""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from cli.main import app
from ngsim_pipeline import __version__
from ngsim_pipeline.progress import short_label
from ngsim_pipeline.synth import synthesize

runner = CliRunner()


def build(*args: str):
    return runner.invoke(app, ["build", *args, "--quiet"])


@pytest.mark.parametrize("flag", ["--version", "-V"])
def test_version(flag: str) -> None:
    result = runner.invoke(app, [flag])
    assert result.exit_code == 0 and result.output == f"ngsim {__version__}\n"


@pytest.mark.parametrize("args", [["-h"], ["build", "-h"], ["download", "-h"]])
def test_short_help(args: list[str]) -> None:
    result = runner.invoke(app, args)
    assert result.exit_code == 0 and "Usage: ngsim" in result.output


def test_no_note_about_an_option_not_given(input_csv, tmp_path: Path) -> None:
    result = build(str(input_csv), "--out", str(tmp_path / "b"))
    assert result.exit_code == 0, result.output
    manifest = json.loads((tmp_path / "b" / "manifest.json").read_text())
    assert manifest["split"]["val_fell_back_to_paper_share"]  # the preset's 10,000 > half
    assert "--val-size" not in result.output and "note:" not in result.output


def test_a_given_val_size_is_noted_as_a_whole_count(input_csv, tmp_path: Path) -> None:
    result = build(str(input_csv), "--out", str(tmp_path / "b"), "--val-size", "2000000")
    assert result.exit_code == 0, result.output
    assert "--val-size 2,000,000 is half the samples or more" in result.output
    assert "e+" not in result.output


def test_build_prints_what_ingest_read_and_dropped(input_csv, tmp_path: Path) -> None:
    result = build(str(input_csv), "--out", str(tmp_path / "b"))
    lines = [line for line in result.output.splitlines() if "duplicates" in line]
    # the case holds one exact duplicate row (tests/support/stp_cases.py)
    assert len(lines) == 1 and lines[0].split()[0] == "us-101/0750am-0805am"
    ingested = runner.invoke(app, ["ingest", str(input_csv), "--db", str(tmp_path / "t.duckdb")])
    assert lines[0] in ingested.output  # the same line as `ngsim ingest` prints


def test_mtp_build_prints_its_own_funnel(input_csv, tmp_path: Path) -> None:
    result = build(str(input_csv), "--out", str(tmp_path / "m"), "--task", "mtp")
    assert result.exit_code == 0, result.output
    assert "Target funnel" not in result.output and "MTP funnel" in result.output
    counts = json.loads((tmp_path / "m" / "manifest.json").read_text())["counts"]
    for label, key in (("ego frames (", "ego_frames"), ("ego slots that are targets", "targets")):
        (line,) = [x for x in result.output.splitlines() if label in x]
        assert line.split("│")[-2].strip() == f"{counts[key]:,}"
    meta = pq.read_schema(tmp_path / "m" / "shards" / "part-00000.parquet").metadata
    assert meta[b"ngsim.task"] == b"mtp" and meta[b"ngsim.units"] == b"ft"


def test_a_vehicle_split_far_from_the_asked_share_is_noted(input_csv, tmp_path: Path) -> None:
    out = tmp_path / "v"
    result = build(str(input_csv), "--out", str(out), "--split", "vehicle", "--val-size", "0.2")
    assert result.exit_code == 0, result.output
    by_split = json.loads((out / "manifest.json").read_text())["counts"]["samples_by_split"]
    # two targets of 121 samples: validation takes one whole target, 121 of the 48 asked
    assert by_split == {"train": 121, "val": 121}
    text = " ".join(result.output.split())
    assert "note: val 121 samples (50 %) for 48 asked (20 %)" in text
    assert "moves whole targets" in text and "121 samples per target on average" in text


def test_sql_piped_keeps_every_cell_and_says_null(input_csv, tmp_path: Path) -> None:
    assert build(str(input_csv), "--out", str(tmp_path / "b")).exit_code == 0
    query = "select repeat('x', 150) as long_cell, null as nothing"
    result = runner.invoke(app, ["sql", str(tmp_path / "b"), query])
    assert result.exit_code == 0, result.output
    assert "x" * 150 in result.output and "NULL" in result.output


def test_synth_names_a_recording_as_build_does(tmp_path: Path) -> None:
    summary = synthesize(tmp_path / "raw", location="i-80", minutes=0.5)
    result = build(str(summary.path), "--out", str(tmp_path / "b"))
    assert result.exit_code == 0, result.output
    segments = json.loads((tmp_path / "b" / "manifest.json").read_text())["segments"]
    assert [s["segment"] for s in segments] == [summary.recordings[0]["segment"]]
    assert summary.recordings[0]["segment"] == "i-80/0400pm-0415pm"


def test_long_progress_labels_are_cut_to_keep_their_end() -> None:
    name = "US-101-LosAngeles-CA.zip:us-101/vehicle-trajectory-data/0750am-0805am/trajectories.txt"
    label = short_label(name)
    assert len(label) == 32 and label.endswith("0805am/trajectories.txt") and label[0] == "…"
    assert short_label("short.txt") == "short.txt"


def test_thresholds_print_as_plain_numbers(input_csv, tmp_path: Path) -> None:
    out = str(tmp_path / "b")
    result = build(str(input_csv), "--out", out, "--set", "lc_local_y_max_ft=2000000")
    assert result.exit_code == 0, result.output
    assert "T4 lane change in [300, 2,000,000] ft" in " ".join(result.output.split())
    assert "e+" not in result.output
