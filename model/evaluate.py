"""The paper's Table I for trained runs, side by side with the constant-velocity baseline."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from model.baseline import ConstantVelocity
from model.data import ShardTensors, StarGraphLoader, StarGraphShards
from model.errors import ModelError
from model.metrics import FT_TO_M, HORIZONS_S, RmseAccumulator, horizon_steps, weighted_mse
from model.networks import GNNRNN
from model.runs import cpu_threads
from model.typing import StrPath

#: How the table and the plots name each network.
LABELS = {"gr": "GR", "g": "G", "r": "R", "cv": "CV"}


@dataclass(frozen=True)
class Predictions:
    r"""A model's predictions over some samples, in ft, in sample order.

    Shapes: ``pred``, ``fut`` :math:`(N, T_f, 2)`; ``rows`` :math:`(N,)`.
    """

    pred: Tensor
    fut: Tensor
    rows: Tensor

    def rmse_m(self) -> Tensor:
        """RMSE per future step, metres, :math:`(T_f,)`."""
        acc = RmseAccumulator(self.pred.shape[1])
        acc.update(self.pred, self.fut)
        return acc.compute()

    def loss(self) -> float:
        """The training loss over these samples."""
        return float(weighted_mse(self.pred.double(), self.fut.double()))


@torch.no_grad()
def predict(net: torch.nn.Module, loader: StarGraphLoader, device: torch.device) -> Predictions:
    """Run ``net`` over every batch of ``loader`` (in evaluation mode) and gather the results."""
    was_training = net.training
    net.eval()
    preds, futs, rows = [], [], []
    for batch in loader:
        batch = batch.to(device)
        preds.append(net(batch.x, batch.edge_index, batch.target_index).float().cpu())
        futs.append(batch.y.cpu())
        rows.append(batch.rows.cpu())
    net.train(was_training)
    if not preds:
        empty = torch.empty(0, 0, 2)
        return Predictions(empty, empty, torch.empty(0, dtype=torch.long))
    return Predictions(torch.cat(preds), torch.cat(futs), torch.cat(rows))


def resolve_device(device: str) -> torch.device:
    """The torch device named by ``--device``, or a ModelError when it cannot be used."""
    if device == "cpu":
        return torch.device("cpu")
    if device == "cuda" or device.startswith("cuda:"):
        if not torch.cuda.is_available():
            build = (
                "a CPU-only build" if torch.version.cuda is None else f"CUDA {torch.version.cuda}"
            )
            raise ModelError(
                f"--device {device}: CUDA is not available (torch {torch.__version__}, {build}); "
                "use --device cpu"
            )
        return torch.device(device)
    raise ModelError(f"--device {device!r}: expected cpu or cuda")


def load_run(run: StrPath, device: torch.device | None = None) -> tuple[GNNRNN, dict[str, Any]]:
    """The network of a run folder at its best epoch, and the run's ``config.json``."""
    run = Path(run)
    config_path, best = run / "config.json", run / "best.pt"
    if not config_path.is_file() or not best.is_file():
        raise ModelError(f"{run}: not a finished run folder (needs config.json and best.pt)")
    config = json.loads(config_path.read_text(encoding="utf-8"))
    net = GNNRNN(config["model"], future_points=config["future_points"])
    state = torch.load(best, map_location=device or "cpu", weights_only=True)
    net.load_state_dict(state["model"])
    config = {**config, "best_epoch": int(state["epoch"])}
    return net.to(device or "cpu"), config


@dataclass(frozen=True)
class ModelResult:
    r"""One row of Table I.

    ``displacement_m`` is the per-sample displacement :math:`(N, H)` at the ``H`` horizons,
    for box plots; ``rmse_m`` the RMSE at each horizon.
    """

    label: str
    model: str
    run: str | None
    epoch: int | None
    rmse_m: list[float]
    displacement_m: Tensor = field(repr=False)
    predictions: Predictions = field(repr=False)


