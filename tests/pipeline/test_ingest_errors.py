"""Bad input: a short message naming the file, line or column and what was expected.

Every case also checks that a database written before survives the failed ingest whole.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli.main import app
from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.ingest import ingest
from tests.support.ingest_error_cases import CASES, CSV, ROWS, bad_value_csv, bad_value_txt
from tests.support.ingest_fixtures import make_rows, write_csv, write_txt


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
    path = bad_value_csv(tmp_path)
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
    path = bad_value_txt(tmp_path)
    with pytest.raises(NgsimError, match=r"line 3, column 5 \(local_x\)"):
        ingest([path], tmp_path / "x.duckdb", on_progress=lambda *args: None)
    assert not (tmp_path / "x.duckdb").exists()
