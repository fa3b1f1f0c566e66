"""Ctrl-C (a real SIGINT) in the middle of every writing command, as a user presses it.

Each test starts `python -m cli.main ...` (what the `ngsim` script runs), waits until the
command is at work (its staging folder or partial file is there), sends SIGINT, and
checks: exit code 130, one line on stderr and no traceback (no SIGABRT of a thread holding
DuckDB's connection), the earlier output byte-identical, and nothing left behind: no
staging folder, temporary database or scratch folder (TMPDIR is a private folder).
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from cli._console import INTERRUPTED, INTERRUPTED_EXIT
from ngsim_pipeline import synth
from ngsim_pipeline.build import build
from ngsim_pipeline.ingest import ingest
from ngsim_pipeline.presets import resolve
from tests.support.fault_corpus import STEM
from tests.support.portal_server import PortalData, portal

ROOT = Path(__file__).resolve().parents[2]
START_LIMIT_S = 120  # the command must reach its work within this (imports on a busy machine)
TERMINAL = {"FORCE_COLOR": "1", "TTY_COMPATIBLE": "1"}  # rich draws its bars on a pipe
ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> dict[str, Path]:
    """A five-minute recording (seconds of work for build and ingest) and what it makes."""
    root = tmp_path_factory.mktemp("ctrl-c")
    raw = root / "raw" / f"{STEM}.txt"
    raw.parent.mkdir()
    synth.write_recording(synth.simulate(synth.SynthConfig(minutes=5.0, seed=3)), raw, fmt="txt")
    ingest([raw], root / "old.duckdb")
    build([raw], root / "old-build", progress=False)
    build([raw], root / "cslstm", params=resolve(preset="cslstm"))
    return {"raw": raw, "db": root / "old.duckdb", "build": root / "old-build",
            "cslstm": root / "cslstm"}  # fmt: skip


def snapshot(*paths: Path) -> dict[str, bytes | None]:
    """Every file under the paths, with its bytes."""
    found: dict[str, bytes | None] = {}
    for path in paths:
        for p in [path, *sorted(path.rglob("*"))] if path.is_dir() else [path]:
            found[str(p)] = p.read_bytes() if p.is_file() else None
    return found


def interrupt(
    argv: list[str],
    at_work: Callable[[], bool],
    tmp: Path,
    env: dict[str, str] | None = None,
    stderr_shows: str | None = None,
) -> tuple[int, str]:
    """Run `ngsim argv`, send SIGINT once `at_work()` holds (and stderr shows
    `stderr_shows`, with the progress display drawn as on a terminal); the exit code and
    stderr."""
    scratch = tmp / "TMPDIR"
    scratch.mkdir(exist_ok=True)
    environment = {**os.environ, "TMPDIR": str(scratch), "COLUMNS": "120", **(env or {})}
    proc = subprocess.Popen(
        [sys.executable, "-m", "cli.main", *argv],
        cwd=ROOT,
        env=environment,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    err_parts: list[str] = []
    reader = threading.Thread(target=lambda: err_parts.extend(iter(proc.stderr.readline, "")))
    reader.start()

    def ready() -> bool:
        return at_work() and (stderr_shows is None or stderr_shows in "".join(err_parts))

    try:
        deadline = time.monotonic() + START_LIMIT_S
        while not ready():
            if proc.poll() is not None:
                reader.join()
                err = "".join(err_parts)
                pytest.fail(f"finished before it was at work (exit {proc.returncode}): {err}")
            if time.monotonic() > deadline:
                pytest.fail(f"not at work after {START_LIMIT_S} s")
            time.sleep(0.02)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        reader.join()
        proc.stderr.close()
    err = "".join(err_parts)
    assert os.listdir(scratch) == [], os.listdir(scratch)  # no scratch or spill folder left
    return proc.returncode, ANSI.sub("", err)


def assert_interrupted(code: int, err: str, quiet: bool = True, line: str = INTERRUPTED) -> None:
    """Exit 130 and the interruption's line: the only line, or the last under progress bars."""
    assert "Traceback" not in err and "FATAL" not in err, err
    assert code == INTERRUPTED_EXIT, f"exit {code}: {err}"
    lines = [text.strip() for text in err.splitlines() if text.strip()]
    if quiet:
        assert len(lines) == 1, err
    assert any(re.fullmatch(line, text) for text in lines[-2:]), err


def _exists(folder: Path, pattern: str) -> Callable[[], bool]:
    return lambda: any(re.fullmatch(pattern, p.name) for p in folder.iterdir())


@pytest.mark.parametrize("progress", [False, True], ids=["quiet", "progress"])
def test_ctrl_c_during_build_keeps_the_old_build(made, tmp_path: Path, progress: bool) -> None:
    out = tmp_path / "b"
    shutil.copytree(made["build"], out)
    before = snapshot(out)
    argv = [
        "build",
        str(made["raw"]),
        "--out",
        str(out),
        "--force",
        *([] if progress else ["--quiet"]),
    ]
    code, err = interrupt(
        argv, _exists(tmp_path, r"\.b\.partial-\d+"), tmp_path,
        env=TERMINAL if progress else None,
    )  # fmt: skip
    assert_interrupted(code, err, quiet=not progress)
    assert snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["TMPDIR", "b"]


