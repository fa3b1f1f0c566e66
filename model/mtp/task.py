"""MTP as a :class:`model.task.Task`: every target of a sample at once, the paper's Table II."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from model.mtp.data import MtpLoader, MtpShards, MtpTensors
from model.mtp.network import MtpGNNRNN
from model.mtp.scenes import pick_mtp_scenes, plot_mtp_scenes
from model.networks import CHANNELS
from model.results import Evaluation, Predictions
from model.task import Task


def dense_predictions(predictions: Predictions, data: MtpTensors) -> Tensor:
    """Predictions laid out as ``data.fut``, :math:`(B, 8, T_f, 2)`, zeros elsewhere."""
    out = torch.zeros_like(data.fut)
    out[predictions.rows, predictions.slot - 1] = predictions.pred.to(out.dtype)
    return out


class MtpTask(Task):
    """The paper's multi-trajectory prediction: one ego, up to eight targets per sample."""

    name = "mtp"
    models = CHANNELS
    options = {"residual": True}
    plot_prefix = "mtp-"
    eval_batch_size = 256
    # constant velocity starts from each target's position at t, as ``residual`` does
    offset_options = {"residual": False}

    def load(self, data_dir: Path) -> MtpTensors:
        """Every sample of an MTP build as whole tensors."""
        return MtpShards(data_dir).data

    def batches(
        self,
        data: MtpTensors,
        index: Tensor,
        batch_size: int,
        shuffle: bool = False,
        generator: torch.Generator | None = None,
    ) -> MtpLoader:
        """Batches of MTP graphs over the samples at ``index``."""
        return MtpLoader(data, index, batch_size, shuffle=shuffle, generator=generator)

    def num_targets(self, data: MtpTensors, index: Tensor) -> int:
        """Present targets over the samples at ``index``."""
        return data.num_targets(index)

    def network(
        self, model: str, future_points: int, options: Mapping[str, Any]
    ) -> torch.nn.Module:
        """The GNN-RNN over every target node (``residual``: displacements from ``t``)."""
        return MtpGNNRNN(
            model,  # type: ignore[arg-type]
            future_points=future_points,
            residual=bool(options.get("residual", True)),
        )

    def draw_scenes(
        self, data: MtpTensors, evaluation: Evaluation, num_scenes: int, path: Path
    ) -> Path:
        """The paper's Fig. 4: the trained runs' predictions (the baseline's without runs)."""
        results = [r for r in evaluation.results if r.run is not None] or evaluation.results
        rows = pick_mtp_scenes(data, data.split_index(evaluation.split), num_scenes)
        predictions = {r.label: (r.model, dense_predictions(r.predictions, data)) for r in results}
        return plot_mtp_scenes(data, rows, predictions, path)
