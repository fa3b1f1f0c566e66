"""Evaluation on a tiny build, the baseline by an independent computation, CLI and plots."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import torch
from typer.testing import CliRunner

from cli.main import app
from model.errors import ModelError
from model.evaluate import evaluate
from model.plots import plot
from model.shards import shard_files
from model.train import train
from tests.support.shard_factory import write_build


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Path]]:
    root = tmp_path_factory.mktemp("eval")
    build = write_build(root / "build", num_targets=5, samples_per_target=12, seed=2)
    out = [train(build, root / m, m, epochs=1, batch_size=16).run for m in ("r", "gr")]
    return build, out


def _cv_rmse_by_numpy(build: Path, split: str) -> np.ndarray:
    """Constant velocity straight from the Parquet rows: last step of 0.2 s, horizons 1..5 s."""
    table = pq.read_table(shard_files(build))
    keep = np.array(table.column("split").to_pylist()) == split
    hist = np.array(table.column("hist").to_pylist(), dtype=np.float64)[keep].reshape(-1, 9, 16, 2)
    fut = np.array(table.column("fut").to_pylist(), dtype=np.float64)[keep].reshape(-1, 10, 2)
    last, prev = hist[:, 0, -1], hist[:, 0, -2]
    out = []
    for h in (1, 2, 3, 4, 5):
        pred = last + (last - prev) / 0.2 * h
        err = ((pred - fut[:, 2 * h - 1]) ** 2).sum(axis=1)
        out.append(np.sqrt(err.mean()) * 0.3048)
    return np.array(out)


def test_table_one_with_baseline(runs: tuple[Path, list[Path]]) -> None:
    build, run_dirs = runs
    ev = evaluate(run_dirs)
    assert ev.split == "val" and ev.data == str(build.resolve())
    assert [r.label for r in ev.results] == ["R", "GR", "CV"]
    cv = ev.results[-1]
    assert cv.rmse_m == pytest.approx(_cv_rmse_by_numpy(build, "val").tolist(), rel=1e-5)
    for r in ev.results:
        assert r.displacement_m.shape == (ev.num_samples, 5)
        # RMSE is the root of the mean squared displacement
        assert r.rmse_m == pytest.approx(
            r.displacement_m.square().mean(0).sqrt().tolist(), rel=1e-5
        )
    d = ev.as_dict()
    assert d["results"][0]["rmse_m"]["5s"] == pytest.approx(ev.results[0].rmse_m[-1], abs=1e-4)


def test_baseline_alone_and_errors(runs: tuple[Path, list[Path]], tmp_path: Path) -> None:
    build, _ = runs
    ev = evaluate([], build, split="train")
    assert [r.label for r in ev.results] == ["CV"]
    with pytest.raises(ModelError, match="no 'test' samples"):
        evaluate([], build, split="test")
    with pytest.raises(ModelError, match="not a finished run folder"):
        evaluate([tmp_path])


def test_cli_evaluate_json_and_table(runs: tuple[Path, list[Path]]) -> None:
    _, run_dirs = runs
    runner = CliRunner()
    result = runner.invoke(app, ["evaluate", *map(str, run_dirs), "--json"])
    assert result.exit_code == 0, result.output
    assert [r["label"] for r in json.loads(result.output)["results"]] == ["R", "GR", "CV"]
    result = runner.invoke(app, ["evaluate", *map(str, run_dirs)])
    assert result.exit_code == 0 and "5 s" in result.output and "CV" in result.output
    result = runner.invoke(app, ["evaluate", "/nonexistent/run"])
    assert result.exit_code == 1 and "not a finished run folder" in result.output


def test_cli_train_refuses_missing_cuda(runs: tuple[Path, list[Path]], tmp_path: Path) -> None:
    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    build, _ = runs
    result = CliRunner().invoke(
        app, ["train", str(build), "--out", str(tmp_path / "r"), "--device", "cuda"]
    )
    assert result.exit_code == 1 and "CUDA is not available" in result.output


def test_plots_are_pngs(runs: tuple[Path, list[Path]], tmp_path: Path) -> None:
    _, run_dirs = runs
    written = plot(run_dirs, tmp_path / "plots", num_scenes=2)
    assert sorted(p.name for p in written) == ["boxes.png", "curves.png", "scenes.png"]
    for p in written:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000
    again = plot(run_dirs, tmp_path / "again", kinds=["boxes"])
    assert again[0].read_bytes() == (tmp_path / "plots" / "boxes.png").read_bytes()
    result = CliRunner().invoke(
        app, ["plot", *map(str, run_dirs), "--out", str(tmp_path / "cli"), "--kind", "curves"]
    )
    assert result.exit_code == 0 and (tmp_path / "cli" / "curves.png").is_file()
