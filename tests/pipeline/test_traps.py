"""The traps of the files as NGSIM ships them (docs/data.md §1e): CSVs cut at a spreadsheet's
row limit, the zip's two twins of each segment, and vehicle ids reused inside one file."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import duckdb
import polars as pl
import pytest
from typer.testing import CliRunner

from cli.main import app
from ngsim_pipeline.ingest import load_tracks
from ngsim_pipeline.params import PAPER_PRESET
from ngsim_pipeline.sources.integrity import SPLIT_ID_STRIDE, integrity_warnings
from ngsim_pipeline.tasks.stp.explain import explain_vehicle
from tests.support.ingest_fixtures import make_rows, write_csv, write_txt
from tests.support.stp_cases import lane_changer, track

runner = CliRunner()
SEGMENT = "us-101/0750am-0805am"
ZIP_FOLDER = "us-101-vehicle-trajectory-data/vehicle-trajectory-data/0750am-0805am"


def _segment_csv(folder: Path, rows: list[dict]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    return write_csv(folder / "trajectories-0750am-0805am.csv", rows)


def _load(path: Path, **kwargs) -> tuple[duckdb.DuckDBPyConnection, dict]:
    con = duckdb.connect()
    result = load_tracks(con, [path], **kwargs)
    (row,) = result.report.iter_rows(named=True)
    return con, row


# ---------- 1. a CSV cut at the row limit ------------------------------------------------------
# 4 vehicles x 10 frames = 40 rows, in vehicle order. Cut after 25 data rows: vehicles 1, 2 whole
# (rows 1-20), vehicle 3 keeps 5 of its 10 rows, vehicle 4 is gone.


@pytest.fixture(scope="module")
def whole_rows() -> list[dict]:
    return make_rows(n_vehicles=4, n_frames=10)


def test_a_csv_of_exactly_the_row_limit_is_truncated_and_its_cut_vehicle_named(
    whole_rows, tmp_path
) -> None:
    cut = write_csv(tmp_path / "trajectories-0750am-0805am.csv", whole_rows[:25])
    limit_25 = PAPER_PRESET.replace(spreadsheet_row_limit=25)
    con, row = _load(cut, params=limit_25)
    assert row["rows_read"] == 25
    assert row["truncated_at_row_limit"] is True
    assert row["vehicles_cut"] == [3]
    (stored,) = con.execute(
        "select truncated_at_row_limit, vehicles_cut from ingest_report"
    ).fetchall()
    assert stored == (True, [3])
    # One row fewer or more than the limit is not the spreadsheet's cut; vehicle 3 still is.
    for n_rows in (24, 26):
        _, row = _load(
            _segment_csv(tmp_path / f"cut{n_rows}", whole_rows[:n_rows]), params=limit_25
        )
        assert row["truncated_at_row_limit"] is False
        assert row["vehicles_cut"] == [3]
    # With the real limit (1,048,575) 25 rows are no cut file.
    _, row = _load(cut)
    assert (row["truncated_at_row_limit"], row["vehicles_cut"]) == (False, [3])
    # The whole file: nothing to report.
    _, row = _load(_segment_csv(tmp_path / "whole", whole_rows), params=limit_25)
    assert (row["truncated_at_row_limit"], row["vehicles_cut"], row["ids_with_gaps"]) == (
        False,
        [],
        0,
    )


def test_the_warning_says_what_a_cut_file_means() -> None:
    lines = integrity_warnings(
        [
            {
                "segment": SEGMENT,
                "source_shape": "csv",
                "source_files": ["x.zip:trajectories-0750am-0805am.csv"],
                "truncated_at_row_limit": True,
                "vehicles_cut": [2783],
                "ids_with_gaps": 0,
            }
        ],
        row_limit=1_048_575,
        max_gap_frames=10,
    )
    assert lines == [
        f"{SEGMENT}: x.zip:trajectories-0750am-0805am.csv holds exactly 1,048,575 data rows, a"
        " spreadsheet's row limit: this file stops at the limit, and the vehicles recorded"
        " after it are missing. NGSIM's .txt twin of this segment is complete: build it with"
        " --twin txt.",
        f"{SEGMENT}: 1 vehicle(s) have not as many rows as their Total_Frames says, so their"
        " tracks are incomplete: 2783",
    ]


# ---------- 2. the zip's two twins -------------------------------------------------------------


@pytest.fixture(scope="module")
def twins_zip(tmp_path_factory, whole_rows) -> Path:
    """NGSIM's zip layout: the complete .txt and its .csv twin, cut after 25 rows."""
    raw = tmp_path_factory.mktemp("twins")
    txt = write_txt(raw / "a.txt", whole_rows)
    csv = write_csv(raw / "a.csv", whole_rows[:25])
    archive = raw / "US-101-LosAngeles-CA.zip"
    with zipfile.ZipFile(archive, "w") as zf:
        zf.write(txt, f"{ZIP_FOLDER}/trajectories-0750am-0805am.txt")
        zf.write(csv, f"{ZIP_FOLDER}/trajectories-0750am-0805am.csv")
    return archive


