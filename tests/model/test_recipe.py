"""Training recipes: recorded and reloaded, training-split statistics, applied at evaluation,
and the paper's recipe training exactly as the plain loop of docs/selection.md §6 does."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest
import torch
from rich.console import Console

from model.errors import ModelError
from model.evaluate import evaluate, load_run
from model.metrics import weighted_mse
from model.networks import GNNRNN
from model.recipe import STATS_FILE, RecipeNetwork
from model.runs import epoch_generator
from model.stp.data import StarGraphLoader, StarGraphShards
from model.train import train
from tests.support.shard_factory import (
    write_build,
)

pytestmark = pytest.mark.usefixtures("one_thread")


@pytest.fixture(scope="module")
def build(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_build(tmp_path_factory.mktemp("build"), num_targets=4, samples_per_target=16)


@pytest.fixture(scope="module")
def default_run(build: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return train(build, tmp_path_factory.mktemp("runs") / "gr", "gr", epochs=2, batch_size=16).run


def _cv_by_hand(hist: np.ndarray, history_step_s: float, future_step_s: float, steps: int):
    """Constant velocity from the last two history points, (N, T_f, 2)."""
    last, previous = hist[:, -1], hist[:, -2]
    t = future_step_s * np.arange(1, steps + 1)[None, :, None]
    return last[:, None] + t * ((last - previous) / history_step_s)[:, None]


def test_recipe_is_recorded_and_reloaded(build: Path, default_run: Path, tmp_path: Path) -> None:
    config = json.loads((default_run / "config.json").read_text())
    assert (config["recipe"], config["lr"]) == ("default", 0.003)
    net, loaded = load_run(default_run)
    assert isinstance(net, RecipeNetwork) and loaded["recipe"] == "default"
    paper = train(build, tmp_path / "paper", "r", epochs=1, batch_size=16, recipe="paper").run
    assert not (paper / STATS_FILE).exists()
    net, loaded = load_run(paper)
    assert isinstance(net, GNNRNN) and (loaded["recipe"], loaded["lr"]) == ("paper", 0.001)
    # a run folder from before recipes existed: no recipe key, loads and resumes as paper
    old = json.loads((paper / "config.json").read_text())
    del old["recipe"]
    (paper / "config.json").write_text(json.dumps(old))
    state = torch.load(paper / "last.pt", weights_only=True)
    del state["config"]["recipe"], state["digest"]  # nor had it a digest
    torch.save(state, paper / "last.pt")
    net, loaded = load_run(paper)
    assert isinstance(net, GNNRNN) and loaded["recipe"] == "paper"
    resumed = train(build, paper, "r", epochs=2, batch_size=16, recipe="paper")
    assert resumed.resumed_from == 1
    with pytest.raises(ModelError, match="started with recipe='paper'"):
        train(build, paper, "r", epochs=3, batch_size=16)
    with pytest.raises(ModelError, match="--recipe 'fast': expected one of default, paper"):
        train(build, tmp_path / "x", "r", recipe="fast")


def test_statistics_come_from_the_training_split_only(build: Path, default_run: Path) -> None:
    stats = json.loads((default_run / STATS_FILE).read_text())
    data = StarGraphShards(build).data
    hist, mask = data.hist.numpy().astype(np.float64), data.hist_mask.numpy()
    fut = data.fut.numpy().astype(np.float64)
    train_rows = data.split_index("train").numpy()

    def by_hand(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        points = hist[rows][mask[rows]].reshape(-1, 2)  # every present node's history
        cv = _cv_by_hand(hist[rows, 0], data.history_step_s, data.future_step_s, fut.shape[1])
        residual = (fut[rows] - cv).reshape(-1, 2)
        return points.mean(0), points.std(0, ddof=1), np.sqrt((residual**2).mean(0))

    mean, std, scale = by_hand(train_rows)
    assert stats["input_mean"] == pytest.approx(mean.tolist(), rel=1e-9)
    assert stats["input_std"] == pytest.approx(std.tolist(), rel=1e-9)
    # the run's constant velocity is float32 arithmetic, this one float64
    assert stats["output_scale"] == pytest.approx(scale.tolist(), rel=1e-6)
    assert (stats["split"], stats["samples"]) == ("train", len(train_rows))
    everything = by_hand(np.arange(data.num_samples))
    assert stats["output_scale"] != pytest.approx(everything[2].tolist(), rel=1e-6)


def test_evaluation_applies_the_saved_statistics(build: Path, default_run: Path) -> None:
    stats = json.loads((default_run / STATS_FILE).read_text())
    stats["input_mean"] = [v + 1.0 for v in stats["input_mean"]]  # the evaluation must read them
    (default_run / STATS_FILE).write_text(json.dumps(stats))
    ev = evaluate([default_run], split="val")
    # the bare network with the run's weights, standardised and offset here by hand
    inner = GNNRNN("gr")
    best = torch.load(default_run / "best.pt", weights_only=True)["model"]
    inner.load_state_dict({k[4:]: v for k, v in best.items() if k.startswith("net.")})
    inner.eval()
    data = StarGraphShards(build).data
    val = data.split_index("val")
    batch = next(iter(StarGraphLoader(data, val, len(val))))
    mean, std = torch.tensor(stats["input_mean"]), torch.tensor(stats["input_std"])
    with torch.no_grad():
        out = inner((batch.x - mean) / std, batch.edge_index, batch.target_index)
    cv = _cv_by_hand(
        data.hist[val, 0].double().numpy(), data.history_step_s, data.future_step_s, 10
    )
    pred = cv + out.double().numpy() * np.array(stats["output_scale"])
    rmse = np.sqrt(((pred - data.fut[val].double().numpy()) ** 2).sum(-1).mean(0)) * 0.3048
    assert ev.results[0].rmse_m == pytest.approx(rmse[[1, 3, 5, 7, 9]].tolist(), rel=1e-4)


def test_paper_recipe_trains_as_the_plain_loop(build: Path, tmp_path: Path) -> None:
    result = train(build, tmp_path / "paper", "gr", epochs=2, batch_size=16, seed=5, recipe="paper")
    # docs/selection.md §6 written out: Adam 1e-3 on raw feet, the released code's loss and clipping
    data = StarGraphShards(build).data
    torch.manual_seed(5)
    net = GNNRNN("gr")
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    loader = StarGraphLoader(data, data.split_index("train"), 16, shuffle=True)
    for epoch in (1, 2):
        loader.generator = epoch_generator(5, epoch)
        total, seen = 0.0, 0
        for batch in loader:
            optimizer.zero_grad()
            loss = weighted_mse(net(batch.x, batch.edge_index, batch.target_index), batch.y)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
            optimizer.step()
            total += float(loss.detach()) * batch.num_graphs
            seen += batch.num_graphs
        assert result.history[epoch - 1]["train_loss"] == pytest.approx(total / seen, rel=1e-6)


class _StopAfterFirstEpoch(Console):
    """A console that interrupts training as epoch 1 of 2 is reported (as Ctrl-C would)."""

    def __init__(self) -> None:
        super().__init__(file=io.StringIO())

    def print(self, *objects: object, **kwargs: object) -> None:  # type: ignore[override]
        if objects and str(objects[0]).startswith("epoch 1/2"):
            raise KeyboardInterrupt
        super().print(*objects, **kwargs)  # type: ignore[arg-type]


def test_an_interrupted_default_run_resumes_on_its_schedule(build: Path, tmp_path: Path) -> None:
    straight = train(build, tmp_path / "straight", "r", epochs=2, batch_size=16)
    with pytest.raises(ModelError, match="interrupted during epoch 2"):
        train(
            build,
            tmp_path / "resumed",
            "r",
            epochs=2,
            batch_size=16,
            console=_StopAfterFirstEpoch(),
        )
    resumed = train(build, tmp_path / "resumed", "r", epochs=2, batch_size=16)
    assert resumed.resumed_from == 1
    assert [r["train_loss"] for r in resumed.history] == [r["train_loss"] for r in straight.history]
    assert resumed.history[1]["val_rmse_5s"] == straight.history[1]["val_rmse_5s"]


def test_cli_records_the_recipe_and_the_demo_check(build: Path, tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from cli.main import app

    args = ["train", str(build), "--model", "r", "--epochs", "1", "--batch-size", "16"]
    result = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "p"), "--recipe", "paper"])
    assert result.exit_code == 0, result.output
    assert json.loads((tmp_path / "p" / "config.json").read_text())["recipe"] == "paper"
    result = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "q"), "--recipe", "quick"])
    assert result.exit_code != 0 and "--recipe 'quick': expected one of" in result.output
    # the demo's verdict: the horizons at which a row is not below constant velocity
    ev = evaluate([tmp_path / "p"], split="val")
    rows = {r.label: r.rmse_m for r in ev.results}
    by_hand = [h for h, a, b in zip((1, 2, 3, 4, 5), rows["R"], rows["CV"], strict=True) if a >= b]
    assert ev.horizons_not_below("R") == by_hand
    assert ev.horizons_not_below("CV") == [1, 2, 3, 4, 5]
    with pytest.raises(ModelError, match="no 'GR'"):
        ev.horizons_not_below("GR")
