"""Shard loading: tensors equal to the Parquet rows, splits, batches, and readable errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import torch

from model.batching import RowLoader
from model.errors import ModelError
from model.shards import shard_files
from model.stp.data import StarGraphLoader, StarGraphShards
from tests.support.shard_factory import write_build


@pytest.fixture(scope="module")
def build(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("build")
    return write_build(root, num_targets=4, samples_per_target=15, test_fraction=0.2)


def test_tensors_equal_the_parquet_rows(build: Path) -> None:
    shards = StarGraphShards(build)
    data = shards.data
    rows = pq.read_table(shard_files(build)).to_pylist()
    manifest = json.loads((build / "manifest.json").read_text())
    assert data.num_samples == len(rows) == manifest["counts"]["samples"]
    assert (data.num_slots, data.history_points, data.future_points) == (9, 16, 10)
    for i in (0, 17, len(rows) - 1):
        r = rows[i]
        assert data.hist[i].flatten().tolist() == pytest.approx(r["hist"])
        assert data.hist_mask[i].tolist() == r["hist_mask"]
        assert data.fut[i].flatten().tolist() == pytest.approx(r["fut"])
        assert data.origin[i].tolist() == r["origin"]
        assert data.slot_size[i].flatten().tolist() == pytest.approx(r["slot_size"])
        assert int(data.frame[i]) == r["frame"]
        assert data.segment_names[int(data.segment[i])] == r["segment"]
        assert data.split_names[int(data.split[i])] == r["split"]
    assert data.history_step_s == pytest.approx(0.2) and data.future_step_s == pytest.approx(0.5)


def test_splits_partition_the_samples(build: Path) -> None:
    data = StarGraphShards(build).data
    parts = shard_files(build)
    splits = pq.read_table(parts, columns=["split"]).column("split").to_pylist()
    index = [data.split_index(s) for s in ("train", "val", "test")]
    assert [i.numel() for i in index] == [splits.count(s) for s in ("train", "val", "test")]
    assert torch.equal(torch.sort(torch.cat(index)).values, torch.arange(data.num_samples))
    assert data.split_index("nonexistent").numel() == 0


def test_loader_visits_each_sample_once_and_reproducibly(build: Path) -> None:
    data = StarGraphShards(build).data
    index = data.split_index("train")

    def order(seed: int) -> list[int]:
        g = torch.Generator().manual_seed(seed)
        loader = StarGraphLoader(data, index, 7, shuffle=True, generator=g)
        return torch.cat([b.rows for b in loader]).tolist()

    assert sorted(order(0)) == index.tolist()
    assert order(0) == order(0) != order(1)
    batch = next(iter(StarGraphLoader(data, index, 7)))
    assert torch.equal(batch.y, data.fut[index[:7]])
    assert batch.x.shape[0] == int(data.hist_mask[index[:7]].sum())


def test_the_tensor_base_gathers_joins_and_moves_every_tensor_field(build: Path) -> None:
    data = StarGraphShards(build).data
    both = data.select(torch.tensor([2, 0])).concat(data.select(torch.tensor([5])))
    for name in ("hist", "hist_mask", "fut", "slot_ids", "target_id", "frame", "split"):
        assert torch.equal(getattr(both, name), getattr(data, name)[[2, 0, 5]])
    assert (both.split_names, both.history_step_s) == (data.split_names, data.history_step_s)
    name = data.split_names[int(data.split[0])]
    expected = [k for k, row in enumerate([2, 0, 5]) if data.split[row] == data.split[0]]
    assert both.split_index(name).tolist() == expected
    moved = both.to("meta")
    assert moved.hist.device.type == "meta" and moved.split_names == data.split_names


class _Rows(RowLoader):
    """The base loader with the rows themselves as the batch."""

    def collate(self, rows: torch.Tensor) -> torch.Tensor:
        return rows


def test_the_loader_base_cuts_a_permutation_into_batches() -> None:
    index = torch.arange(10, 20)
    assert [b.tolist() for b in _Rows(index, 4)] == [[10, 11, 12, 13], [14, 15, 16, 17], [18, 19]]
    dropped = _Rows(index, 4, drop_last=True)
    assert (len(dropped), dropped.num_samples) == (2, 8)
    assert [len(b) for b in dropped] == [4, 4]
    shuffled = _Rows(index, 3, shuffle=True, generator=torch.Generator().manual_seed(0))
    expected = index[torch.randperm(10, generator=torch.Generator().manual_seed(0))]
    assert torch.equal(torch.cat(list(shuffled)), expected)


def test_every_loader_refuses_a_batch_size_below_1(build: Path) -> None:
    data = StarGraphShards(build).data
    with pytest.raises(ModelError, match="batch size must be at least 1, got 0"):
        StarGraphLoader(data, data.split_index("train"), 0)
    with pytest.raises(ModelError, match="batch size must be at least 1, got -1"):
        _Rows(torch.arange(3), -1)


def test_getitem_is_a_pyg_data(build: Path) -> None:
    shards = StarGraphShards(build)
    d = shards[5]
    m = int(shards.data.hist_mask[5].sum()) - 1
    assert d.x.shape == (m + 1, 16, 2) and d.edge_index.shape == (2, 2 * m + 1)
    assert shards.raw_paths[0] == build / "shards" / "part-00000.parquet"


def test_missing_column_names_file_and_column(tmp_path: Path) -> None:
    root = write_build(tmp_path / "b", num_targets=1, samples_per_target=3)
    part = root / "shards" / "part-00000.parquet"
    pq.write_table(pq.read_table(part).drop_columns(["fut"]), part)
    with pytest.raises(ModelError, match=r"part-00000\.parquet: column fut is missing"):
        StarGraphShards(root)


def test_variable_list_is_refused(tmp_path: Path) -> None:
    import pyarrow as pa

    root = write_build(tmp_path / "b", num_targets=1, samples_per_target=3)
    part = root / "shards" / "part-00000.parquet"
    table = pq.read_table(part)
    i = table.schema.get_field_index("hist_mask")
    table = table.set_column(i, "hist_mask", table.column("hist_mask").cast(pa.list_(pa.bool_())))
    pq.write_table(table, part)
    with pytest.raises(ModelError, match="column hist_mask: expected a fixed-size list"):
        StarGraphShards(root)


def test_not_a_build(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="manifest.json: missing"):
        StarGraphShards(tmp_path)
    (tmp_path / "manifest.json").write_text('{"schema_version": 1,\n oops}')
    with pytest.raises(ModelError, match="line 2"):
        StarGraphShards(tmp_path)


def test_pre_transform_applies_to_the_whole_build(build: Path) -> None:
    from dataclasses import replace

    shards = StarGraphShards(build, pre_transform=lambda d: replace(d, fut=d.fut * 0))
    assert np.all(shards.data.fut.numpy() == 0)
