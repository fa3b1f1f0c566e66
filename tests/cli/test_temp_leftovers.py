"""`ngsim train`, `evaluate` and `plot` leave nothing in the temporary folder.

Before, each left torch's ``torchinductor_USER`` folder (made when ``torch._dynamo`` is
imported) and the two ``torch_geometric.*.py`` files PyG renders for GATConv there.
Each command runs in its own process with a fresh, empty ``TMPDIR``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from ngsim_pipeline import synth
from ngsim_pipeline.build import build


def _ngsim(args: list[str], tmpdir: Path, cwd: Path) -> subprocess.CompletedProcess:
    # as a user starts it: without the cache folder this test's own process was given
    env = {k: v for k, v in os.environ.items() if k != "TORCHINDUCTOR_CACHE_DIR"}
    env["TMPDIR"] = str(tmpdir)
    code = "import sys; from cli.main import app; sys.argv[0] = 'ngsim'; app()"
    return subprocess.run(
        [sys.executable, "-c", code, *args],
        env=env,
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )


@pytest.mark.slow
def test_train_evaluate_and_plot_leave_the_temporary_folder_empty(tmp_path: Path) -> None:
    raw = tmp_path / "raw" / "trajectories-0750am-0805am.txt"
    raw.parent.mkdir()
    synth.write_recording(synth.simulate(synth.SynthConfig(minutes=2.0, seed=1)), raw, fmt="txt")
    build([raw], tmp_path / "b", progress=False)
    commands = {
        "train": ["train", "b", "--out", "run", "--epochs", "1", "--batch-size", "64"],
        "evaluate": ["evaluate", "run"],
        "plot": ["plot", "run", "--out", "plots", "--kind", "curves"],
    }
    for name, args in commands.items():
        temp = tmp_path / f"tmp-{name}"
        temp.mkdir()
        done = _ngsim(args, temp, tmp_path)
        assert done.returncode == 0, done.stderr
        assert sorted(os.listdir(temp)) == [], name
    assert (tmp_path / "plots" / "curves.png").is_file()


def test_generated_modules_are_removed_and_stay_usable(tmp_path: Path) -> None:
    """The cleanup itself, in this process: PyG's rendered files go, the classes still work."""
    import tempfile

    import torch
    from torch_geometric.nn import GATConv

    from model.tempfiles import remove_generated_modules

    before = tempfile.tempdir
    tempfile.tempdir = str(tmp_path)
    try:

        class Fresh(GATConv):  # a class PyG has not rendered yet in this process
            pass

        conv = Fresh(2, 3)
        assert any("Fresh_propagate_" in p.name for p in tmp_path.iterdir())
        removed = remove_generated_modules()
        assert removed and not list(tmp_path.iterdir())
    finally:
        tempfile.tempdir = before
    x = torch.ones(3, 2)
    edges = torch.tensor([[0, 1], [1, 2]])
    assert conv(x, edges).shape == (3, 3)
