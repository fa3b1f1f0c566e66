"""CS-LSTM on a tiny synthetic cslstm build: the released schedule, one table with RMSE,
both NLLs, ADE and FDE, a predictions file whose figures a plain numpy reference recomputes,
and runs of different builds refused."""

from __future__ import annotations

import io
import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import torch
from typer.testing import CliRunner

from cli.main import app
from model.cslstm.task import CslstmTask
from model.errors import ModelError
from model.evaluate import evaluate
from model.recipe import RECIPES, recipe_loss, training_statistics, wrap
from model.train import train
from ngsim_pipeline.build import build
from ngsim_pipeline.params import CSLSTM_PRESET
from ngsim_pipeline.synth import synthesize
from tests.support.reference import cslstm_metrics_reference as ref

KEYS = ("1s", "2s", "3s", "4s", "5s")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    raw = tmp_path_factory.mktemp("raw")
    synthesize(raw / "trajectories-0805am-0820am.txt", location="us-101", minutes=0.3, seed=5)
    synthesize(raw / "trajectories-0500-0515.txt", location="i-80", minutes=0.3, seed=6)
    out = tmp_path_factory.mktemp("build") / "b"
    build([raw], out, params=CSLSTM_PRESET, progress=False)
    return out


@pytest.fixture(scope="module")
def runs(tiny: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("runs")
    torch.set_num_threads(1)
    out = {}
    for model, epochs in (("cslstm-m", 2), ("vlstm", 1), ("gr", 1)):
        out[model] = train(tiny, root / model, model=model, epochs=epochs, batch_size=256).run
    return out


def test_cslstm_models_default_to_the_released_recipe(runs: dict[str, Path]) -> None:
    config = json.loads((runs["cslstm-m"] / "config.json").read_text())
    assert config["recipe"] == "released" and config["parameters"] == 194_954
    assert config["lr"] == 1e-3 and config["grad_clip"] == 10.0
    assert json.loads((runs["gr"] / "config.json").read_text())["recipe"] == "default"
    assert RECIPES["released"].pretrain_epochs(8) == 5
    assert (RECIPES["released"].epochs, RECIPES["released"].batch_size) == (8, 128)


def test_training_prints_the_network_and_its_parameter_count(tiny: Path, tmp_path: Path) -> None:
    from rich.console import Console

    shown = io.StringIO()
    console = Console(file=shown, width=300)
    train(tiny, tmp_path / "v", model="vlstm", epochs=1, batch_size=512, console=console)
    assert "training V-LSTM (110,853 parameters) on " in shown.getvalue()


def test_pretraining_is_the_masked_mse_of_the_true_manoeuvre(tiny: Path) -> None:
    task = CslstmTask()
    data = task.load(tiny)
    batch = next(iter(task.batches(data, data.split_index("train")[:64], 64)))
    torch.manual_seed(0)
    net = task.network("cslstm-m", 25, {}).train()
    out = task.forward(net, batch)
    released = RECIPES["released"]
    mse = recipe_loss(released, task, net, out, batch, pretraining=True)
    m = batch.y_mask
    by_hand = ((out.mean[:, 0] - batch.y) ** 2).sum(-1)[m].mean()
    torch.testing.assert_close(mse, by_hand)
    nll = recipe_loss(released, task, net, out, batch, pretraining=False)
    assert float(nll.detach()) != pytest.approx(float(mse.detach()))


def test_a_standardised_recipe_trains_a_distribution_on_its_likelihood(tiny: Path) -> None:
    task = CslstmTask()
    data = task.load(tiny)
    index = data.split_index("train")[:64]
    batch = next(iter(task.batches(data, index, 64)))
    stats = training_statistics(task, data, index, offset_baseline=True)
    torch.manual_seed(0)
    net = wrap(RECIPES["default"], task, task.network("cslstm-m", 25, {}), stats).train()
    out = task.forward(net, batch)
    # the means are the baseline's extrapolation plus the scaled network output
    assert torch.isfinite(out.mean).all() and out.mean.shape == (64, 1, 25, 2)
    loss = recipe_loss(RECIPES["default"], task, net, out, batch)
    torch.testing.assert_close(loss, task.loss(out, batch))
    mse = recipe_loss(RECIPES["default"], task, net, out, batch, pretraining=True)
    by_hand = ((out.mean[:, 0] - batch.y) / net.output_scale).square().sum(-1)[batch.y_mask]
    torch.testing.assert_close(mse, by_hand.mean())


def test_one_table_with_both_nlls_and_null_for_point_models(runs: dict[str, Path]) -> None:
    ev = evaluate(list(runs.values()), split="val")
    d = ev.as_dict()
    labels = [r["label"] for r in d["results"]]
    assert labels == ["CS-LSTM(M)", "V-LSTM", "GR", "CV"]
    for row in d["results"]:
        for key in ("rmse_m", "ade_m", "fde_m"):
            assert list(row[key]) == list(KEYS) and all(np.isfinite(list(row[key].values())))
        has_distribution = row["model"] in ("cslstm-m", "vlstm")
        for key in ("nll_released", "nll_normal_m"):
            if has_distribution:
                assert list(row[key]) == list(KEYS)
            else:
                assert row[key] is None
    # FDE at a horizon is the mean displacement there; ADE up to 1 s is below FDE at 5 s
    for r in ev.results:
        assert r.fde_m[-1] == pytest.approx(float(np.nanmean(r.displacement_m[:, -1])), rel=1e-6)
        assert r.ade_m[0] < r.fde_m[-1]
    result = CliRunner().invoke(app, ["evaluate", *map(str, runs.values()), "--split", "val"])
    assert result.exit_code == 0, result.output
    for text in ("CS-LSTM(M)", "NLL released", "NLL normal (m)", "ADE (m)", "not a density"):
        assert text in result.output


@pytest.mark.parametrize("model", ["cslstm-m", "vlstm", "gr"])
def test_predictions_file_recomputes_the_evaluated_figures(
    runs: dict[str, Path], tmp_path: Path, model: str
) -> None:
    path = tmp_path / "pred.parquet"
    result = CliRunner().invoke(
        app, ["evaluate", str(runs[model]), "--split", "val", "--json", "--predictions", str(path)]
    )
    assert result.exit_code == 0, result.output
    row = json.loads(result.stdout)["results"][0]
    table = pq.read_table(path)
    evaluated_on = json.loads(result.stdout)["build_digest"]
    assert evaluated_on["sha256"]
    assert json.loads(table.schema.metadata[b"build_digest"]) == evaluated_on
    assert table.column_names == [
        "ds_id",
        "vehicle_id",
        "frame",
        "future_ft",
        "present",
        "mean_ft",
        "inv_sigma_per_ft",
        "rho",
        "mode_prob",
        "scored_mode",
    ]
    n = table.num_rows
    assert n == json.loads(result.stdout)["num_samples"]
    modes = 6 if model == "cslstm-m" else 1
    col = {name: table.column(name).to_pylist() for name in table.column_names}
    fut = np.array(col["future_ft"], dtype=np.float64).reshape(n, 25, 2)
    present = np.array(col["present"], dtype=bool)
    mean = np.array(col["mean_ft"], dtype=np.float64).reshape(n, modes, 25, 2)
    scored = np.array(col["scored_mode"])
    assert np.all(fut[~present] == 0)
    steps = [4, 9, 14, 19, 24]
    rmse = ref.rmse_m(mean, scored, fut, present)[steps]
    np.testing.assert_allclose(rmse, [row["rmse_m"][k] for k in KEYS], atol=1e-4)
    if model == "gr":
        assert all(v is None for v in col["inv_sigma_per_ft"] + col["rho"] + col["mode_prob"])
        assert row["nll_released"] is None and set(scored) == {0}
        return
    inv = np.array(col["inv_sigma_per_ft"], dtype=np.float64).reshape(n, modes, 25, 2)
    rho = np.array(col["rho"], dtype=np.float64).reshape(n, modes, 25)
    if modes == 1:
        assert all(v is None for v in col["mode_prob"])
        prob = np.ones((n, 1))
    else:
        prob = np.array(col["mode_prob"], dtype=np.float64)
        np.testing.assert_allclose(prob.sum(1), 1, atol=1e-5)
        assert np.all(scored == prob.argmax(1))
    for key, fn in (("nll_released", ref.nll_released), ("nll_normal_m", ref.nll_normal_m)):
        got = fn(mean, inv, rho, prob, fut, present)[steps]
        np.testing.assert_allclose(got, [row[key][k] for k in KEYS], rtol=1e-4, atol=1e-3)


def test_predictions_need_one_run_and_leave_nothing_on_failure(
    runs: dict[str, Path], tmp_path: Path
) -> None:
    path = tmp_path / "p.parquet"
    result = CliRunner().invoke(
        app, ["evaluate", *map(str, runs.values()), "--predictions", str(path)]
    )
    assert result.exit_code == 1 and "one run" in result.output and not path.exists()
    bad = tmp_path / "missing" / "p.parquet"
    result = CliRunner().invoke(app, ["evaluate", str(runs["gr"]), "--predictions", str(bad)])
    assert result.exit_code == 1 and "does not exist" in result.output
    assert list(tmp_path.iterdir()) == []


def test_runs_of_different_builds_are_refused(runs: dict[str, Path], tmp_path: Path) -> None:
    other = tmp_path / "other"
    shutil.copytree(runs["gr"], other)
    config = json.loads((other / "config.json").read_text())
    config["build_digest"]["sha256"] = "0" * 64  # as if trained on a rebuilt folder
    (other / "config.json").write_text(json.dumps(config))
    with pytest.raises(ModelError, match="different builds"):
        evaluate([runs["vlstm"], other], split="val")
    # a run from before digests: its recorded path and manifest hash name its build
    del config["build_digest"]
    config["data_manifest_sha256"] = "0" * 64
    (other / "config.json").write_text(json.dumps(config))
    with pytest.raises(ModelError, match="different builds"):
        evaluate([runs["vlstm"], other], split="val")


def test_the_default_recipe_trains_a_cslstm_variant_too(tiny: Path, tmp_path: Path) -> None:
    run = train(tiny, tmp_path / "d", model="cslstm", epochs=1, batch_size=256, recipe="default")
    row = evaluate([run.run], split="val", baseline=False).as_dict()["results"][0]
    assert row["label"] == "CS-LSTM"
    assert all(np.isfinite(list(row["rmse_m"].values())))
    assert all(np.isfinite(list(row["nll_released"].values())))
