"""MTP model: shard loading, the graph rule vs the reference, loss/metric, training, evaluation."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import torch

from model.errors import ModelError
from model.evaluate import evaluate, load_run
from model.metrics import FT_TO_M, weighted_mse
from model.mtp.data import MtpLoader, MtpShards, is_mtp_build
from model.mtp.graph import collate_mtp, mtp_edge_index
from model.mtp.network import MtpGNNRNN
from model.mtp.task import MtpTask
from model.plots import plot
from model.predict import predict
from model.results import Predictions
from model.shards import shard_files
from model.train import train
from tests.support.manifests import relist_files
from tests.support.reference.mtp_reference import mtp_edges
from tests.support.shard_factory import write_build

_SCORES = ("epoch", "train_loss", "val_loss", "val_rmse_1s", "val_rmse_5s")


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    # the layers are small: more threads only spin-wait on a shared machine
    from model.runs import cpu_threads

    with cpu_threads(1):
        yield


@pytest.fixture(scope="module")
def build(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real, small MTP build: half a minute of synthetic US-101, an ego every 2 s."""
    from ngsim_pipeline.build import build as ngsim_build
    from ngsim_pipeline.params import PRESETS
    from ngsim_pipeline.synth import SynthConfig, simulate, write_recording

    root = tmp_path_factory.mktemp("mtp")
    raw = root / "trajectories-0750am-0805am.txt"
    write_recording(simulate(SynthConfig(minutes=0.5, seed=3)), raw, fmt="txt")
    out = root / "build"
    params = PRESETS["paper-mtp"].replace(mtp_frame_step=20)
    ngsim_build([raw], out, params=params, progress=False)
    return out


@pytest.fixture(scope="module")
def data(build: Path):
    return MtpShards(build).data


