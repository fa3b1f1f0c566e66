"""Bad input: a short message naming the file, line or column and what was expected.

Every case also checks that a database written before survives the failed ingest whole.
"""

from __future__ import annotations

import gzip
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli.main import app
from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.ingest import ingest
from tests.ingest_fixtures import (
    COMBINED_HEADER,
    OLD_HEADER,
    combined_line,
    csv_line,
    make_rows,
    txt_line,
    with_location,
    write_csv,
    write_txt,
)

ROWS = make_rows(2, 3)  # 6 rows: data lines 1..6 (txt) or 2..7 (csv, after the header)
TXT = "trajectories-0750am-0805am.txt"
CSV = "trajectories-0750am-0805am.csv"


def _txt(tmp: Path, lines: list[str]) -> Path:
    path = tmp / TXT
    path.write_text("".join(line + "\n" for line in lines))
    return path


def _csv(tmp: Path, lines: list[str], header: str = OLD_HEADER, name: str = CSV) -> Path:
    path = tmp / name
    path.write_text(header + "\n" + "".join(line + "\n" for line in lines))
    return path


def _lines_txt() -> list[str]:
    return [txt_line(r) for r in ROWS]


def _lines_csv() -> list[str]:
    return [csv_line(r) for r in ROWS]


def _replace_field(line: str, index: int, value: str, sep: str = ",") -> str:
    fields = line.split() if sep == " " else line.split(sep)
    fields[index] = value
    return (" " if sep == " " else sep).join(fields)


def _missing_column(tmp):
    return _csv(tmp, _lines_csv(), header=OLD_HEADER.replace(",Space_Hdwy", ",Gap"))


def _bad_value_csv(tmp):
    lines = _lines_csv()
    lines[3] = _replace_field(lines[3], 5, "12.5x")  # Local_Y of data row 4: line 5
    return _csv(tmp, lines)


def _empty_value_csv(tmp):
    lines = _lines_csv()
    lines[1] = _replace_field(lines[1], 11, "")  # v_Vel, line 3
    return _csv(tmp, lines)


def _bad_value_csv_gz(tmp):
    lines = _lines_csv()
    lines[4] = _replace_field(lines[4], 2, '"1,15x"')  # Total_Frames, line 6
    path = tmp / (CSV + ".gz")
    path.write_bytes(gzip.compress((OLD_HEADER + "\r\n" + "\r\n".join(lines) + "\r\n").encode()))
    return path


def _bad_value_txt(tmp):
    lines = _lines_txt()
    lines[2] = _replace_field(lines[2], 4, "abc", sep=" ")  # Local_X, line 3
    return _txt(tmp, lines)


def _blank_line_then_bad_txt(tmp):
    lines = _lines_txt()
    lines[4] = _replace_field(lines[4], 6, "1e", sep=" ")
    return _txt(tmp, lines[:2] + ["", "   "] + lines[2:])  # row 5 is on line 7


def _truncated_txt(tmp):
    lines = _lines_txt()
    path = tmp / TXT
    path.write_text("".join(line + "\n" for line in lines) + lines[0][:40])
    return path


def _truncated_csv(tmp):
    lines = _lines_csv()
    path = tmp / CSV
    path.write_text(OLD_HEADER + "\n" + "".join(x + "\n" for x in lines) + lines[0][:30])
    return path


