"""`ngsim ingest`: every shape and compression, segment names, the fault rules, atomic writes."""

from __future__ import annotations

import hashlib
import threading
import zipfile
from pathlib import Path

import duckdb
import pytest
from typer.testing import CliRunner

from cli.main import app
from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.ingest import ingest, load_tracks
from tests.support.ingest_fixtures import (
    COLUMNS,
    I80_T0,
    NEW_HEADER,
    US101_T0,
    make_rows,
    txt_line,
    with_location,
    write_combined,
    write_csv,
    write_txt,
)

TYPES = {
    "segment": "VARCHAR",
    "location": "VARCHAR",
    **{c: "DOUBLE" for c in COLUMNS},
    **{
        c: "INTEGER"
        for c in ("vehicle_id", "frame_id", "total_frames", "v_class", "lane_id")
        + ("preceding", "following")
    },
    "global_time": "BIGINT",
}


def _load(inputs, **kw):
    con = duckdb.connect()
    result = load_tracks(con, inputs, **kw)
    return con, result


def _tracks(con, segment=None) -> list[dict]:
    sql = "select * from tracks" + (" where segment = $s" if segment else "")
    cur = con.execute(sql, {"s": segment} if segment else {})
    names = [d[0] for d in cur.description]
    return [dict(zip(names, row, strict=True)) for row in cur.fetchall()]


def _expected(rows, segment, location) -> list[dict]:
    out = [{"segment": segment, "location": location, **{c: r[c] for c in COLUMNS}} for r in rows]
    return sorted(out, key=lambda r: (r["segment"], r["vehicle_id"], r["frame_id"]))


@pytest.mark.parametrize(
    ("writer", "file_name", "shape"),
    [
        (lambda p, r: write_txt(p, r), "trajectories-0750am-0805am.txt", "txt"),
        (lambda p, r: write_txt(p, r, gz=True), "trajectories-0750am-0805am.txt.gz", "txt"),
        (lambda p, r: write_txt(p, r, newline="\r\n"), "trajectories-0750am-0805am.txt", "txt"),
        (lambda p, r: write_csv(p, r), "trajectories-0750am-0805am.csv", "csv"),
        (lambda p, r: write_csv(p, r, header=NEW_HEADER), "trajectories-0750am-0805am.csv", "csv"),
        (lambda p, r: write_csv(p, r, gz=True), "trajectories-0750am-0805am.csv.gz", "csv"),
    ],
    ids=["txt", "txt.gz", "txt-crlf", "csv-old-header", "csv-new-header", "csv.gz"],
)
def test_per_segment_shapes_read_back_every_value(tmp_path: Path, writer, file_name, shape):
    rows = make_rows(3, 4)
    path = writer(tmp_path / file_name, list(reversed(rows)))  # any row order
    con, result = _load([path])
    assert _tracks(con) == _expected(rows, "us-101/0750am-0805am", "us-101")
    assert [f.shape for f in result.files] == [shape]
    assert result.files[0].name == file_name
    assert result.files[0].size == path.stat().st_size
    types = dict(con.execute("select column_name, column_type from (describe tracks)").fetchall())
    assert types == TYPES


def test_combined_csv_recovers_and_names_recordings(tmp_path: Path):
    us = make_rows(3, 4, t0=US101_T0, total_frames=1156)  # "1,156" once exported
    # A second US-101 recording 15 minutes later reuses the same ids and frames.
    us2 = make_rows(2, 4, t0=US101_T0 + 15 * 60 * 1000)
    i80 = make_rows(2, 3, t0=I80_T0, first_vehicle=7)
    pt1 = make_rows(2, 3, t0=1163018600)  # 10-digit: no epoch time
    pt2 = make_rows(1, 3, t0=1163018600 + 11700)
    rows = (
        with_location(us, "us-101")
        + with_location(us2, "us-101")
        + with_location(i80, "i-80")
        + with_location(pt2, "peachtree")
        + with_location(pt1, "peachtree")
    )
    path = write_combined(tmp_path / "combined.csv", rows)
    assert path.read_bytes().startswith(b"\xef\xbb\xbf") and b'"1,156"' in path.read_bytes()
    con, result = _load([path])
    report = {r["segment"]: r for r in result.report.iter_rows(named=True)}
    assert sorted(report) == [
        "i-80/0400pm-0415pm",
        "peachtree/r1",
        "peachtree/r2",
        "us-101/0750am-0805am",
        "us-101/0805am-0820am",
    ]
    assert _tracks(con, "us-101/0750am-0805am") == _expected(us, "us-101/0750am-0805am", "us-101")
    assert _tracks(con, "us-101/0805am-0820am") == _expected(us2, "us-101/0805am-0820am", "us-101")
    assert _tracks(con, "peachtree/r1") == _expected(pt1, "peachtree/r1", "peachtree")
    assert _tracks(con, "peachtree/r2") == _expected(pt2, "peachtree/r2", "peachtree")
    assert {r["source_shape"] for r in report.values()} == {"combined"}
    assert report["us-101/0750am-0805am"]["vehicles"] == 3
    assert report["us-101/0805am-0820am"]["vehicles"] == 2
    # Same (vehicle_id, frame_id) in two recordings is no conflict.
    assert all(r["conflicting_rows"] == 0 for r in report.values())


