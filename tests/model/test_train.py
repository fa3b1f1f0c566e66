"""Training: the loss goes down, runs are reproducible, checkpoints resume and round-trip."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import torch

from model.errors import ModelError
from model.evaluate import load_run
from model.metrics import weighted_mse
from model.networks import GNNRNN
from model.predict import predict
from model.stp.data import StarGraphLoader, StarGraphShards
from model.stp.task import StpTask
from model.train import train
from tests.support.shard_factory import (
    write_build,
)

pytestmark = pytest.mark.usefixtures("one_thread")

_SCORES = ("epoch", "train_loss", "val_loss", "val_rmse_1s", "val_rmse_5s")


@pytest.fixture(scope="module")
def build(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_build(tmp_path_factory.mktemp("build"), num_targets=4, samples_per_target=16)


def _scores(run: Path) -> list[dict[str, str]]:
    with (run / "metrics.csv").open() as f:
        return [{k: row[k] for k in _SCORES} for row in csv.DictReader(f)]


def test_a_few_steps_lower_the_loss(build: Path) -> None:
    data = StarGraphShards(build).data
    torch.manual_seed(0)
    net = GNNRNN("gr")
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    batch = next(iter(StarGraphLoader(data, data.split_index("train"), 16)))
    losses = []
    for _ in range(15):
        opt.zero_grad()
        loss = weighted_mse(net(batch.x, batch.edge_index, batch.target_index), batch.y)
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert losses[-1] < 0.99 * losses[0]


def test_run_folder_and_same_seed_same_numbers(build: Path, tmp_path: Path) -> None:
    a = train(build, tmp_path / "a", "g", epochs=1, batch_size=16, seed=3)
    b = train(build, tmp_path / "b", "g", epochs=1, batch_size=16, seed=3)
    c = train(build, tmp_path / "c", "g", epochs=1, batch_size=16, seed=4)
    assert {p.name for p in (tmp_path / "a").iterdir()} == {
        "config.json",
        "metrics.csv",
        "best.pt",
        "last.pt",
        "standardisation.json",  # the default recipe's training-split statistics
    }
    assert _scores(a.run) == _scores(b.run) != _scores(c.run)
    wa = torch.load(a.run / "best.pt", weights_only=True)["model"]
    wb = torch.load(b.run / "best.pt", weights_only=True)["model"]
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    config = json.loads((a.run / "config.json").read_text())
    assert (config["model"], config["epochs"], config["parameters"]) == ("g", 1, 80_370)
    assert (config["recipe"], config["lr"]) == ("default", 0.003)
    row = next(csv.DictReader((a.run / "metrics.csv").open()))
    assert 0 < float(row["data_share"]) < 1 and float(row["samples_per_s"]) > 0


def test_resume_continues_as_if_never_stopped(build: Path, tmp_path: Path) -> None:
    # the paper's constant learning rate: raising --epochs goes on exactly (the default
    # recipe's schedule stretches instead, tests/model/test_recipe.py)
    straight = train(build, tmp_path / "straight", "r", epochs=2, batch_size=16, recipe="paper")
    train(build, tmp_path / "resumed", "r", epochs=1, batch_size=16, recipe="paper")
    resumed = train(build, tmp_path / "resumed", "r", epochs=2, batch_size=16, recipe="paper")
    assert resumed.resumed_from == 1 and resumed.epochs_done == 2
    assert _scores(straight.run) == _scores(resumed.run)
    again = train(build, tmp_path / "resumed", "r", epochs=2, batch_size=16, recipe="paper")
    assert again.resumed_from == 2 and again.history == resumed.history  # nothing left to do


def test_resume_with_other_options_is_refused(build: Path, tmp_path: Path) -> None:
    train(build, tmp_path / "run", "r", epochs=1, batch_size=16)
    with pytest.raises(ModelError, match="started with model='r'"):
        train(build, tmp_path / "run", "gr", epochs=2, batch_size=16)


def test_checkpoint_round_trip(build: Path, tmp_path: Path) -> None:
    result = train(build, tmp_path / "run", "gr", epochs=2, batch_size=16)
    net, config = load_run(result.run)
    assert config["best_epoch"] == result.best_epoch
    data = StarGraphShards(build).data
    loader = StarGraphLoader(data, data.split_index("val"), 64)
    rmse = predict(StpTask(), net, loader, torch.device("cpu")).rmse_m()
    best = result.history[result.best_epoch - 1]
    assert rmse[-1].item() == pytest.approx(best["val_rmse_5s"], rel=1e-6)
    assert rmse[1].item() == pytest.approx(best["val_rmse_1s"], rel=1e-6)


def test_bad_requests(build: Path, tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="expected one of gr, g, r"):
        train(build, tmp_path / "x", "grr")
    if not torch.cuda.is_available():
        with pytest.raises(ModelError, match="CUDA is not available"):
            train(build, tmp_path / "x", "gr", device="cuda")
    with pytest.raises(ModelError, match="expected cpu or cuda"):
        train(build, tmp_path / "x", "gr", device="tpu")
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "notes.txt").write_text("mine")
    with pytest.raises(ModelError, match="not a run folder"):
        train(build, tmp_path / "busy", "gr", epochs=1)


def test_resume_on_a_rebuilt_folder_is_refused(tmp_path: Path) -> None:
    build = write_build(tmp_path / "build", num_targets=2, samples_per_target=10, seed=0)
    train(build, tmp_path / "run", "r", epochs=1, batch_size=16)
    write_build(build, num_targets=2, samples_per_target=12, seed=1)  # same folder, new build
    with pytest.raises(ModelError, match="changed since this run started"):
        train(build, tmp_path / "run", "r", epochs=2, batch_size=16)
