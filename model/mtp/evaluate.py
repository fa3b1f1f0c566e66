"""The paper's Table II (MTP RMSE at 1-5 s over all present targets) beside constant velocity."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from model.baseline import ConstantVelocity
from model.errors import ModelError
from model.evaluate import LABELS, resolve_device
from model.metrics import FT_TO_M, HORIZONS_S, RmseAccumulator, horizon_steps, weighted_mse
from model.mtp.data import MtpLoader, MtpShards, MtpTensors
from model.mtp.network import MtpGNNRNN
from model.typing import StrPath


@dataclass(frozen=True)
class MtpPredictions:
    r"""A model's predictions of every present target over some samples, in ft.

    Shapes (``M`` targets): ``pred``, ``fut`` :math:`(M, T_f, 2)`; ``rows`` :math:`(M,)` the
    sample (row number in the build) and ``position`` :math:`(M,)` the target position 1-8
    of each target, in sample order then position order.
    """

    pred: Tensor
    fut: Tensor
    rows: Tensor
    position: Tensor

    @property
    def num_targets(self) -> int:
        """Number of targets ``M``."""
        return int(self.pred.shape[0])

    def rmse_m(self) -> Tensor:
        """RMSE over the targets per future step, metres, :math:`(T_f,)`."""
        acc = RmseAccumulator(self.pred.shape[1])
        acc.update(self.pred, self.fut)
        return acc.compute()

    def loss(self) -> float:
        """The training loss over these targets."""
        return float(weighted_mse(self.pred.double(), self.fut.double()))

    def dense(self, data: MtpTensors) -> Tensor:
        """The predictions laid out as ``data.fut``, :math:`(B, 8, T_f, 2)`, zeros elsewhere."""
        out = torch.zeros_like(data.fut)
        out[self.rows, self.position - 1] = self.pred.to(out.dtype)
        return out


@torch.no_grad()
def predict_mtp(net: torch.nn.Module, loader: MtpLoader, device: torch.device) -> MtpPredictions:
    """Run ``net`` over every batch of ``loader`` (in evaluation mode) and gather the targets."""
    was_training = net.training
    net.eval()
    preds, futs, rows, positions = [], [], [], []
    for batch in loader:
        batch = batch.to(device)
        preds.append(net(batch.x, batch.edge_index, batch.target_index).float().cpu())
        futs.append(batch.y.cpu())
        rows.append(batch.rows.cpu()[batch.target_sample.cpu()])
        positions.append(batch.target_position.cpu())
    net.train(was_training)
    if not preds:
        empty = torch.empty(0, 0, 2)
        none = torch.empty(0, dtype=torch.long)
        return MtpPredictions(empty, empty, none, none)
    return MtpPredictions(torch.cat(preds), torch.cat(futs), torch.cat(rows), torch.cat(positions))


def load_mtp_run(
    run: StrPath, device: torch.device | None = None
) -> tuple[MtpGNNRNN, dict[str, Any]]:
    """The network of an MTP run folder at its best epoch, and the run's ``config.json``."""
    run = Path(run)
    config_path, best = run / "config.json", run / "best.pt"
    if not config_path.is_file() or not best.is_file():
        raise ModelError(f"{run}: not a finished run folder (needs config.json and best.pt)")
    try:
        config = json.loads(config_path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ModelError(f"{config_path}, line {exc.lineno}: not valid JSON ({exc.msg})") from None
    if config.get("task", "stp") != "mtp":
        raise ModelError(
            f"{run}: a {config.get('task', 'stp')!r} run; MTP evaluation needs a run of "
            "`ngsim train --task mtp`"
        )
    net = MtpGNNRNN(
        config["model"], future_points=config["future_points"], residual=config["residual"]
    )
    state = torch.load(best, map_location=device or "cpu", weights_only=True)
    net.load_state_dict(state["model"])
    config = {**config, "best_epoch": int(state["epoch"])}
    return net.to(device or "cpu"), config


@dataclass(frozen=True)
class MtpModelResult:
    r"""One row of Table II; ``displacement_m`` :math:`(M, H)` per target at the horizons."""

    label: str
    model: str
    run: str | None
    epoch: int | None
    rmse_m: list[float]
    displacement_m: Tensor = field(repr=False)
    predictions: MtpPredictions = field(repr=False)


@dataclass(frozen=True)
class MtpEvaluation:
    """Table II over one split of one MTP build: a row per run, plus the baseline."""

    data: str
    split: str
    num_samples: int
    num_targets: int
    horizons_s: tuple[int, ...]
    results: list[MtpModelResult]

    def as_dict(self) -> dict[str, Any]:
        """A JSON-able summary (no per-target arrays)."""
        return {
            "task": "mtp",
            "data": self.data,
            "split": self.split,
            "num_samples": self.num_samples,
            "num_targets": self.num_targets,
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
            title=(
                f"MTP RMSE (m) over {self.num_targets:,} targets of {self.num_samples:,} "
                f"samples, {self.split} split of {self.data}"
            ),
            title_justify="left",
        )
        table.add_column("model")
        table.add_column("run")
        for h in self.horizons_s:
            table.add_column(f"{h} s", justify="right")
        names = [Path(r.run).name for r in self.results if r.run is not None]
        short = len(set(names)) == len(names)
        for r in self.results:
            run = (
                "-"
                if r.run is None
                else f"{Path(r.run).name if short else r.run} (epoch {r.epoch})"
            )
            table.add_row(r.label, run, *(f"{v:.2f}" for v in r.rmse_m))
        return table


def _choose_split(data: MtpTensors, split: str | None) -> str:
    if split is None:
        split = "test" if data.split_index("test").numel() else "val"
    if data.split_index(split).numel() == 0:
        raise ModelError(
            f"the build has no {split!r} samples (it has {', '.join(data.split_names)})"
        )
    return split


def evaluate_mtp(
    runs: list[StrPath],
    data_dir: StrPath | None = None,
    split: str | None = None,
    device: str = "cpu",
    batch_size: int = 256,
    baseline: bool = True,
) -> MtpEvaluation:
    """Table II of each MTP run (best epoch) and of constant velocity on one MTP build.

    Args:
        runs: Run folders written by :func:`model.mtp.train.train_mtp` (may be empty with
            ``data_dir``).
        data_dir: The build to evaluate on; by default the one the runs were trained on.
        split: ``train``, ``val`` or ``test``; by default ``test`` if present, else ``val``.
        device: ``cpu`` or ``cuda``.
        batch_size: Samples (egos) per forward pass.
        baseline: Add the constant-velocity row (each target extrapolated on its own).
    """
    dev = resolve_device(device)
    loaded = [(Path(r), *load_mtp_run(r, dev)) for r in runs]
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
    data = MtpShards(data_dir).data
    split = _choose_split(data, split)
    for path, _, cfg in loaded:
        if cfg["future_points"] != data.future_points:
            raise ModelError(
                f"{path}: trained for {cfg['future_points']} future points, "
                f"the build has {data.future_points}"
            )
    steps = horizon_steps(data.future_step_s, data.future_points)
    index = data.split_index(split)
    loader = MtpLoader(data, index, batch_size)
    models: list[tuple[str, str, str | None, int | None, torch.nn.Module]] = [
        (LABELS[cfg["model"]], cfg["model"], str(path), cfg["best_epoch"], net)
        for path, net, cfg in loaded
    ]
    if baseline:
        cv = ConstantVelocity(data.history_step_s, data.future_step_s, data.future_points)
        models.append((LABELS["cv"], "cv", None, None, cv.to(dev)))
    results = []
    for label, kind, run, epoch, net in models:
        p = predict_mtp(net, loader, dev)
        disp = (p.pred - p.fut).square().sum(-1).sqrt()[:, steps] * FT_TO_M
        rmse = p.rmse_m()[steps]
        results.append(MtpModelResult(label, kind, run, epoch, [float(v) for v in rmse], disp, p))
    return MtpEvaluation(
        str(data_dir), split, int(index.numel()), data.num_targets(index), HORIZONS_S, results
    )