@dataclass(frozen=True)
class Evaluation:
    """Table I over one split of one build: a row per run, plus the baseline."""

    data: str
    split: str
    num_samples: int
    horizons_s: tuple[int, ...]
    results: list[ModelResult]

    def as_dict(self) -> dict[str, Any]:
        """A JSON-able summary (no per-sample arrays)."""
        return {
            "data": self.data,
            "split": self.split,
            "num_samples": self.num_samples,
            "horizons_s": list(self.horizons_s),
            "unit": "m",
            "results": [
                {
                    "label": r.label,
                    "model": r.model,
                    "run": r.run,
                    "epoch": r.epoch,
                    "rmse_m": {
                        f"{h}s": round(v, 4) for h, v in zip(self.horizons_s, r.rmse_m, strict=True)
                    },
                }
                for r in self.results
            ],
        }

    def to_rich(self) -> Any:
        """The table as a ``rich.table.Table``."""
        from rich.table import Table

        table = Table(
            title=f"RMSE (m) on {self.split} ({self.num_samples:,} samples) of {self.data}",
            title_justify="left",
        )
        table.add_column("model")
        table.add_column("run")
        for h in self.horizons_s:
            table.add_column(f"{h} s", justify="right")
        names = [Path(r.run).name for r in self.results if r.run is not None]
        short = len(set(names)) == len(names)  # folder names alone when they tell runs apart
        for r in self.results:
            if r.run is None:
                run = "-"
            else:
                run = f"{Path(r.run).name if short else r.run} (epoch {r.epoch})"
            table.add_row(r.label, run, *(f"{v:.2f}" for v in r.rmse_m))
        return table


def choose_split(data: ShardTensors, split: str | None) -> str:
    """``split`` if given, else ``test`` when the build holds one, else ``val``."""
    if split is None:
        split = "test" if data.split_index("test").numel() else "val"
    if data.split_index(split).numel() == 0:
        raise ModelError(
            f"the build has no {split!r} samples (it has {', '.join(data.split_names)})"
        )
    return split


def is_mtp_task(runs: Sequence[StrPath], data_dir: StrPath | None) -> bool:
    """Whether a request is about MTP: the build says so, or else the first run does."""
    from model.mtp.data import is_mtp_build

    if data_dir is not None:
        return is_mtp_build(data_dir)
    for run in runs:
        config = Path(run) / "config.json"
        if config.is_file():
            return json.loads(config.read_text(encoding="utf-8")).get("task") == "mtp"
    return False


def evaluate(
    runs: list[StrPath],
    data_dir: StrPath | None = None,
    split: str | None = None,
    batch_size: int = 512,
    device: str = "cpu",
    baseline: bool = True,
    threads: int = 1,
) -> Evaluation:
    """Table I of each run (best epoch) and of the constant-velocity baseline on one build.

    Args:
        runs: Run folders written by :func:`model.train.train` (may be empty with ``data_dir``).
        data_dir: The build to evaluate on; by default the one the runs were trained on.
        split: ``train``, ``val`` or ``test``; by default ``test`` if present, else ``val``.
        batch_size: Samples per forward pass.
        device: ``cpu`` or ``cuda``.
        baseline: Add the constant-velocity row.
        threads: CPU threads for torch (0: torch's default).

    MTP runs and builds get the paper's Table II from :func:`model.mtp.evaluate.evaluate_mtp`.
    """
    if is_mtp_task(runs, data_dir):
        from model.mtp.evaluate import evaluate_mtp

        return evaluate_mtp(list(runs), data_dir, split, device=device)
    dev = resolve_device(device)
    loaded = [(Path(r), *load_run(r, dev)) for r in runs]
    if data_dir is None:
        trained_on = sorted({cfg["data"] for _, _, cfg in loaded})
        if not trained_on:
            raise ModelError("give at least one run folder or --data DIR")
        if len(trained_on) > 1:
            raise ModelError(
                f"the runs were trained on different builds ({', '.join(trained_on)}); "
                "pick one with --data DIR"
            )
        data_dir = trained_on[0]
    shards = StarGraphShards(data_dir)
    data = shards.data
    split = choose_split(data, split)
    for path, _, cfg in loaded:
        if cfg["future_points"] != data.future_points:
            raise ModelError(
                f"{path}: trained for {cfg['future_points']} future points, "
                f"the build has {data.future_points}"
            )
    steps = horizon_steps(data.future_step_s, data.future_points)
    loader = StarGraphLoader(data, data.split_index(split), batch_size)
    models: list[tuple[str, str, str | None, int | None, torch.nn.Module]] = [
        (LABELS[cfg["model"]], cfg["model"], str(path), cfg["best_epoch"], net)
        for path, net, cfg in loaded
    ]
    if baseline:
        cv = ConstantVelocity(data.history_step_s, data.future_step_s, data.future_points)
        models.append((LABELS["cv"], "cv", None, None, cv.to(dev)))
    results = []
    for label, kind, run, epoch, net in models:
        with cpu_threads(threads):
            p = predict(net, loader, dev)
        disp = (p.pred - p.fut).square().sum(-1).sqrt()[:, steps] * FT_TO_M
        rmse = p.rmse_m()[steps]
        results.append(ModelResult(label, kind, run, epoch, [float(v) for v in rmse], disp, p))
    return Evaluation(str(data_dir), split, loader.num_samples, HORIZONS_S, results)
