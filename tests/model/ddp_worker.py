"""One rank of the two-process test (run by torchrun from tests/model/test_distributed.py).

Writes this rank's rows of each global batch of epoch 1 to ``OUT/rows-RANK.json``, then runs
``ngsim train`` for one epoch and again for two (the second resumes the first), in-process.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import torch

from cli.main import app
from model import distributed
from model.registry import task_of_build
from model.runs import epoch_generator


def main(build: str, run: str, out: str, batch_size: int, seed: int) -> None:
    """Dump this rank's rows of epoch 1, then train 1 epoch and resume to 2 via the CLI."""
    ranks = distributed.setup(torch.device("cpu"))
    task = task_of_build(build)
    data = task.load(Path(build))
    loader = distributed.batches(task, data, data.split_index("train"), batch_size, ranks)
    loader.generator = epoch_generator(seed, 1)
    rows, placeholders = [], []
    for batch in loader:
        rows.append(batch.target_rows.tolist())
        placeholders.append(loader.placeholder)
    path = Path(out) / f"rows-{ranks.rank}.json"
    path.write_text(json.dumps({"rows": rows, "placeholder": placeholders}))
    common = ["train", build, "--out", run, "--model", "r", "--seed", str(seed)]
    common += ["--batch-size", str(batch_size)]
    for epochs in (1, 2):
        app([*common, "--epochs", str(epochs)], standalone_mode=False)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5]))
