"""Ctrl-C while `ngsim plot` or `ngsim quality --plot` writes its PNG: one line, exit 130.

These commands finish in a second or two, too soon to meet with a real SIGINT from
outside (tests/cli/test_ctrl_c.py does that for the long ones), so the interrupt is raised
where it hurts most: inside matplotlib's write of the file, after some bytes are out. The
earlier PNG must stay as it was, and no temporary file may be left beside it.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli._console import INTERRUPTED, INTERRUPTED_EXIT
from cli.main import app
from ngsim_pipeline.build import build
from ngsim_pipeline.synth import SynthConfig, simulate, write_recording


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> tuple[Path, Path]:
    """A small STP build and a one-epoch GR run on it."""
    from model.train import train

    root = tmp_path_factory.mktemp("plots")
    raw = root / "trajectories-0750am-0805am.txt"
    write_recording(simulate(SynthConfig(minutes=2.0, seed=4)), raw, fmt="txt")
    data = root / "build"
    build([raw], data)
    run = train(data, root / "run", epochs=1, batch_size=64).run
    return data, run


def _interrupt_mid_write(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make every figure write a few bytes of its file, then meet Ctrl-C."""
    from matplotlib.figure import Figure

    def savefig(self, fname, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
        Path(fname).write_bytes(b"\x89PNG\r\n")
        raise KeyboardInterrupt

    monkeypatch.setattr(Figure, "savefig", savefig)


def _one_line_130(result) -> None:  # noqa: ANN001
    assert result.exit_code == INTERRUPTED_EXIT, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert lines == [INTERRUPTED], result.stderr
    assert "Traceback" not in result.output


def test_plot_interrupted_keeps_the_earlier_png(trained, tmp_path, monkeypatch) -> None:
    _, run = trained
    out = tmp_path / "plots"
    argv = ["plot", str(run), "--out", str(out), "--kind", "curves"]
    assert CliRunner().invoke(app, argv).exit_code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    _interrupt_mid_write(monkeypatch)
    _one_line_130(CliRunner().invoke(app, argv))
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_quality_plot_interrupted_keeps_the_earlier_png(trained, tmp_path, monkeypatch) -> None:
    data, _ = trained
    png = tmp_path / "accel.png"
    argv = ["quality", str(data), "--plot", str(png)]
    assert CliRunner().invoke(app, argv).exit_code == 0
    before = png.read_bytes()
    _interrupt_mid_write(monkeypatch)
    _one_line_130(CliRunner().invoke(app, argv))
    assert png.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["accel.png"]