def _build(archive: Path, out: Path, *args: str):
    result = runner.invoke(
        app,
        ["build", str(archive), "--out", str(out), "--quiet", "--set", "spreadsheet_row_limit=25"]
        + list(args),
    )
    assert result.exit_code == 0, result.output
    return result.output, json.loads((out / "manifest.json").read_text())


def test_twin_csv_and_twin_txt_read_different_files_and_give_different_funnels(
    twins_zip, tmp_path
) -> None:
    out_txt, from_txt = _build(twins_zip, tmp_path / "txt")
    out_csv, from_csv = _build(twins_zip, tmp_path / "csv", "--twin", "csv")
    assert from_txt["funnel"][SEGMENT]["vehicles"] == 4
    assert from_csv["funnel"][SEGMENT]["vehicles"] == 3
    (seg_txt,) = from_txt["segments"]
    (seg_csv,) = from_csv["segments"]
    assert seg_txt["source_shape"] == "txt"
    assert seg_txt["source_files"] == [
        f"US-101-LosAngeles-CA.zip:{ZIP_FOLDER}/trajectories-0750am-0805am.txt"
    ]
    assert (seg_txt["truncated_at_row_limit"], seg_txt["vehicles_cut"]) == (False, [])
    assert seg_csv["source_shape"] == "csv"
    assert seg_csv["source_files"][0].endswith("trajectories-0750am-0805am.csv")
    assert (seg_csv["truncated_at_row_limit"], seg_csv["vehicles_cut"]) == (True, [3])
    assert [i["name"].rsplit(".", 1)[1] for i in from_csv["inputs"]] == ["csv"]
    # The funnel line names the twin; only the cut twin warns.
    assert f"{SEGMENT}: 0 of 4 vehicles are targets (read from the .txt file)" in out_txt
    assert f"{SEGMENT}: 0 of 3 vehicles are targets (read from the .csv file)" in out_csv
    assert "warning" not in out_txt
    flat = " ".join(out_csv.split())
    assert "holds exactly 25 data rows, a spreadsheet's row limit" in flat
    assert "NGSIM's .txt twin of this segment is complete" in flat
    assert "1 vehicle(s) have not as many rows as their Total_Frames says" in flat


def test_an_unknown_twin_is_an_error(twins_zip, tmp_path) -> None:
    result = runner.invoke(
        app, ["build", str(twins_zip), "--out", str(tmp_path / "b"), "--twin", "xls", "--quiet"]
    )
    assert result.exit_code != 0
    assert "--twin expects txt or csv, got 'xls'" in result.output


# ---------- 3. one id for several vehicles -----------------------------------------------------
# Vehicle 7: frames 100-119 (Total_Frames 20), then again at 200-224 (25): a gap of 81 frames.
# Vehicle 8: the file lists frames 300-319 (20) and then 270-299 (30): a step back in time; in
#   frame order the two stretches touch, so only the file order shows the second vehicle.
# Vehicle 9: frames 100-224, always behind 7 (preceding = 7): in 7's second run that is 1000007.
# Vehicle 10: a target (stp_cases' lane changer, frames 1000-1200), seen again at 1500-1520.
# Vehicle 11: frames 100-110 and 116-121, a hole of 6 frames (not more than 10): one run.


