"""Training on two CPU processes (torchrun, gloo) equals training on one.

A tiny synthetic CS-LSTM build whose futures are often shorter than 5 s, so each rank's
loss is a mean over a different number of present steps: the weighting of
:func:`model.distributed.backward` is what makes the two runs agree.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from model.registry import task_of_build
from model.runs import RUN_FILES, epoch_generator
from model.train import train
from ngsim_pipeline.build import build
from ngsim_pipeline.params import CSLSTM_PRESET
from ngsim_pipeline.synth import synthesize

SEED = 3
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    raw = tmp_path_factory.mktemp("raw")
    # six seconds of traffic: most futures stop before 5 s (op_mask)
    synthesize(raw / "trajectories-0805am-0820am.txt", location="us-101", minutes=0.1, seed=5)
    out = tmp_path_factory.mktemp("build") / "b"
    build([raw], out, params=CSLSTM_PRESET, progress=False)
    return out


def _batch_size(n: int) -> int:
    """A global batch size whose last batch has one row: rank 1's part of it is empty."""
    return next((b for b in range(64, 257) if n % b == 1), n - 1)


def _torchrun(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    command = [sys.executable, "-m", "torch.distributed.run", "--standalone"]
    command += ["--nproc-per-node=2", *args]
    return subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)


def test_two_processes_see_disjoint_parts_and_train_as_one(tiny: Path, tmp_path: Path) -> None:
    task = task_of_build(tiny)
    data = task.load(tiny)
    index = data.split_index("train")
    # the premise: ranks' losses average over unequal numbers of present future steps
    op_mask = data.splits["train"].batch(np.arange(len(data.splits["train"]))).op_mask
    assert (op_mask.sum(axis=1) < op_mask.shape[1]).mean() > 0.2
    batch_size = _batch_size(int(index.numel()))

    run = tmp_path / "ddp"
    done = _torchrun(
        "--no-python",
        sys.executable,
        "-m",
        "tests.model.ddp_worker",
        str(tiny),
        str(run),
        str(tmp_path),
        str(batch_size),
        str(SEED),
        cwd=ROOT,
    )
    assert done.returncode == 0, done.stderr[-3000:]

    # each global batch of one process is split between the ranks: disjoint, all covered
    one = task.batches(data, index, batch_size, shuffle=True)
    one.generator = epoch_generator(SEED, 1)
    expected = [b.target_rows.tolist() for b in one]
    parts = [json.loads((tmp_path / f"rows-{r}.json").read_text()) for r in (0, 1)]
    assert len(parts[0]["rows"]) == len(parts[1]["rows"]) == len(expected)
    assert parts[1]["placeholder"][-1] and not any(parts[0]["placeholder"])
    seen = []
    for b, rows in enumerate(expected):
        r0, r1 = parts[0]["rows"][b], parts[1]["rows"][b]
        if parts[1]["placeholder"][b]:
            r1 = []
        assert not set(r0) & set(r1)
        assert r0 + r1 == rows
        seen += r0 + r1
    assert sorted(seen) == index.tolist()

    # rank 0 alone printed; the second call resumed; the world size is recorded
    assert done.stdout.count("epoch 1/1") == 1 and done.stdout.count("epoch 2/2") == 1
    assert done.stdout.count(f"resuming {run} after epoch 1 of 2") == 1
    config = json.loads((run / "config.json").read_text())
    assert config["world_size"] == 2
    assert {p.name for p in run.iterdir()} <= set(RUN_FILES)  # nothing half-written

    # one process, the same global batch: the same losses and weights, to float tolerance
    # (trained and resumed as the ranks were: a resume with more epochs stretches the schedule)
    for epochs in (1, 2):
        alone = train(tiny, tmp_path / "one", "r", epochs=epochs, batch_size=batch_size, seed=SEED)
    a = torch.load(run / "last.pt", weights_only=True)
    b = torch.load(alone.run / "last.pt", weights_only=True)
    assert a["epoch"] == b["epoch"] == 2
    for key in ("train_loss", "val_loss", "val_rmse_1s", "val_rmse_2s"):
        np.testing.assert_allclose(
            [row[key] for row in a["history"]], [row[key] for row in b["history"]], rtol=1e-5
        )
    assert a["model"].keys() == b["model"].keys()
    for name, value in b["model"].items():
        torch.testing.assert_close(a["model"][name], value, rtol=1e-4, atol=1e-6, msg=name)
    assert json.loads((alone.run / "config.json").read_text())["world_size"] == 1
