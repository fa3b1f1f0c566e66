"""Refusals beyond the fault corpus: links, racing outputs, parameter ranges, leftovers."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

import ngsim_pipeline.build as build_module
from cli.main import app
from ngsim_pipeline import synth
from ngsim_pipeline.build import build
from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.ingest import ingest
from ngsim_pipeline.inspect import open_build
from ngsim_pipeline.params import PRESETS, RANGES, BuildParams
from tests.support.ingest_fixtures import COMBINED_HEADER, combined_line, make_rows, with_location
from tests.support.privileges import assert_unreadable, unprivileged_command

STEM = "trajectories-0750am-0805am"
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def raw(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("raw") / f"{STEM}.txt"
    synth.write_recording(synth.simulate(synth.SynthConfig(minutes=1.0, seed=1)), path, fmt="txt")
    return path


def files_of(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


# ---------- 1. `ngsim sql` writes nothing, reads no file, loads nothing


@pytest.mark.parametrize(
    "statement",
    [
        "copy (select 1 as a) to '{out}/x.csv'",
        "copy (select 1 as a) to '{build}/manifest.json' (format csv)",
        "export database '{out}/e'",
        "install httpfs",
        "load httpfs",
        "attach '{out}/other.duckdb' as other",
        "select * from read_csv('/etc/passwd')",
        "set enable_external_access = true",
    ],
)
def test_open_build_refuses_files_and_extensions(raw, tmp_path, monkeypatch, statement) -> None:
    built = tmp_path / "b"
    build([raw], built, progress=False)
    before = files_of(built)
    home = tmp_path / "home"  # where `install` would put an extension
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    out = tmp_path / "out"
    out.mkdir()
    with open_build(built) as inspected, pytest.raises(NgsimError, match="query failed"):
        inspected.sql(statement.format(out=out, build=built))
    assert files_of(built) == before
    assert list(out.iterdir()) == [] and list(home.iterdir()) == []


# ---------- 4. an output path that is one of the inputs


def test_db_through_a_link_to_the_input_is_refused(tmp_path) -> None:
    data = tmp_path / f"{STEM}.txt"
    data.write_text("".join(" ".join(["1"] * 18) + "\n" for _ in range(3)))
    before = data.read_bytes()
    link = tmp_path / "link.duckdb"
    link.symlink_to(data)
    with pytest.raises(NgsimError, match=r"--db .*link.duckdb is the input"):
        ingest([data], link)
    assert data.read_bytes() == before


# ---------- 5. two builds into one new --out without --force


def test_build_into_an_out_that_appeared_meanwhile_is_refused(raw, tmp_path, monkeypatch) -> None:
    other = tmp_path / "other"
    build([raw], other, progress=False, params=PRESETS["paper"].replace(seed=5))
    out = tmp_path / "b"
    real_write_manifest = build_module.write_manifest

    def other_build_finishes_first(manifest, staged):
        shutil.copytree(other, out)  # the concurrent build publishes while this one runs
        return real_write_manifest(manifest, staged)

    monkeypatch.setattr(build_module, "write_manifest", other_build_finishes_first)
    with pytest.raises(NgsimError, match="created by another process while this build ran"):
        build([raw], out, progress=False)
    assert files_of(out) == files_of(other)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b", "other"]  # no staging left


def test_build_into_an_existing_empty_folder_still_works(raw, tmp_path) -> None:
    out = tmp_path / "b"
    out.mkdir()
    build([raw], out, progress=False)
    assert (out / "manifest.json").is_file()


# ---------- 6. --out a link to a build, with --force


def test_force_through_a_link_replaces_the_linked_build(raw, tmp_path) -> None:
    real = tmp_path / "builds" / "v1"
    build([raw], real, progress=False)
    link = tmp_path / "current"
    link.symlink_to(real)
    result = CliRunner().invoke(
        app, ["build", str(raw), "--out", str(link), "--force", "--quiet", "--seed", "3"]
    )
    assert result.exit_code == 0, result.output
    assert link.is_symlink() and link.resolve() == real.resolve()
    assert json.loads((real / "manifest.json").read_text())["params"]["seed"] == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["builds", "current"]
    assert sorted(p.name for p in real.parent.iterdir()) == ["v1"]


# ---------- 7. every parameter checked, in one place, before any work


def test_every_numeric_parameter_has_a_range() -> None:
    numeric = [
        f.name
        for f in dataclasses.fields(BuildParams)
        if isinstance(f.default, (int, float)) and not isinstance(f.default, bool)
    ]
    assert sorted(numeric) == sorted(RANGES)


@pytest.mark.parametrize(
    "name, value",
    [(name, bad) for name, (low, high) in RANGES.items() for bad in (low, high) if bad is not None]
    + [(name, math.nan) for name in RANGES]
    + [(name, math.inf) for name in RANGES],
)
def test_a_value_out_of_range_is_refused(name, value) -> None:
    """Just outside each bound is refused, and so are NaN and inf."""
    low, high = RANGES[name]
    step = 1 if isinstance(getattr(BuildParams(), name), int) else 1e-6
    if math.isfinite(value):
        outside = value - step if value == low else value + step
        if isinstance(getattr(BuildParams(), name), float) and abs(outside) > 2**52:
            outside = value * 2
        with pytest.raises(NgsimError, match=rf"invalid parameter: {name} must be"):
            BuildParams().replace(**{name: outside})
    else:
        with pytest.raises(NgsimError, match=rf"invalid parameter: {name} must be a finite"):
            BuildParams().replace(**{name: value})


def test_parameters_are_checked_before_the_input_is_read(tmp_path) -> None:
    missing = tmp_path / "nowhere.txt"
    result = CliRunner().invoke(
        app, ["build", str(missing), "--out", str(tmp_path / "b"), "--set", "history_frames=-30"]
    )
    assert result.exit_code == 1
    assert "history_frames must be >= 1" in result.stderr
    assert not (tmp_path / "b").exists()


# ---------- 8. what killed runs left behind


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_leftovers_of_dead_processes_are_removed_and_live_ones_kept(
    raw, tmp_path, monkeypatch
) -> None:
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr("tempfile.tempdir", str(scratch))
    dead = _dead_pid()
    alive = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        out = tmp_path / "out"
        out.mkdir()
        db, built = out / "t.duckdb", out / "b"
        for pid in (dead, alive.pid):
            (out / f".t.duckdb.{pid}.tmp").write_bytes(b"x" * 100)
            (out / f".t.duckdb.{pid}.tmp.wal").write_bytes(b"x")
            (out / f".b.partial-{pid}").mkdir()
            (out / f".b.partial-{pid}" / "part-00000.parquet").write_bytes(b"x")
            (scratch / f"ngsim-ingest-{pid}-abc123").mkdir()
            (scratch / f"ngsim-ingest-{pid}-abc123" / f"{STEM}.txt").write_bytes(b"x")
        (out / "notes.txt").write_text("not ours")
        ingest([raw], db)
        build([raw], built, progress=False)
        alive_pid = alive.pid
        assert sorted(os.listdir(out)) == sorted(
            [
                "b",
                "notes.txt",
                "t.duckdb",
                f".t.duckdb.{alive_pid}.tmp",
                f".t.duckdb.{alive_pid}.tmp.wal",
                f".b.partial-{alive_pid}",
            ]
        )
        assert os.listdir(scratch) == [f"ngsim-ingest-{alive_pid}-abc123"]
    finally:
        alive.kill()
        alive.wait()


# ---------- 9. line numbers in a CSV whose quoted fields hold line breaks


@pytest.mark.parametrize(
    "field, value, problem",
    [
        (0, "12.5x", "expected a number, got '12.5x'"),  # DuckDB's reject path
        (0, "-7", "expected a non-negative id, got '-7'"),  # the row-check path
    ],
)
def test_line_numbers_count_line_breaks_in_quoted_fields(tmp_path, field, value, problem) -> None:
    rows = with_location(make_rows(100, 201), "us-101")  # 20,100 data rows
    lines = [combined_line(r) for r in rows]
    moved = lines[4].split(",")
    moved[19] = '"turns\nleft"'  # Movement, a column the tracks do not keep
    lines[4] = ",".join(moved)
    # Physical line 20,001: the header, one row on two lines, so data row 19,998 (0-based).
    target = 20_001 - 3
    bad = lines[target].split(",")
    bad[field] = value
    lines[target] = ",".join(bad)
    path = tmp_path / "combined.csv"
    path.write_text(COMBINED_HEADER + "\n" + "\n".join(lines) + "\n")
    pattern = rf"combined.csv, line 20001, column Vehicle_ID: {problem}"
    with pytest.raises(NgsimError, match=pattern):
        ingest([path], tmp_path / "x.duckdb")


# ---------- 11. an unreadable path named on the command line


def test_unreadable_input_named_directly_is_one_line_and_exit_1(tmp_path) -> None:
    data = tmp_path / f"{STEM}.txt"
    data.write_text(" ".join(["1"] * 18) + "\n")
    data.chmod(0)
    assert_unreadable(data)
    tmp_path.chmod(0o777)  # the unprivileged run writes its --db here
    command = [*unprivileged_command(), sys.executable, "-m", "cli.main", "ingest", str(data)]
    result = subprocess.run(
        [*command, "--db", str(tmp_path / "x.duckdb"), "--no-progress"],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=120,
    )
    assert result.returncode == 1, result.stderr
    assert result.stderr.splitlines() == [f"error: {data}: cannot be read (Permission denied)"], (
        result.stderr
    )