def _reused_rows() -> list[dict]:
    def part(vid: int, first: int, last: int, **columns) -> pl.DataFrame:
        frames = range(first, last + 1)
        return track(vid, frames, local_x=6.0, local_y=lambda f: 2.0 * f, lane_id=1, **columns)

    target = lane_changer(10)
    again = track(10, range(1500, 1521), local_x=6.0, local_y=200.0, lane_id=1)
    parts = [
        part(7, 100, 119),
        part(7, 200, 224),
        part(8, 300, 319),
        part(8, 270, 299),
        part(9, 100, 224, preceding=7),
        target,
        again,
        track(11, [*range(100, 111), *range(116, 122)], local_x=6.0, local_y=50.0, lane_id=2),
    ]
    return [r for p in parts for r in p.to_dicts()]


@pytest.fixture(scope="module")
def reused_csv(tmp_path_factory) -> Path:
    return write_csv(
        tmp_path_factory.mktemp("reused") / "trajectories-0750am-0805am.csv", _reused_rows()
    )


def _runs(con) -> list[tuple]:
    return con.execute(
        "select vehicle_id, id_run, track_id, first_frame, last_frame, n_rows, total_frames,"
        " starts_after, step_frames from id_runs order by vehicle_id, id_run"
    ).fetchall()


def test_reused_ids_are_found_by_gap_and_by_backward_step(reused_csv) -> None:
    con, row = _load(reused_csv)
    assert row["ids_with_gaps"] == 3  # 7 (gap), 8 (backward step), 10 (gap)
    assert row["vehicles_cut"] == []  # each vehicle's rows match its own Total_Frames
    assert _runs(con) == [
        (7, 1, 7, 100, 119, 20, 20, "start", None),
        (7, 2, 7, 200, 224, 25, 25, "gap", 81),
        (8, 1, 8, 270, 299, 30, 30, "start", None),
        (8, 2, 8, 300, 319, 20, 20, "backward step", 1),
        (9, 1, 9, 100, 224, 125, 125, "start", None),
        (10, 1, 10, 1000, 1200, 201, 201, "start", None),
        (10, 2, 10, 1500, 1520, 21, 21, "gap", 300),
        (11, 1, 11, 100, 121, 17, 17, "start", None),
    ]
    # Off by default: tracks keeps one id per NGSIM id.
    assert con.execute("select count(distinct vehicle_id) from tracks").fetchone()[0] == 5
    # A longer allowed gap leaves only the backward step.
    _, row = _load(reused_csv, params=PAPER_PRESET.replace(reused_id_max_gap_frames=300))
    assert row["ids_with_gaps"] == 1


def test_split_reused_ids_gives_each_run_its_own_track(reused_csv) -> None:
    con, row = _load(reused_csv, params=PAPER_PRESET.replace(split_reused_ids=True))
    assert row["split_reused_ids"] is True
    ids = con.execute(
        "select vehicle_id, min(frame_id), max(frame_id), count(*) from tracks"
        " group by 1 order by 1"
    ).fetchall()
    s = SPLIT_ID_STRIDE
    assert ids == [
        (7, 100, 119, 20),
        (8, 270, 299, 30),
        (9, 100, 224, 125),
        (10, 1000, 1200, 201),
        (11, 100, 121, 17),
        (s + 7, 200, 224, 25),
        (s + 8, 300, 319, 20),
        (s + 10, 1500, 1520, 21),
    ]
    # Vehicle 9 follows whichever of 7's runs is there.
    preceding = dict(
        con.execute("select frame_id, preceding from tracks where vehicle_id = 9").fetchall()
    )
    assert {preceding[f] for f in range(100, 120)} == {7}
    assert {preceding[f] for f in range(120, 200)} == {7}  # 7 absent: left as the file says
    assert {preceding[f] for f in range(200, 225)} == {s + 7}
    assert [r[2] for r in _runs(con)] == [7, s + 7, 8, s + 8, 9, 10, s + 10, 11]
    # Rows stay in key order, as the pipeline expects.
    keys = con.execute("select segment, vehicle_id, frame_id from tracks").fetchall()
    assert keys == sorted(keys)


