"""The fault corpus through every command: one line, exit 1, and the good outputs untouched."""

from __future__ import annotations

import contextlib
import os
import re
import signal
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli.main import app
from ngsim_pipeline import synth
from ngsim_pipeline.build import build
from ngsim_pipeline.ingest import ingest
from tests.support.fault_corpus import STEM, Fault, Goods, case_id, fault_cases
from tests.support.privileges import without_root_override

QUIET = {
    "ingest": ["--no-progress"],
    "build": ["--quiet"],
    "sql": [],
    "explain": [],
    "export": [],
    "synth": [],
    "download": ["--quiet"],
}
HANG_LIMIT_S = 30  # a command that reads a pipe waits forever: fail instead


@pytest.fixture(scope="module")
def goods(tmp_path_factory) -> Goods:
    root = tmp_path_factory.mktemp("goods")
    raw = root / "raw" / f"{STEM}.txt"
    raw.parent.mkdir()
    synth.write_recording(synth.simulate(synth.SynthConfig(minutes=1.0, seed=1)), raw, fmt="txt")
    made = Goods(raw=raw, db=root / "good.duckdb", build=root / "good-build")
    ingest([raw], made.db)
    build([raw], made.build, progress=False)
    return made


def snapshot(goods: Goods) -> dict[str, bytes | None]:
    """Every path under the goods' folder, with the bytes of each file."""
    root = goods.db.parent
    return {
        str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None)
        for p in sorted(root.rglob("*"))
    }


def _unlock(folder: Path) -> None:
    """Give back the permissions a fault took away, so that the folder can be removed."""
    folder.chmod(0o755)
    for path in folder.iterdir():
        if path.is_dir() and not path.is_symlink():
            _unlock(path)
        elif path.is_file():
            path.chmod(0o644)


@contextlib.contextmanager
def hang_guard():
    def give_up(signum, frame):
        raise TimeoutError(f"the command still ran after {HANG_LIMIT_S} s (reading a pipe?)")

    previous = signal.signal(signal.SIGALRM, give_up)
    signal.alarm(HANG_LIMIT_S)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


@pytest.mark.parametrize("case", fault_cases(), ids=case_id)
def test_fault_gives_one_line_exit_1_and_keeps_the_good_outputs(
    case: tuple[Fault, str], goods: Goods, tmp_path: Path
) -> None:
    fault, command = case
    before = snapshot(goods)
    work = tmp_path / "fault"
    work.mkdir()
    argv = [command, *fault.argv(work, goods)[command], *QUIET[command]]
    privileges = without_root_override() if fault.unprivileged else contextlib.nullcontext()
    try:
        with hang_guard(), privileges:
            result = CliRunner().invoke(app, argv)
    finally:
        _unlock(work)
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        f"{type(result.exception).__name__}: {result.exception}"
    )
    assert result.exit_code == fault.exit_code, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ")
    assert re.search(fault.message, lines[0]), lines[0]
    assert "Traceback" not in result.output
    assert snapshot(goods) == before
    # Nothing beside the outputs either (temp databases, staging folders).
    assert sorted(os.listdir(goods.db.parent)) == ["good-build", "good.duckdb", "raw"]
