"""Tampered run folders and damaged builds (the corpus's RUN_FAULTS): one line, exit 1.

Each case damages a copy of one trained run and its build; the command that meets the
damage must print one `error:` line naming the file, exit 1, show no traceback, run no
code from the file, and leave the untouched originals as they were.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli.main import app
from ngsim_pipeline import synth
from ngsim_pipeline.build import build
from tests.support.fault_corpus import RUN_FAULTS, STEM, RunFault

pytestmark = pytest.mark.usefixtures("one_thread")


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> tuple[Path, Path]:
    """A real build of a two-minute recording and a one-epoch run on it."""
    root = tmp_path_factory.mktemp("trained")
    raw = root / "raw" / f"{STEM}.txt"
    raw.parent.mkdir()
    synth.write_recording(synth.simulate(synth.SynthConfig(minutes=2.0, seed=1)), raw, fmt="txt")
    build([raw], root / "build", progress=False)
    from model.train import train

    train(root / "build", root / "run", "gr", epochs=1, batch_size=64)
    return root / "run", root / "build"


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


@pytest.mark.parametrize("fault", RUN_FAULTS, ids=lambda f: re.sub(r"\s+", "-", f.name))
def test_tampered_run_gives_one_line_exit_1(
    fault: RunFault, trained: tuple[Path, Path], tmp_path: Path
) -> None:
    run, data = trained
    before = {"run": _snapshot(run), "build": _snapshot(data)}
    run_copy, build_copy = tmp_path / "run", tmp_path / "build"
    shutil.copytree(run, run_copy)
    shutil.copytree(data, build_copy)
    argv = fault.tamper(run_copy, build_copy)
    result = CliRunner().invoke(app, argv)
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        f"{type(result.exception).__name__}: {result.exception}"
    )
    assert result.exit_code == 1, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ")
    assert re.search(fault.message, lines[0]), lines[0]
    assert "Traceback" not in result.output
    assert not (run_copy / "PWNED").exists()  # nothing in a file runs
    assert {"run": _snapshot(run), "build": _snapshot(data)} == before


def test_a_checkpoint_from_before_digests_evaluates_with_one_note(
    trained: tuple[Path, Path], tmp_path: Path
) -> None:
    import torch

    run, data = trained
    copy = Path(shutil.copytree(run, tmp_path / "run"))
    state = torch.load(copy / "best.pt", weights_only=True)
    del state["digest"]
    torch.save(state, copy / "best.pt")
    result = CliRunner().invoke(app, ["evaluate", str(copy), "--data", str(data)])
    assert result.exit_code == 0, result.output
    assert result.stderr.splitlines() == [
        f"note: {copy / 'best.pt'}: written before checkpoints carried a digest; loaded unchecked"
    ]