@pytest.fixture(scope="module")
def run(build: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return train(build, tmp_path_factory.mktemp("runs") / "gr", epochs=2, batch_size=16).run


def _scores(run: Path) -> list[dict[str, str]]:
    with (run / "metrics.csv").open() as f:
        return [{k: row[k] for k in _SCORES} for row in csv.DictReader(f)]


# ------------------------------------------------------------------------------------- data


def test_is_mtp_build(build: Path, tmp_path: Path) -> None:
    stp = write_build(tmp_path / "stp", num_targets=2, samples_per_target=2)
    assert is_mtp_build(build)
    assert not is_mtp_build(stp)
    assert not is_mtp_build(tmp_path / "nowhere")
    with pytest.raises(ModelError, match="task is 'stp'.*--task mtp"):
        MtpShards(stp)


def test_shapes_and_values_match_the_shard_rows(build: Path, data) -> None:
    table = pq.read_table(shard_files(build))
    b = table.num_rows
    assert b > 20 and data.num_samples == b
    assert data.hist.shape == (b, 33, 16, 2) and data.hist_mask.shape == (b, 33)
    assert data.fut.shape == (b, 8, 10, 2) and data.fut_mask.shape == (b, 8)
    assert data.node_slots.shape == (b, 9, 8) and data.origin.dtype == torch.float64
    assert set(data.split_names) == {"train", "val"}
    # one row read the slow way: [node, step, xy] and [target, step, xy] in C order
    k = b // 2
    row = table.slice(k, 1).to_pylist()[0]
    node, step = 3, 7
    assert data.hist[k, node, step, 1].item() == pytest.approx(
        row["hist"][(node * 16 + step) * 2 + 1]
    )
    target, fstep = 1, 9
    assert data.fut[k, target, fstep, 0].item() == pytest.approx(
        row["fut"][(target * 10 + fstep) * 2]
    )
    assert data.node_slots[k].flatten().tolist() == row["node_slots"]
    assert data.fut_mask[k].tolist() == row["hist_mask"][1:9] == row["fut_mask"]
    assert int(data.ego_id[k]) == row["ego_id"] and data.origin[k].tolist() == row["origin"]


def test_broken_node_slots_are_named(build: Path, tmp_path: Path) -> None:
    table = pq.read_table(shard_files(build))
    slots = np.array(table["node_slots"].to_pylist(), dtype=np.int8)
    mask = np.array(table["hist_mask"].to_pylist())
    empty = int(np.nonzero(~mask[0])[0][0])  # an empty node of row 0
    slots[0, 0] = empty
    import pyarrow as pa

    bad = table.set_column(
        table.schema.get_field_index("node_slots"),
        "node_slots",
        pa.FixedSizeListArray.from_arrays(pa.array(slots.flatten(), pa.int8()), 72),
    )
    folder = tmp_path / "bad"
    (folder / "shards").mkdir(parents=True)
    pq.write_table(bad, folder / "shards" / "part-00000.parquet")
    (folder / "manifest.json").write_bytes((build / "manifest.json").read_bytes())
    relist_files(folder)  # the rewritten shard is meant: its checksum is not what is tested
    with pytest.raises(ModelError, match="column node_slots: row 0 names an empty node"):
        MtpShards(folder)


# ------------------------------------------------------------------------------------ graph


def _per_sample(edge_index: torch.Tensor, ptr: torch.Tensor, hist_mask: torch.Tensor):
    """Edges of each sample in node *positions* (undoing the batch's renumbering)."""
    out = []
    for k in range(hist_mask.shape[0]):
        positions = torch.nonzero(hist_mask[k]).flatten()
        inside = (edge_index[1] >= ptr[k]) & (edge_index[1] < ptr[k + 1])
        e = edge_index[:, inside] - ptr[k]
        out.append([(int(positions[s]), int(positions[d])) for s, d in e.T.tolist()])
    return out


def test_edges_match_the_reference_on_the_build(data) -> None:
    edge_index, ptr = mtp_edge_index(data.node_slots, data.hist_mask)
    ref = mtp_edges(data.node_slots.numpy(), data.hist_mask.numpy())
    got = _per_sample(edge_index, ptr, data.hist_mask)
    assert got == [[(int(s), int(d)) for s, d in r] for r in ref]
    # edges come out sample by sample, each inside its own sample's node range
    owner = torch.searchsorted(ptr, edge_index, right=True) - 1
    assert torch.equal(owner[0], owner[1]) and bool((owner[1].diff() >= 0).all())


def test_edges_of_a_hand_made_sample() -> None:
    # ego 0 with targets at positions 1 and 3; node 9 surrounds both; the ego sits in
    # target 1's slot 2; target 3 appears twice in the ego's slots (3 and 6)
    mask = torch.zeros(1, 12, dtype=torch.bool)
    mask[0, [0, 1, 3, 9, 10]] = True
    slots = torch.full((1, 9, 8), -1, dtype=torch.int8)
    slots[0, 0, [0, 2, 5]] = torch.tensor([1, 3, 3], dtype=torch.int8)  # ego: 1, 3, 3
    slots[0, 1, [0, 1]] = torch.tensor([9, 0], dtype=torch.int8)  # target 1: 9, ego
    slots[0, 2, 0] = 10  # position 2 is empty: its row is ignored
    slots[0, 3, [0, 1]] = torch.tensor([9, 1], dtype=torch.int8)  # target 3: 9, 1
    expected = [
        (0, 0), (1, 0), (3, 0), (0, 1), (0, 3),  # ego star
        (1, 1), (9, 1), (1, 9),  # target 1: 0 -> 1 and 1 -> 0 already there
        (3, 3), (9, 3), (1, 3), (3, 9), (3, 1),  # target 3: all new
    ]  # fmt: skip
    edge_index, ptr = mtp_edge_index(slots, mask)
    assert ptr.tolist() == [0, 5]
    assert _per_sample(edge_index, ptr, mask) == [expected]
    assert _per_sample(edge_index, ptr, mask) == [
        [(int(s), int(d)) for s, d in mtp_edges(slots.numpy(), mask.numpy())[0]]
    ]


def test_collate_points_at_the_targets(data) -> None:
    rows = torch.arange(0, data.num_samples, 3)
    b = collate_mtp(
        data.hist[rows], data.hist_mask[rows], data.node_slots[rows], data.fut[rows],
        data.fut_mask[rows], rows,
    )  # fmt: skip
    assert b.x.shape == (int(data.hist_mask[rows].sum()), 16, 2)
    assert b.num_targets == int(data.fut_mask[rows].sum()) == b.y.shape[0]
    sample_rows = rows[b.target_sample]
    assert torch.equal(b.x[b.target_index], data.hist[sample_rows, b.target_position])
    assert torch.equal(b.y, data.fut[sample_rows, b.target_position - 1])
    assert torch.equal(b.x[b.ptr[:-1]], data.hist[rows, 0])  # each sample starts with its ego


# ---------------------------------------------------------------------------- loss / metric


def test_loss_and_rmse_by_hand() -> None:
    # two targets, two steps; errors (dx, dy) in ft
    fut = torch.zeros(2, 2, 2)
    pred = torch.tensor([[[1.0, 2.0], [0.0, 4.0]], [[3.0, 0.0], [1.0, 1.0]]])
    # loss: mean of 20 dx^2 + 0.5 dy^2 over the 4 (target, step) cells
    assert float(weighted_mse(pred, fut)) == pytest.approx((22 + 8 + 180 + 20.5) / 4)
    p = Predictions(pred, fut, torch.tensor([0, 0]), torch.tensor([1, 2]))
    rmse = p.rmse_m()
    assert rmse[0].item() == pytest.approx(math.sqrt((5 + 9) / 2) * FT_TO_M)
    assert rmse[1].item() == pytest.approx(math.sqrt((16 + 2) / 2) * FT_TO_M)


def test_constant_velocity_row_by_hand(data, build: Path) -> None:
    ev = evaluate([], build, split="val")
    assert [r.label for r in ev.results] == ["CV"]
    val = data.split_index("val").numpy()
    hist, fut = data.hist.numpy()[val].astype(np.float64), data.fut.numpy()[val]
    mask = data.fut_mask.numpy()[val]
    last, prev = hist[:, 1:9, -1], hist[:, 1:9, -2]
    t = 0.5 * np.arange(1, 11)
    cv = last[:, :, None] + t[None, None, :, None] * ((last - prev) / 0.2)[:, :, None]
    err = ((cv - fut) ** 2).sum(-1)[mask]  # (targets, 10)
    rmse = np.sqrt(err.mean(0)) * FT_TO_M
    assert ev.num_targets == int(mask.sum()) and ev.num_samples == len(val)
    assert ev.results[0].rmse_m == pytest.approx(rmse[[1, 3, 5, 7, 9]].tolist(), rel=1e-5)
    d = ev.as_dict()
    assert d["task"] == "mtp" and set(d["results"][0]["rmse_m"]) == {"1s", "2s", "3s", "4s", "5s"}


# ---------------------------------------------------------------------------------- network


def test_network_shapes_and_residual(data) -> None:
    torch.manual_seed(0)
    net = MtpGNNRNN("gr")
    assert sum(p.numel() for p in net.parameters()) == 88_562  # docs/selection.md §6's GR
    b = next(iter(MtpLoader(data, data.split_index("train"), 8)))
    out = net(b.x, b.edge_index, b.target_index)
    assert out.shape == (b.num_targets, 10, 2)
    # with the decoder's output layer zeroed, a residual net predicts "stay where you are"
    torch.nn.init.zeros_(net.decoder.lin.weight)
    torch.nn.init.zeros_(net.decoder.lin.bias)
    still = net(b.x, b.edge_index, b.target_index)
    assert torch.equal(still, b.x[b.target_index, -1].unsqueeze(1).expand_as(still))


def test_a_few_steps_lower_the_loss(data) -> None:
    torch.manual_seed(0)
    net = MtpGNNRNN("gr")
    # the loss is ruled by the ~300 ft travelled in 5 s, which lr 1e-3 takes many steps to reach
    opt = torch.optim.Adam(net.parameters(), lr=1e-2)
    b = next(iter(MtpLoader(data, data.split_index("train"), 16)))
    losses = []
    for _ in range(15):
        opt.zero_grad()
        loss = weighted_mse(net(b.x, b.edge_index, b.target_index), b.y)
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert all(later < earlier for earlier, later in zip(losses, losses[1:], strict=False))
    assert losses[-1] < 0.95 * losses[0]


# --------------------------------------------------------------------------------- training


def test_run_folder_same_seed_same_numbers(build: Path, run: Path, tmp_path: Path) -> None:
    assert {p.name for p in run.iterdir()} == {
        "config.json",
        "metrics.csv",
        "best.pt",
        "last.pt",
        "standardisation.json",
    }
    config = json.loads((run / "config.json").read_text())
    assert (config["task"], config["model"], config["parameters"]) == ("mtp", "gr", 88_562)
    assert config["train_targets"] > config["train_samples"] > 0
    again = train(build, tmp_path / "again", epochs=2, batch_size=16)
    other = train(build, tmp_path / "other", epochs=2, batch_size=16, seed=1)
    assert _scores(run) == _scores(again.run) != _scores(other.run)
    rows = _scores(run)
    assert float(rows[1]["train_loss"]) < float(rows[0]["train_loss"])


def test_resume_continues_as_if_never_stopped(build: Path, tmp_path: Path) -> None:
    # the paper's constant learning rate: raising --epochs goes on exactly
    straight = train(build, tmp_path / "straight", epochs=2, batch_size=16, recipe="paper")
    train(build, tmp_path / "resumed", epochs=1, batch_size=16, recipe="paper")
    resumed = train(build, tmp_path / "resumed", epochs=2, batch_size=16, recipe="paper")
    assert resumed.resumed_from == 1 and resumed.epochs_done == 2
    assert _scores(resumed.run) == _scores(straight.run)
    with pytest.raises(ModelError, match="batch_size=16"):
        train(build, tmp_path / "resumed", epochs=3, batch_size=8, recipe="paper")


def test_checkpoint_round_trip_and_evaluation(build: Path, run: Path, data) -> None:
    net, config = load_run(run)
    best = torch.load(run / "best.pt", weights_only=True)
    assert config["best_epoch"] == best["epoch"]
    assert all(torch.equal(net.state_dict()[k], v) for k, v in best["model"].items())
    ev = evaluate([run])
    assert [r.label for r in ev.results] == ["GR", "CV"] and ev.split == "val"
    p = predict(MtpTask(), net, MtpLoader(data, data.split_index("val"), 7), torch.device("cpu"))
    # the table's row is the best epoch's validation RMSE, whatever the batching
    assert ev.results[0].rmse_m == pytest.approx(p.rmse_m()[[1, 3, 5, 7, 9]].tolist(), rel=1e-5)
    history = torch.load(run / "last.pt", weights_only=True)["history"]
    assert ev.results[0].rmse_m[-1] == pytest.approx(
        history[best["epoch"] - 1]["val_rmse_5s"], rel=1e-5
    )
    from rich.console import Console

    console = Console(record=True, width=120)
    console.print(ev.to_rich())
    text = console.export_text()
    assert "GR" in text and "CV" in text and "5 s" in text


def test_stp_runs_and_devices_are_refused(build: Path, tmp_path: Path) -> None:
    stp_run = tmp_path / "stp"
    stp_run.mkdir()
    (stp_run / "config.json").write_text(json.dumps({"model": "gr", "future_points": 10}))
    (stp_run / "best.pt").write_bytes(b"")
    with pytest.raises(ModelError, match="'stp' run"):
        evaluate([stp_run], build)
    if not torch.cuda.is_available():
        with pytest.raises(ModelError, match="CUDA is not available"):
            train(build, tmp_path / "cuda", epochs=1, device="cuda")
    with pytest.raises(ModelError, match="expected cpu or cuda"):
        evaluate([], build, device="tpu")


def test_plot_writes_scenes_and_curves(build: Path, run: Path, tmp_path: Path) -> None:
    paths = plot([run], tmp_path / "plots", kinds=["scenes", "curves"], num_scenes=2)
    assert sorted(p.name for p in paths) == ["mtp-curves.png", "mtp-scenes.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    again = plot([run], tmp_path / "again", kinds=["scenes"], num_scenes=2)
    assert again[0].read_bytes() == (tmp_path / "plots" / "mtp-scenes.png").read_bytes()


# ------------------------------------------------------------------------ lazy reading


@pytest.fixture(scope="module")
def small_groups(build: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The same build written again as two shards of row groups of 40 samples."""
    from model.shards import shard_files

    table = pq.read_table(shard_files(build))
    folder = tmp_path_factory.mktemp("groups")
    (folder / "shards").mkdir()
    half = table.num_rows // 2
    pq.write_table(table.slice(0, half), folder / "shards/part-00000.parquet", row_group_size=40)
    pq.write_table(table.slice(half), folder / "shards/part-00001.parquet", row_group_size=40)
    (folder / "manifest.json").write_bytes((build / "manifest.json").read_bytes())
    relist_files(folder)
    return folder


def _same(a, b) -> None:
    for name in ("x", "edge_index", "ptr", "target_index", "y", "target_position", "rows"):
        assert torch.equal(getattr(a, name), getattr(b, name)), name


def test_lazy_reads_equal_the_whole_build(small_groups: Path, data) -> None:
    from model.mtp.data import MtpBuild

    lazy = MtpBuild(small_groups)
    assert lazy.num_samples == data.num_samples and len(lazy._groups) > 4
    assert [lazy.split_names[i] for i in lazy.split] == [data.split_names[i] for i in data.split]
    for name in ("train", "val"):
        assert torch.equal(lazy.split_index(name), data.split_index(name))
    rows = torch.randperm(data.num_samples, generator=torch.Generator().manual_seed(0))[:57]
    got, want = lazy.read(rows), data.select(rows)
    for name in ("hist", "hist_mask", "fut", "fut_mask", "node_slots", "node_ids", "ego_id"):
        assert torch.equal(getattr(got, name), getattr(want, name)), name
    assert [got.segment_names[i] for i in got.segment] == [
        want.segment_names[i] for i in want.segment
    ]


def test_chunk_loader_unshuffled_equals_the_in_memory_loader(small_groups: Path, data) -> None:
    from model.mtp.data import MtpBuild, MtpChunkLoader

    index = data.split_index("train")
    lazy = MtpChunkLoader(MtpBuild(small_groups), index, 16, chunk_rows=50)
    eager = MtpLoader(data, index, 16)
    assert len(lazy) == len(eager)
    for a, b in zip(lazy, eager, strict=True):
        _same(a, b)


def test_chunk_loader_shuffles_every_sample_once(small_groups: Path, data) -> None:
    from model.mtp.data import MtpBuild, MtpChunkLoader

    build = MtpBuild(small_groups)
    index = data.split_index("train")

    def rows(seed: int) -> list[int]:
        g = torch.Generator().manual_seed(seed)
        loader = MtpChunkLoader(build, index, 16, shuffle=True, generator=g, chunk_rows=50)
        batches = list(loader)
        assert len(batches) == len(loader)
        assert all(b.num_graphs == 16 for b in batches[:-1])
        for b in batches:  # each batch's tensors are its rows' samples
            _same(b, collate_mtp(*_sample_tensors(data, b.rows), b.rows))
        return torch.cat([b.rows for b in batches]).tolist()

    first = rows(0)
    assert sorted(first) == index.tolist()
    assert first == rows(0) != rows(1)
    assert first != index.tolist()


def _sample_tensors(data, rows: torch.Tensor):
    return (
        data.hist[rows],
        data.hist_mask[rows],
        data.node_slots[rows],
        data.fut[rows],
        data.fut_mask[rows],
    )


def test_training_on_small_row_groups_equals_one_row_group(
    build: Path, small_groups: Path, tmp_path: Path
) -> None:
    # unshuffled validation is batch-for-batch the same; the shuffled epochs differ, so compare
    # the evaluation of one set of weights on both layouts
    run = train(build, tmp_path / "run", epochs=1, batch_size=16).run
    a = evaluate([run], build, batch_size=16)
    b = evaluate([run], small_groups, batch_size=16, other_build=True)  # same rows, other files
    assert a.results[0].rmse_m == pytest.approx(b.results[0].rmse_m, rel=1e-6)
    assert a.num_targets == b.num_targets
