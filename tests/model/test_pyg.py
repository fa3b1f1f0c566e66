"""The STP shards as a PyG Dataset: items match the shard rows, a stock DataLoader batches
them as the project's loader does, and the user model of docs/models.md trains on them."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import torch
from torch_geometric.loader import DataLoader

from model.errors import ModelError
from model.shards import shard_files
from model.stp.data import StarGraphLoader
from model.stp.pyg import StpDataset
from tests.support.shard_factory import (
    write_build,
)

pytestmark = pytest.mark.usefixtures("one_thread")
PAGE = Path(__file__).resolve().parents[2] / "docs" / "models.md"


@pytest.fixture(scope="module")
def build(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_build(tmp_path_factory.mktemp("pyg"), num_targets=4, samples_per_target=12)


def test_items_are_the_shard_rows(build: Path) -> None:
    table = pq.read_table(shard_files(build)).to_pylist()
    ds = StpDataset(build)
    assert len(ds) == len(table)
    for k in (0, 7, len(ds) - 1):
        d, row = ds[k], table[k]
        present = [s for s in range(9) if row["hist_mask"][s]]
        assert d.slot.tolist() == present and d.num_nodes == len(present)
        assert d.vehicle_id.tolist() == [row["slot_ids"][s] for s in present]
        for i, s in enumerate(present):
            for t in (0, 15):
                assert d.x[i, t].tolist() == pytest.approx(
                    row["hist"][(s * 16 + t) * 2 : (s * 16 + t) * 2 + 2]
                )
        assert d.y.shape == (1, 10, 2)
        assert d.y[0].flatten().tolist() == pytest.approx(row["fut"])
        m = len(present) - 1  # the star: self-loop, m in-edges, m out-edges
        want = [[0, *range(1, m + 1), *[0] * m], [0, *[0] * m, *range(1, m + 1)]]
        assert d.edge_index.tolist() == want
        assert (d.segment, int(d.target_id), int(d.frame)) == (
            row["segment"],
            row["target_id"],
            row["frame"],
        )


def test_a_stock_dataloader_batches_as_the_project_loader(build: Path) -> None:
    ds = StpDataset(build, split="val")
    assert [int(r) for r in ds.rows] == [
        i for i, r in enumerate(pq.read_table(shard_files(build))["split"]) if str(r) == "val"
    ]
    theirs = next(iter(DataLoader(ds, batch_size=8)))
    ours = next(iter(StarGraphLoader(ds.shards.data, ds.rows, 8)))
    assert torch.equal(theirs.x, ours.x) and torch.equal(theirs.edge_index, ours.edge_index)
    assert torch.equal(theirs.y, ours.y) and torch.equal(theirs.ptr, ours.ptr)
    assert torch.equal(theirs.row, ours.rows)
    with pytest.raises(ModelError, match="expected train, val or test"):
        StpDataset(build, split="dev")


def test_the_docs_user_model_trains(tmp_path: Path) -> None:
    build = write_build(tmp_path / "b", num_targets=8, samples_per_target=12, seed=1)
    text = PAGE.read_text(encoding="utf-8")
    section = text[text.index("## Your own PyG model on a build") :]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    assert code.count("\n") <= 16  # about ten lines of training
    namespace: dict = {}
    torch.manual_seed(0)
    exec(code.replace('"b15"', repr(str(build))), namespace)  # noqa: S102
    steps = len(namespace["loader"])
    assert steps == math.ceil(len(StpDataset(build, split="train")) / 32) >= 2
    state = namespace["optimizer"].state
    assert state and all(int(s["step"]) == steps for s in state.values())
    assert math.isfinite(float(namespace["loss"].detach()))
