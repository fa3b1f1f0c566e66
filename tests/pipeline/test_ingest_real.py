"""The real combined-CSV rows in tests/data/real/, checked against a csv-module reading."""

from __future__ import annotations

import csv
import hashlib
from collections import defaultdict
from pathlib import Path

import duckdb
import pytest

from ngsim_pipeline.ingest import load_tracks

# Shipped with the repository (source and licence in tests/data/real/README.md).
FILE = Path(__file__).resolve().parents[1] / "data" / "real" / "peachtree-combined-10000.csv"
SHA256 = "a311ba2d93d7b9c27c87e5f528b8658dabbbafc27086c2d1d75bc07311968cdb"


def _number(text: str) -> float:
    return float(text.replace(",", ""))


@pytest.fixture(scope="module")
def independent() -> dict:
    """Recordings, vehicles and repeated (Vehicle_ID, Frame_ID) pairs, by the csv module."""
    with FILE.open(newline="", encoding="utf-8-sig") as fh:
        rows = list(csv.DictReader(fh))
    recordings: dict[int, list[dict]] = defaultdict(list)
    for row in rows:
        start = int(_number(row["Global_Time"])) - 100 * int(row["Frame_ID"])
        recordings[start].append(row)
    pairs: dict[tuple[str, str], int] = defaultdict(int)
    for row in rows:
        pairs[(row["Vehicle_ID"], row["Frame_ID"])] += 1
    return {"rows": rows, "recordings": dict(sorted(recordings.items())), "pairs": pairs}


@pytest.fixture(scope="module")
def loaded():
    con = duckdb.connect()
    result = load_tracks(con, [FILE])
    yield con, result
    con.close()


def test_recordings_named_in_time_order(independent, loaded):
    _, result = loaded
    starts = list(independent["recordings"])
    assert len(starts) == 2
    by_name = {r["segment"]: r for r in result.report.iter_rows(named=True)}
    assert sorted(by_name) == ["peachtree/r1", "peachtree/r2"]
    for name, start in zip(("peachtree/r1", "peachtree/r2"), starts, strict=True):
        rows = independent["recordings"][start]
        assert by_name[name]["rows"] == len(rows)
        assert by_name[name]["vehicles"] == len({r["Vehicle_ID"] for r in rows})
        assert by_name[name]["lanes"] == sorted({int(r["Lane_ID"]) for r in rows})
        assert by_name[name]["first_frame"] == min(int(r["Frame_ID"]) for r in rows)
        assert by_name[name]["conflicting_rows"] == 0
    assert sorted(r["vehicles"] for r in by_name.values()) == [95, 134]  # tests/data/real/README.md


def test_ids_reused_across_recordings_stay_apart(independent, loaded):
    con, _ = loaded
    repeated = {k for k, n in independent["pairs"].items() if n > 1}
    assert len(repeated) == 24  # tests/data/real/README.md
    n = con.execute(
        "select count(*) from (select vehicle_id, frame_id from tracks"
        " group by all having count(distinct segment) = 2)"
    ).fetchone()[0]
    assert n == len(repeated)
    assert con.execute("select count(distinct (segment, vehicle_id)) from tracks").fetchone() == (
        229,
    )


def test_every_value_matches_the_csv_module(independent, loaded):
    con, _ = loaded
    cols = (
        "vehicle_id", "frame_id", "total_frames", "global_time", "local_x", "local_y",
        "global_x", "global_y", "v_length", "v_width", "v_class", "v_vel", "v_acc",
        "lane_id", "preceding", "following", "space_headway", "time_headway",
    )  # fmt: skip
    names = {c: c for c in cols} | {
        "v_length": "v_length", "v_width": "v_Width", "v_class": "v_Class", "v_vel": "v_Vel",
        "v_acc": "v_Acc", "lane_id": "Lane_ID", "preceding": "Preceding",
        "following": "Following", "space_headway": "Space_Headway",
        "time_headway": "Time_Headway",
    }  # fmt: skip
    header = independent["rows"][0].keys()
    lookup = {c: next(h for h in header if h.lower() == names[c].lower()) for c in cols}
    expected = sorted(tuple(_number(r[lookup[c]]) for c in cols) for r in independent["rows"])
    got = sorted(con.execute(f"select {', '.join(cols)} from tracks").fetchall())
    assert [tuple(float(v) for v in row) for row in got] == expected
    # "1,156" and "9,999.99" were quoted with thousands separators in the file.
    assert con.execute("select count(*) from tracks where total_frames = 1156").fetchone()[0] > 0


def test_the_file_is_the_one_its_readme_names():
    assert hashlib.sha256(FILE.read_bytes()).hexdigest() == SHA256