def test_combined_location_keeps_one_site(tmp_path: Path):
    rows = with_location(make_rows(2, 3), "us-101") + with_location(
        make_rows(2, 3, t0=I80_T0), "i-80"
    )
    path = write_combined(tmp_path / "all.csv.gz", rows, gz=True)
    con, result = _load([path], location="I-80")
    assert result.report["segment"].to_list() == ["i-80/0400pm-0415pm"]
    assert con.execute("select count(*) from tracks").fetchone()[0] == 6


def test_two_recordings_with_one_name_are_an_error(tmp_path: Path):
    rows = with_location(make_rows(1, 2), "us-101") + with_location(
        make_rows(1, 2, t0=US101_T0 + 60_000, first_vehicle=5), "us-101"
    )
    path = write_combined(tmp_path / "c.csv", rows)
    with pytest.raises(NgsimError, match=r"both be named us-101/0750am-0805am"):
        _load([path])


@pytest.mark.parametrize(
    ("relpath", "kw", "segment"),
    [
        ("trajectories-0400-0415.txt", {}, "i-80/0400pm-0415pm"),
        ("trajectories-0515pm-0530pm.txt", {}, "i-80/0515pm-0530pm"),
        ("i80-1600-1615.txt", {}, "i-80/0400pm-0415pm"),
        ("us101-0750-0805.txt", {}, "us-101/0750am-0805am"),
        ("US-101-LosAngeles-CA/vehicle-trajectory-data/mine.txt", {}, "us-101/mine"),
        ("I-80-Emeryville-CA/trajectories-0400-0415.txt", {}, "i-80/0400pm-0415pm"),
        ("data/mine.txt", {"location": "lankershim"}, "lankershim/mine"),
        ("trajectories-0750am-0805am.txt", {"location": "i-80"}, "i-80/0750am-0805am"),
        ("data/mine.txt", {"segment": "us-101/first"}, "us-101/first"),
        ("data/mine.txt", {"segment": "first", "location": "i-80"}, "i-80/first"),
    ],
)
def test_per_segment_names(tmp_path: Path, relpath, kw, segment):
    path = tmp_path / relpath
    path.parent.mkdir(parents=True, exist_ok=True)
    write_txt(path, make_rows(1, 2))
    _, result = _load([path], **kw)
    assert result.report["segment"].to_list() == [segment]


def test_unknown_site_asks_for_location(tmp_path: Path):
    (tmp_path / "data").mkdir()
    path = write_txt(tmp_path / "data" / "mine.txt", make_rows(1, 2))
    with pytest.raises(NgsimError, match=r"mine.txt: cannot tell which site.*--location"):
        _load([path])


def test_folder_and_zip_expand_and_skip_what_is_no_ngsim(tmp_path: Path):
    seg1, seg2, seg3 = make_rows(2, 3), make_rows(3, 2, t0=US101_T0 + 1), make_rows(1, 3)
    inner = tmp_path / "src" / "us-101-vehicle-trajectory-data" / "0750am-0805am"
    inner.mkdir(parents=True)
    write_txt(inner / "trajectories-0750am-0805am.txt", seg1)
    write_csv(inner / "trajectories-0750am-0805am.csv", seg1)  # the twin NGSIM ships
    (inner / "README.pdf").write_bytes(b"%PDF-1.4\x00\x01binary")
    write_csv(tmp_path / "src" / "trajectories-0805am-0820am.csv", seg2)
    archive = tmp_path / "US-101-LosAngeles-CA.zip"
    with zipfile.ZipFile(archive, "w") as zf:
        for file in sorted((tmp_path / "src").rglob("*")):
            if file.is_file():
                zf.write(file, file.relative_to(tmp_path / "src").as_posix())
    folder = tmp_path / "more"
    folder.mkdir()
    write_txt(folder / "trajectories-0820am-0835am.txt.gz", seg3, gz=True)
    (folder / "notes.txt").write_text("these are my notes\n")
    con, result = _load([archive, folder])
    assert result.report["segment"].to_list() == [
        "us-101/0750am-0805am",
        "us-101/0805am-0820am",
        "us-101/0820am-0835am",
    ]
    assert [f.name for f in result.files] == [
        "US-101-LosAngeles-CA.zip:trajectories-0805am-0820am.csv",
        "US-101-LosAngeles-CA.zip:us-101-vehicle-trajectory-data/0750am-0805am/"
        "trajectories-0750am-0805am.txt",
        "more/trajectories-0820am-0835am.txt.gz",
    ]
    skipped = " | ".join(result.skipped)
    assert "README.pdf" in skipped and "notes.txt" in skipped
    assert "trajectories-0750am-0805am.csv (twin of" in skipped
    assert _tracks(con, "us-101/0820am-0835am") == _expected(seg3, "us-101/0820am-0835am", "us-101")


