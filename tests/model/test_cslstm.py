"""The CS-LSTM task leaf: star graphs from the grid, a loss that leaves out missing future
steps, and training and evaluation end to end on a tiny synthetic build."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from model.cslstm.data import CslstmSplit
from model.cslstm.graph import star_batch
from model.cslstm.task import CslstmTask
from model.errors import ModelError
from model.evaluate import evaluate
from model.registry import get_task
from model.train import train
from ngsim_pipeline.build import build
from ngsim_pipeline.params import CSLSTM_PRESET
from ngsim_pipeline.synth import synthesize


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    raw = tmp_path_factory.mktemp("raw")
    synthesize(raw / "trajectories-0805am-0820am.txt", location="us-101", minutes=0.3, seed=5)
    synthesize(raw / "trajectories-0500-0515.txt", location="i-80", minutes=0.3, seed=6)
    out = tmp_path_factory.mktemp("build") / "b"
    build([raw], out, params=CSLSTM_PRESET, progress=False)
    return out


def test_the_registry_maps_cslstm_to_the_leaf() -> None:
    assert isinstance(get_task("cslstm"), CslstmTask)


def test_star_graph_holds_the_target_then_its_present_neighbours(tiny) -> None:
    split = CslstmSplit(tiny, "train")
    rows = split.batch(np.arange(200))
    star = star_batch(rows, torch.arange(200))
    counts = 1 + rows.nbrs_mask.sum(axis=1)
    assert (star.ptr[1:] - star.ptr[:-1]).tolist() == counts.tolist()
    assert counts.max() > 1
    b = int(np.argmax(counts))
    first = int(star.ptr[b])
    np.testing.assert_array_equal(star.x[first].numpy(), rows.hist[b])
    np.testing.assert_array_equal(
        star.x[first + 1 : first + counts[b]].numpy(), rows.nbrs[b][rows.nbrs_mask[b]]
    )
    # the edges of sample b: a self-loop and both directions to each neighbour
    in_sample = (star.edge_index[1] >= first) & (star.edge_index[1] < first + counts[b])
    assert int(in_sample.sum()) == 2 * (counts[b] - 1) + 1
    assert torch.equal(star.y_mask, torch.from_numpy(rows.op_mask))


def test_loss_leaves_out_missing_future_steps(tiny) -> None:
    split = CslstmSplit(tiny, "train")
    short = np.flatnonzero(split.batch(np.arange(len(split))).op_mask.sum(axis=1) < 25)[:8]
    star = star_batch(split.batch(short), torch.from_numpy(short))
    output = star.y.clone()
    output[~star.y_mask] += 1000.0  # wrong only where there is no ground truth
    task = CslstmTask()
    assert float(task.loss(output, star)) == 0.0
    output[star.y_mask] += 1.0  # 1 ft in x and y everywhere present: 20 + 0.5
    assert float(task.loss(output, star)) == pytest.approx(20.5)


def test_loader_batches_every_row_once_and_refuses_a_batch_size_below_1(tiny) -> None:
    task = CslstmTask()
    data = task.load(tiny)
    index = data.split_index("val")
    loader = task.batches(data, index, 7, shuffle=True, generator=torch.Generator().manual_seed(1))
    rows = [batch.target_rows for batch in loader]
    assert len(rows) == len(loader) == -(-index.numel() // 7)
    assert sorted(torch.cat(rows).tolist()) == index.tolist()
    assert torch.cat(rows).tolist() != index.tolist()  # shuffled
    with pytest.raises(ModelError, match="batch size must be at least 1, got 0"):
        task.batches(data, index, 0)


def test_train_and_evaluate_report_rmse_at_1_to_5_s_beside_cv(tiny, tmp_path) -> None:
    run = tmp_path / "run"
    train(tiny, run, model="gr", epochs=1, batch_size=256, seed=0)
    result = evaluate([run], split="val")
    assert result.horizons_s == (1, 2, 3, 4, 5)
    labels = [r.label for r in result.results]
    assert labels[0].lower() == "gr" and labels[-1].lower() == "cv"
    for r in result.results:
        assert all(math.isfinite(v) and v > 0 for v in r.rmse_m)
        assert r.rmse_m == sorted(r.rmse_m)  # errors grow with the horizon
