"""Small input faults that are not refusals: a file given twice, told and read once."""

from __future__ import annotations

from pathlib import Path

import duckdb

from ngsim_pipeline.ingest import ingest
from tests.support.ingest_fixtures import make_rows, txt_line

STEM = "trajectories-0750am-0805am"


def _txt(folder: Path, rows: list[dict]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{STEM}.txt"
    path.write_text("".join(txt_line(r) + "\n" for r in rows))
    return path


def _tracks(db: Path) -> list[tuple]:
    with duckdb.connect(str(db), read_only=True) as con:
        return con.execute("select * from tracks order by all").fetchall()


def test_a_file_given_twice_is_read_once_and_said_so(tmp_path: Path):
    path = _txt(tmp_path / "raw", make_rows(2, 3))
    link = tmp_path / "link.txt"
    link.symlink_to(path)
    once = ingest([path], tmp_path / "once.duckdb")
    for inputs in ([path, path], [path, link], [tmp_path / "raw", path]):
        twice = ingest(inputs, tmp_path / "twice.duckdb")
        assert len(twice.skipped) == 1 and "given twice: read once" in twice.skipped[0]
        assert twice.report["duplicate_rows_dropped"].to_list() == [0]
        assert [f.sha256 for f in twice.files] == [f.sha256 for f in once.files]
        assert _tracks(tmp_path / "twice.duckdb") == _tracks(tmp_path / "once.duckdb")


def test_two_copies_are_still_two_files(tmp_path: Path):
    """Equal bytes in two files is data (the rows count as duplicates), not a repeated path."""
    rows = make_rows(2, 3)
    a, b = _txt(tmp_path / "a", rows), _txt(tmp_path / "b", rows)
    both = ingest([a, b], tmp_path / "t.duckdb")
    assert both.skipped == () and both.report["duplicate_rows_dropped"].to_list() == [6]