def _truncated_gz(tmp):
    path = tmp / (TXT + ".gz")
    blob = gzip.compress(("".join(line + "\n" for line in _lines_txt()) * 20000).encode())
    path.write_bytes(blob[: len(blob) // 2])
    return path


def _negative_id(tmp):
    lines = _lines_csv()
    lines[2] = _replace_field(lines[2], 0, "-4")
    return _csv(tmp, lines)


def _id_out_of_range(tmp):
    lines = _lines_csv()
    lines[0] = _replace_field(lines[0], 14, "3000000000")  # Preceeding, line 2
    return _csv(tmp, lines)


def _non_integer_id(tmp):
    lines = _lines_txt()
    lines[5] = _replace_field(lines[5], 1, "12.5", sep=" ")
    return _txt(tmp, lines)


def _empty_file(tmp):
    path = tmp / TXT
    path.write_bytes(b"")
    return path


def _header_only(tmp):
    return _csv(tmp, [])


def _unknown_shape(tmp):
    path = tmp / "notes.txt"
    path.write_text("these are notes, not trajectories\n")
    return path


def _wrong_separator(tmp):
    lines = [x.replace(",", ";") for x in _lines_csv()]
    return _csv(tmp, lines, header=OLD_HEADER.replace(",", ";"))


def _bad_zip(tmp):
    path = tmp / "US-101-LosAngeles-CA.zip"
    path.write_bytes(b"PK\x03\x04" + b"\x00" * 40)
    return path


def _missing_path(tmp):
    return tmp / "nowhere" / TXT


def _unknown_location(tmp):
    rows = with_location(make_rows(1, 3), "us-101")
    rows[1]["location"] = "mars"
    return _csv(tmp, [combined_line(r) for r in rows], header=COMBINED_HEADER, name="c.csv")


CASES = {
    "missing column": (_missing_column, rf"{CSV}, line 1: header lacks column\(s\) space_headway"),
    "unparsable csv": (
        _bad_value_csv,
        rf"{CSV}, line 5, column Local_Y: expected a number, got '12.5x'",
    ),
    "unparsable csv.gz": (
        _bad_value_csv_gz,
        rf"{CSV}.gz, line 6, column Total_Frames: expected a number, got '1,15x'",
    ),
    "empty value": (
        _empty_value_csv,
        rf"{CSV}, line 3, column v_Vel: empty value, expected a number",
    ),
    "unparsable txt": (
        _bad_value_txt,
        rf"{TXT}, line 3, column 5 \(local_x\): expected a number, got 'abc'",
    ),
    "blank lines counted": (
        _blank_line_then_bad_txt,
        rf"{TXT}, line 7, column 7 \(global_x\): expected a number, got '1e'",
    ),
    "truncated txt": (
        _truncated_txt,
        rf"{TXT}, line 7: expected 18 whitespace-separated fields, found \d+ \(the file ends",
    ),
    "truncated csv": (
        _truncated_csv,
        rf"{CSV}, line 8: expected 18 comma-separated fields, found \d+",
    ),
    "truncated gz": (
        _truncated_gz,
        rf"{TXT}.gz: could not be read: IO Error: Unexpected end of GZIP stream$",
    ),
    "negative id": (
        _negative_id,
        rf"{CSV}, line 4, column Vehicle_ID: expected a non-negative id, got '-4'",
    ),
    "id out of range": (
        _id_out_of_range,
        rf"{CSV}, line 2, column Preceeding: expected an integer within ±2147483647, got",
    ),
    "non-integer id": (
        _non_integer_id,
        rf"{TXT}, line 6, column 2 \(frame_id\): expected an integer, got '12.5'",
    ),
    "empty file": (_empty_file, rf"{TXT}: not an NGSIM file: the file is empty"),
    "header only": (_header_only, rf"{CSV}: no data rows after the header"),
    "unknown shape": (_unknown_shape, r"notes.txt: not an NGSIM file: line 1 is neither"),
    "wrong separator": (
        _wrong_separator,
        rf"{CSV}, line 1: columns are separated by ';', expected ','",
    ),
    "unreadable zip": (_bad_zip, r"US-101-LosAngeles-CA.zip: not a readable zip archive"),
    "missing path": (_missing_path, rf"nowhere/{TXT}: no such file or folder"),
    "unknown location": (
        _unknown_location,
        r"c.csv, line 3, column Location: expected one of us-101",
    ),
}


@pytest.fixture
def old_db(tmp_path: Path) -> tuple[Path, bytes]:
    """A database from an earlier, good ingest."""
    db = tmp_path / "out.duckdb"
    good = write_txt(tmp_path / "trajectories-0805am-0820am.txt", make_rows(1, 2))
    ingest([good], db)
    return db, db.read_bytes()


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_names_where_and_keeps_old_db(tmp_path: Path, old_db, case):
    make, pattern = CASES[case]
    bad_dir = tmp_path / "in"
    bad_dir.mkdir()
    path = make(bad_dir)
    db, before = old_db
    with pytest.raises(NgsimError, match=pattern):
        ingest([path], db)
    assert db.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["out.duckdb", "in", "trajectories-0805am-0820am.txt"]
    )


def test_cli_error_is_one_line_and_exit_code_1(tmp_path: Path, old_db):
    db, before = old_db
    path = _bad_value_csv(tmp_path)
    res = CliRunner().invoke(app, ["ingest", str(path), "--db", str(db), "--no-progress"])
    assert res.exit_code == 1
    assert "Traceback" not in res.output
    assert "line 5, column Local_Y: expected a number" in res.output.replace("\n", " ")
    assert db.read_bytes() == before


def test_csv_in_folder_that_is_no_ngsim_is_skipped_not_fatal(tmp_path: Path):
    folder = tmp_path / "US-101"
    folder.mkdir()
    write_csv(folder / CSV, ROWS)
    (folder / "empty.txt").write_bytes(b"")
    res = ingest([folder], tmp_path / "x.duckdb")
    assert res.skipped == ("US-101/empty.txt (the file is empty)",)


def test_folder_without_ngsim_files_is_an_error(tmp_path: Path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "a.md").write_text("# hello\n")
    with pytest.raises(NgsimError, match=r"no NGSIM file among the inputs \(docs/a.md"):
        ingest([tmp_path / "docs"], tmp_path / "x.duckdb")


def test_error_while_showing_progress_is_the_same_error(tmp_path: Path):
    path = _bad_value_txt(tmp_path)
    with pytest.raises(NgsimError, match=r"line 3, column 5 \(local_x\)"):
        ingest([path], tmp_path / "x.duckdb", on_progress=lambda *args: None)
    assert not (tmp_path / "x.duckdb").exists()