def test_ctrl_c_while_a_build_runs_its_relations(made, tmp_path: Path) -> None:
    out = tmp_path / "b"
    code, err = interrupt(
        ["build", str(made["raw"]), "--out", str(out)],
        _exists(tmp_path, r"\.b\.partial-\d+"),
        tmp_path,
        env=TERMINAL,
        stderr_shows="int_",  # a relation of the pipeline has run
    )
    assert_interrupted(code, err, quiet=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["TMPDIR"]


def test_ctrl_c_while_a_build_writes_its_shards(made, tmp_path: Path) -> None:
    out = tmp_path / "b"

    def writing_shards() -> bool:
        return any((p / "shards").is_dir() for p in tmp_path.glob(".b.partial-*"))

    code, err = interrupt(["build", str(made["raw"]), "--out", str(out)], writing_shards, tmp_path)
    assert_interrupted(code, err, quiet=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["TMPDIR"]


@pytest.mark.parametrize("progress", [False, True], ids=["no-progress", "progress"])
def test_ctrl_c_during_ingest_keeps_the_old_database(made, tmp_path: Path, progress: bool) -> None:
    db = tmp_path / "t.duckdb"
    db.write_bytes(made["db"].read_bytes())
    before = snapshot(db)
    argv = [
        "ingest",
        str(made["raw"]),
        "--db",
        str(db),
        "--progress" if progress else "--no-progress",
    ]
    code, err = interrupt(
        argv, _exists(tmp_path, r"\.t\.duckdb\.\d+\.tmp"), tmp_path,
        env=TERMINAL if progress else None,
    )  # fmt: skip
    assert_interrupted(code, err, quiet=not progress)
    assert snapshot(db) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["TMPDIR", "t.duckdb"]


def test_ctrl_c_during_export_keeps_the_old_export(made, tmp_path: Path) -> None:
    out = tmp_path / "mat"
    code, err = interrupt(
        ["export", str(made["cslstm"]), "--out", str(out)],
        _exists(tmp_path, r"\.mat\.partial-\d+"),
        tmp_path,
    )
    assert_interrupted(code, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["TMPDIR"]


def test_ctrl_c_during_synth_keeps_the_old_file(tmp_path: Path) -> None:
    out = tmp_path / f"{STEM}.txt"
    out.write_text("the earlier recording\n")
    started = time.monotonic()
    # no file appears until the simulation ends: Ctrl-C a few seconds into 30 minutes of it
    code, err = interrupt(
        ["synth", "--out", str(out), "--minutes", "30"],
        lambda: time.monotonic() - started > 4,
        tmp_path,
    )
    assert_interrupted(code, err)
    assert out.read_text() == "the earlier recording\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["TMPDIR", out.name]


def test_ctrl_c_during_download_says_how_to_resume(tmp_path: Path) -> None:
    csv = synth.synthesize(tmp_path / "us.csv", location="us-101", minutes=5, fmt="combined")
    data = PortalData(rows=PortalData.from_combined_csv(csv.path).rows)
    out = tmp_path / "dl"
    with portal(data) as url:
        code, err = interrupt(
            ["download", "--out", str(out), "--base-url", url, "--page-size", "2000", "--quiet"],
            lambda: out.is_dir() and any(p.suffix == ".part" for p in out.iterdir()),
            tmp_path,
        )
    assert_interrupted(code, err, line=r"interrupted; the same command resumes .*")


def test_ctrl_c_during_train_says_how_to_resume(made, tmp_path: Path) -> None:
    run = tmp_path / "run"
    code, err = interrupt(
        ["train", str(made["build"]), "--out", str(run), "--epochs", "100", "--batch-size", "8"],
        lambda: (run / "config.json").exists(),
        tmp_path,
    )
    assert_interrupted(code, err, quiet=False, line=r"interrupted(;| during) .*")
    assert not list(run.glob("*.tmp"))


def test_a_ctrl_c_that_a_library_turns_into_another_error_is_still_one(capsys) -> None:
    """A KeyboardInterrupt inside a module's import comes out as an AttributeError of the
    half-imported module (pyarrow importing pandas did): exit 130 and the one line, still."""
    import typer

    from cli._console import user_errors

    with pytest.raises(typer.Exit) as stopped, user_errors():
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)  # the handler raises KeyboardInterrupt first
        except KeyboardInterrupt:
            raise AttributeError("partially initialized module 'pandas' has no attribute") from None
    assert stopped.value.exit_code == INTERRUPTED_EXIT
    assert capsys.readouterr().err == f"{INTERRUPTED}\n"
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
