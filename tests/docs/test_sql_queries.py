"""The queries of docs/sql.md run on a small build and answer what the relations hold."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli.main import app
from ngsim_pipeline.build import build
from ngsim_pipeline.params import BuildParams
from tests.docs.pages import DOCS, blocks, command_lines, ngsim_commands, section
from tests.support.segment_files import case_tracks, write_segment_csv

PAGE = DOCS / "sql.md"


@pytest.fixture(scope="module")
def us101(tmp_path_factory: pytest.TempPathFactory) -> Path:
    raw = write_segment_csv(
        case_tracks("slot_ties_smaller_id_and_duplicates"), tmp_path_factory.mktemp("raw")
    )
    out = tmp_path_factory.mktemp("work") / "us101"
    build([raw], out, params=BuildParams().replace(val_size=0.25), progress=False)
    return out


def _queries() -> list[list[str]]:
    """The commands of the bash blocks of the page's "Useful queries" section."""
    body = section(PAGE, "Useful queries")
    bash = [part.split("```", 1)[0] for part in body.split("```bash\n")[1:]]
    lines = [line for b in bash for line in command_lines(b, console=False)]
    return [argv for line in lines for argv in ngsim_commands(line)]


def test_the_page_shows_queries() -> None:
    queries = _queries()
    assert len(queries) >= 5 and all(q[:2] == ["sql", "us101"] for q in queries)


@pytest.mark.parametrize("argv", _queries(), ids=lambda a: a[2][:60])
def test_each_query_runs(us101: Path, argv: list[str], monkeypatch) -> None:
    monkeypatch.chdir(us101.parent)
    result = CliRunner().invoke(app, argv)
    assert result.exit_code == 0, result.output
    assert result.output.strip()


def test_the_answers_are_the_builds(us101: Path, monkeypatch) -> None:
    monkeypatch.chdir(us101.parent)
    manifest = json.loads((us101 / "manifest.json").read_text())
    runner = CliRunner()
    splits = runner.invoke(
        app, ["sql", "us101", "select split, count(*) as samples from int_stp_samples group by 1",
              "--format", "json"],
    )  # fmt: skip
    got = {row["split"]: row["samples"] for row in json.loads(splits.output)}
    by_split = manifest["counts"]["samples_by_split"]
    assert got == {k: v for k, v in by_split.items() if v} and sum(got.values()) > 0
    rejected = runner.invoke(
        app, ["sql", "us101", "select reject_reason, count(*) as candidates from"
              " int_stp_candidates_judged group by 1 order by 1", "--format", "csv"],
    )  # fmt: skip
    rows = list(csv.DictReader(io.StringIO(rejected.output)))
    assert {r["reject_reason"]: int(r["candidates"]) for r in rows if r["reject_reason"]} == (
        manifest["counts"]["candidates_rejected"]
    )


def test_the_python_block_runs(us101: Path, monkeypatch) -> None:
    (code,) = blocks(PAGE, "python")
    monkeypatch.chdir(us101.parent)
    scope: dict = {}
    exec(compile(code, str(PAGE), "exec"), scope)  # noqa: S102
    assert scope["targets"].height > 0
    assert set(scope["lanes"]["lc_direction"]) <= {"left", "right"}
    assert set(scope["one"]["vehicle_id"]) <= {1234}
