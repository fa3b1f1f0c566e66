"""`ngsim sql` streams its result: every format written batch by batch, cut, stopped, fed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import polars as pl
import pytest
from typer.testing import CliRunner

from cli.main import app
from ngsim_pipeline.build import build
from ngsim_pipeline.inspect import BATCH_ROWS, Build, open_build

runner = CliRunner()
# More rows than two batches, with a NULL and a text column, in a fixed order.
QUERY = (
    "select range as i, case when range % 7 = 0 then null else range * 0.5 end as half,"
    f" 'r' || range as name from range({2 * BATCH_ROWS + 123}) order by range"
)
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def built(input_csv, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sql") / "b"
    build([input_csv], out, progress=False)
    return out


def sql(*args: str, **kw):
    return runner.invoke(app, ["sql", *args], **kw)


def whole(built: Path, query: str = QUERY) -> pl.DataFrame:
    with open_build(built) as b:
        return b.sql(query)


def test_csv_and_json_streamed_over_several_batches_are_the_whole_result(built: Path):
    frame = whole(built)
    assert frame.height > 2 * BATCH_ROWS
    as_csv = sql(str(built), QUERY, "--format", "csv")
    assert as_csv.exit_code == 0, as_csv.output
    assert as_csv.stdout == frame.write_csv()
    as_json = sql(str(built), QUERY, "--format", "json")
    assert as_json.exit_code == 0, as_json.output
    assert as_json.stdout == json.dumps(frame.to_dicts(), default=str, indent=2) + "\n"
    assert json.loads(as_json.stdout)[7] == {"i": 7, "half": None, "name": "r7"}


def test_empty_results_keep_their_shape(built: Path):
    empty = "select 1 as a, 'x' as b where false"
    assert sql(str(built), empty, "--format", "csv").stdout == "a,b\n"
    assert sql(str(built), empty, "--format", "json").stdout == "[]\n"
    assert sql(str(built), "set threads = 1", "--format", "csv").stdout == ""


def test_max_rows_cuts_every_format(built: Path):
    frame = whole(built).head(BATCH_ROWS + 5)  # the cut falls inside the second batch
    n = str(frame.height)
    assert sql(str(built), QUERY, "--format", "csv", "--max-rows", n).stdout == frame.write_csv()
    as_json = sql(str(built), QUERY, "--format", "json", "--max-rows", n).stdout
    assert json.loads(as_json) == json.loads(json.dumps(frame.to_dicts(), default=str))
    assert sql(str(built), QUERY, "--format", "csv", "--max-rows", "0").stdout == "i,half,name\n"
    table = sql(str(built), QUERY, "--max-rows", "3").stdout
    assert "│ r2 " in table and "│ r3 " not in table
    assert f"({2 * BATCH_ROWS + 123:,} rows, 3 shown)" in table


def test_a_table_counts_a_huge_result_only_so_far(built: Path):
    result = sql(str(built), "select range from range(1000000000000)")
    assert result.exit_code == 0, result.output
    assert "(first 50 rows shown; the result has more than 1,000,000 rows)" in result.stdout


def test_stream_hands_back_batches_before_the_result_is_complete(built: Path):
    """A result of 10**12 rows: its first batch comes at once (a whole result never would)."""
    with open_build(built) as b:
        result = b.stream("select range from range(1000000000000)")
        first = next(result.batches)
        assert result.columns == ["range"] and first.num_rows == BATCH_ROWS
        assert first.column(0).to_pylist()[:3] == [0, 1, 2]


def test_the_query_comes_from_a_file_or_stdin(built: Path, tmp_path: Path):
    query = tmp_path / "q.sql"
    query.write_text("-- the vehicles\nselect 41 + 1 as answer\n")
    assert sql(str(built), "--file", str(query), "--format", "csv").stdout == "answer\n42\n"
    piped = sql(str(built), "-", "--format", "csv", input="select 'in' as via\n")
    assert piped.stdout == "via\nin\n"


def test_a_query_that_starts_with_a_comment_is_not_an_option(built: Path):
    result = sql(str(built), "-- count the tables\nselect 2 as two", "--format", "csv")
    assert result.exit_code == 0, result.output
    assert result.stdout == "two\n2\n"
    assert sql(str(built), "--comment select 3 as three", "--format", "csv").stdout == ""
    mistyped = sql(str(built), "select 1", "--formt", "csv")
    assert mistyped.exit_code == 2 and "No such option: --formt" in mistyped.output


def test_timeout_interrupts_the_query_in_one_line(built: Path):
    result = sql(str(built), "select count(*) from range(100000000000000)", "--timeout", "0.5")
    assert result.exit_code == 1
    assert result.stderr == "error: the query ran past --timeout 0.5 s and was stopped\n"


def test_ctrl_c_stops_the_query_with_exit_130_and_one_line(built: Path, monkeypatch):
    started = threading.Event()
    real_stream = Build.stream

    def stream(self, query, *args):
        started.set()
        return real_stream(self, query, *args)

    monkeypatch.setattr(Build, "stream", stream)

    def press_ctrl_c() -> None:
        if started.wait(30):
            threading.Event().wait(0.5)  # let DuckDB get going
            os.kill(os.getpid(), signal.SIGINT)

    threading.Thread(target=press_ctrl_c, daemon=True).start()
    result = sql(str(built), "select count(*) from range(100000000000000)")
    assert result.exit_code == 130, result.output
    assert result.stderr == "error: interrupted\n"
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_reader_that_stops_early_stops_the_query_quietly(built: Path):
    """`| head`: the closed pipe ends the command quietly (exit 1, as rich's table does)."""
    query = "select range from range(10000000)"
    command = [sys.executable, "-m", "cli.main", "sql", str(built), query, "--format", "csv"]
    proc = subprocess.Popen(command, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout.readline() == b"range\n" and proc.stdout.readline() == b"0\n"
    proc.stdout.close()
    assert proc.wait(timeout=120) == 1
    assert proc.stderr.read() == b""


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["select 1", "--max-rows", "-1"], "--max-rows expects a count >= 0, got -1"),
        (["select 1", "--timeout", "0"], "--timeout expects a number of seconds > 0, got 0"),
        (["select 1", "--timeout", "nan"], "--timeout expects a number of seconds > 0, got nan"),
        (["--file", "/nonexistent/q.sql"], "--file /nonexistent/q.sql: cannot be read"),
        (["select 1", "--file", "q.sql"], "give the query as an argument or with --file, not both"),
        ([], "no query: give one as an argument, with --file PATH, or - for stdin"),
    ],
)
def test_bad_query_options_are_refused_in_one_line(built: Path, args, message):
    result = sql(str(built), *args)
    assert result.exit_code == 1
    assert len(result.stderr.splitlines()) == 1 and message in result.stderr