def test_the_manifest_names_targets_with_reused_ids_and_explain_shows_the_runs(
    reused_csv, tmp_path
) -> None:
    out = tmp_path / "b"
    result = runner.invoke(app, ["build", str(reused_csv), "--out", str(out), "--quiet"])
    assert result.exit_code == 0, result.output
    manifest = json.loads((out / "manifest.json").read_text())
    (seg,) = manifest["segments"]
    assert seg["ids_with_gaps"] == 3
    assert seg["targets_with_reused_ids"] == [10]
    assert manifest["funnel"][SEGMENT]["T5"] == 1
    assert "3 vehicle id(s) go back in time or vanish" in " ".join(result.output.split())
    ex = explain_vehicle(out, 10)
    assert ex.is_target
    assert [(r.id_run, r.first_frame, r.last_frame, r.starts_after) for r in ex.id_runs] == [
        (1, 1000, 1200, "start"),
        (2, 1500, 1520, "gap"),
    ]
    shown = runner.invoke(app, ["explain", str(out), "--vehicle", "8"])
    assert shown.exit_code == 0, shown.output
    assert "id 8 has 2 runs" in shown.output
    assert "run 2 (after a step back in time in the file): frames 300-319, 20 rows" in shown.output


def test_a_split_build_from_an_unsplit_database_is_refused(reused_csv, tmp_path) -> None:
    db = tmp_path / "in.duckdb"
    assert runner.invoke(app, ["ingest", str(reused_csv), "--db", str(db)]).exit_code == 0
    result = runner.invoke(
        app,
        ["build", str(db), "--out", str(tmp_path / "b"), "--quiet"]
        + ["--set", "split_reused_ids=true"],
    )
    assert result.exit_code != 0
    assert "ingested with split_reused_ids=False, but this build asks for True" in " ".join(
        result.output.split()
    )
    result = runner.invoke(
        app, ["build", str(db), "--out", str(tmp_path / "c"), "--quiet", "--twin", "csv"]
    )
    assert result.exit_code != 0
    assert "--twin chooses files at ingest; pass it to `ngsim ingest`" in " ".join(
        result.output.split()
    )


# ---------- the real size: a 15-minute synthetic recording, cut at 1,048,575 rows ---------------


@pytest.mark.slow
def test_a_15_minute_recording_cut_at_the_real_row_limit(tmp_path) -> None:
    from ngsim_pipeline.synth import synthesize

    whole = synthesize(tmp_path / "trajectories-0750am-0805am.csv", minutes=15.0, seed=0, fmt="csv")
    assert whole.rows > PAPER_PRESET.spreadsheet_row_limit
    cut = tmp_path / "cut" / "trajectories-0750am-0805am.csv"
    cut.parent.mkdir()
    with whole.path.open("rb") as src, cut.open("wb") as dst:
        for _ in range(PAPER_PRESET.spreadsheet_row_limit + 1):  # the header, then the rows
            dst.write(src.readline())
    # What the cut file holds, read independently: the vehicles whose rows fall short.
    rows = (
        pl.read_csv(cut)
        .group_by("Vehicle_ID")
        .agg(pl.len().alias("n"), pl.col("Total_Frames").first())
    )
    expected_cut = sorted(rows.filter(pl.col("n") != pl.col("Total_Frames"))["Vehicle_ID"])
    assert len(expected_cut) >= 1
    _, row = _load(cut)
    assert row["rows_read"] == 1_048_575
    assert row["truncated_at_row_limit"] is True
    assert row["vehicles_cut"] == expected_cut
    assert row["vehicles"] == rows.height
    warned = integrity_warnings([row], row_limit=1_048_575, max_gap_frames=10)
    assert "holds exactly 1,048,575 data rows, a spreadsheet's row limit" in warned[0]
    assert "NGSIM's .txt twin of this segment is complete" in warned[0]
    _, row = _load(whole.path)
    assert (row["truncated_at_row_limit"], row["vehicles_cut"]) == (False, [])
    assert row["vehicles"] > rows.height


def test_ingest_reads_the_twin_asked_for_and_warns(twins_zip, tmp_path) -> None:
    db = tmp_path / "in.duckdb"
    result = runner.invoke(app, ["ingest", str(twins_zip), "--db", str(db), "--twin", "csv"])
    assert result.exit_code == 0, result.output
    flat = " ".join(result.output.split())
    assert "1 vehicle(s) have not as many rows as their Total_Frames says" in flat
    with duckdb.connect(str(db), read_only=True) as con:
        shape, rows, cut = con.execute(
            "select source_shape, rows, vehicles_cut from ingest_report"
        ).fetchone()
        tables = {t for (t,) in con.execute("show tables").fetchall()}
    assert (shape, rows, cut) == ("csv", 25, [3])
    assert "id_runs" in tables