def test_duplicates_dropped_and_conflicts_keep_first_in_input_order(tmp_path: Path):
    rows = make_rows(2, 3)
    dup = dict(rows[1])  # equal in every column
    changed = {**rows[4], "local_x": 99.5}  # same key, different row
    (tmp_path / "a").mkdir()
    first = write_csv(tmp_path / "a" / "trajectories-0750am-0805am.csv", [changed, *rows, dup])
    # A second file of the same segment repeats one row exactly, after the first file.
    second = write_csv(tmp_path / "trajectories-0750am-0805am.csv", [rows[0]])
    con, result = _load([first, second])
    report = result.report.row(0, named=True)
    assert report["rows_read"] == len(rows) + 3
    assert report["duplicate_rows_dropped"] == 2
    assert report["conflicting_rows"] == 1
    assert report["conflicting_keys"] == 1
    assert report["rows"] == len(rows)
    assert report["source_files"] == ["trajectories-0750am-0805am.csv"] * 2
    kept = list(rows)
    kept[4] = changed  # the changed row came first in input order
    assert _tracks(con) == _expected(kept, "us-101/0750am-0805am", "us-101")


def test_report_summarises_each_segment(tmp_path: Path):
    rows = make_rows(4, 3)
    path = write_txt(tmp_path / "trajectories-0805am-0820am.txt", rows)
    con, result = _load([path])
    rep = result.report.row(0, named=True)
    assert rep["rows"] == 12 and rep["vehicles"] == 4
    assert rep["first_frame"] == min(r["frame_id"] for r in rows)
    assert rep["last_frame"] == max(r["frame_id"] for r in rows)
    assert rep["lanes"] == sorted({r["lane_id"] for r in rows})
    stored = con.execute("select segment, rows, vehicles, lanes from ingest_report").fetchall()
    assert stored == [("us-101/0805am-0820am", 12, 4, rep["lanes"])]


def test_ingest_writes_database_and_replaces_it_whole(tmp_path: Path):
    db = tmp_path / "tracks.duckdb"
    one = write_txt(tmp_path / "trajectories-0750am-0805am.txt", make_rows(2, 2))
    ingest([one], db)
    two = write_txt(tmp_path / "trajectories-0805am-0820am.txt", make_rows(3, 2))
    ingest([two], db)
    with duckdb.connect(str(db), read_only=True) as con:
        assert con.execute("select distinct segment from tracks").fetchall() == [
            ("us-101/0805am-0820am",)
        ]
        assert con.execute("select count(*) from ingest_report").fetchone()[0] == 1
        files = con.execute("select name, size, sha256, shape from ingest_files").fetchall()
        assert files == [
            (two.name, two.stat().st_size, hashlib.sha256(two.read_bytes()).hexdigest(), "txt")
        ]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["tracks.duckdb", one.name, two.name]
    )


def test_load_tracks_replaces_tables_in_an_open_connection(tmp_path: Path):
    con = duckdb.connect()
    load_tracks(con, [write_txt(tmp_path / "us101-0750-0805.txt", make_rows(1, 2))])
    load_tracks(con, [write_txt(tmp_path / "us101-0805-0820.txt", make_rows(2, 2))])
    assert con.execute("select count(*), count(distinct segment) from tracks").fetchone() == (4, 1)
    tables = {t for (t,) in con.execute("select table_name from duckdb_tables()").fetchall()}
    assert tables == {"tracks", "ingest_report", "id_runs"}


def test_cli_ingest_prints_summary(tmp_path: Path):
    path = write_txt(tmp_path / "trajectories-0750am-0805am.txt", make_rows(2, 2))
    db = tmp_path / "out.duckdb"
    res = CliRunner().invoke(app, ["ingest", str(path), "--db", str(db), "--no-progress"])
    assert res.exit_code == 0, res.output
    assert "us-101/0750am-0805am" in res.output
    assert db.exists()


def test_sorted_file_with_faults_keeps_first_in_input_order(tmp_path: Path):
    # Already in (vehicle_id, frame_id) order, so the rows are kept where they were read.
    rows = make_rows(2, 3)
    changed = {**rows[2], "v_vel": 1.5}
    lines = [rows[0], rows[1], rows[1], rows[2], changed, *rows[3:]]
    path = write_txt(tmp_path / "trajectories-0750am-0805am.txt", lines)
    con, result = _load([path])
    rep = result.report.row(0, named=True)
    assert (rep["rows_read"], rep["rows"]) == (8, 6)
    assert (rep["duplicate_rows_dropped"], rep["conflicting_rows"], rep["conflicting_keys"]) == (
        1,
        1,
        1,
    )
    assert _tracks(con) == _expected(rows, "us-101/0750am-0805am", "us-101")


def test_tabs_and_runs_of_spaces_in_text(tmp_path: Path):
    rows = make_rows(2, 2)
    text = "".join("\t" + "  \t ".join(txt_line(r).split()) + " \t\n" for r in rows)
    path = tmp_path / "trajectories-0805am-0820am.txt"
    path.write_text(text + "\n   \n")  # blank lines at the end are no rows
    con, _ = _load([path])
    assert _tracks(con) == _expected(rows, "us-101/0805am-0820am", "us-101")


def test_input_files_carry_size_and_sha256(tmp_path: Path):
    path = write_csv(tmp_path / "trajectories-0750am-0805am.csv.gz", make_rows(1, 2), gz=True)
    _, result = _load([path])
    (info,) = result.files
    assert info.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    assert (info.name, info.size, info.shape) == (path.name, path.stat().st_size, "csv")


def test_segment_option_rules(tmp_path: Path):
    a = write_txt(tmp_path / "a.txt", make_rows(1, 2))
    b = write_txt(tmp_path / "b.txt", make_rows(1, 2))
    with pytest.raises(NgsimError, match=r"--segment names one recording, but 2 files"):
        _load([a, b], segment="us-101/x")
    comb = write_combined(tmp_path / "c.csv", with_location(make_rows(1, 2), "us-101"))
    with pytest.raises(NgsimError, match=r"--segment does not apply to the combined CSV c.csv"):
        _load([comb], segment="us-101/x")
    with pytest.raises(NgsimError, match=r"unknown location 'mars'"):
        _load([a], location="mars")
    with pytest.raises(NgsimError, match=r"segment us-101/0750am-0805am comes from inputs of"):
        _load([comb, write_txt(tmp_path / "trajectories-0750am-0805am.txt", make_rows(1, 2))])


def test_progress_reports_each_file_and_its_rows_read(tmp_path: Path):
    path = write_txt(tmp_path / "trajectories-0750am-0805am.txt", make_rows(3, 4))
    con = duckdb.connect()
    calls: list[tuple[str, float, float | None, str]] = []
    load_tracks(con, [path], on_progress=lambda *args: calls.append(args))
    steps = list(dict.fromkeys(step for step, *_ in calls))
    assert steps == ["trajectories-0750am-0805am.txt", "segments, faults, order"]
    last = [c for c in calls if c[0] == steps[0]][-1]
    assert last[1:3] == (100.0, 100.0) and last[3].startswith("12 rows, ")
    assert all(0.0 <= done <= 100.0 and total == 100.0 for _, done, total, _ in calls)
    assert con.execute("select count(*) from tracks").fetchone()[0] == 12


def test_rich_progress_shows_rows_read_on_stderr(tmp_path: Path, capsys):
    from cli._progress import rich_progress

    path = write_txt(tmp_path / "trajectories-0750am-0805am.txt", make_rows(3, 4))
    with rich_progress(True) as on_progress:
        load_tracks(duckdb.connect(), [path], on_progress=on_progress)
    captured = capsys.readouterr()
    assert "12 rows" in captured.err and "12 rows" not in captured.out
    with rich_progress(False) as on_progress:
        assert on_progress is None


def test_interrupt_while_polling_joins_the_work_before_it_unwinds():
    from ngsim_pipeline.ingest.load import run_polled

    interrupted = threading.Event()
    finished = threading.Event()

    class Polled:  # what run_polled asks of a connection
        def query_progress(self) -> float:
            return 50.0

        def interrupt(self) -> None:
            interrupted.set()

    def work() -> int:
        interrupted.wait(10)  # a query that runs until DuckDB is told to stop
        finished.set()
        raise RuntimeError("INTERRUPT Error: Interrupted!")

    def on_progress(step: str, done: float, total: float | None, detail: str = "") -> None:
        if done > 0:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_polled(Polled(), on_progress, "a file", work)
    assert interrupted.is_set() and finished.is_set()  # the work ended before the unwind
