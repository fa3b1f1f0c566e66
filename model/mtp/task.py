"""MTP as a :class:`model.task.Task`: every target of a sample at once, the paper's Table II."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from model.mtp.data import MtpBuild, MtpChunkLoader, MtpTensors
from model.mtp.network import MtpGNNRNN
from model.mtp.scenes import pick_mtp_scenes, plot_mtp_scenes
from model.networks import CHANNELS
from model.results import Evaluation, Predictions
from model.task import Task

#: Scenes are picked among at most this many samples of the split (read into memory).
SCENE_CANDIDATES = 20_000


def dense_predictions(predictions: Predictions, data: MtpTensors, rows: Tensor) -> Tensor:
    """Predictions of the samples ``rows`` laid out as ``data.fut`` (``data`` holds ``rows``).

    Shape :math:`(B, 8, T_f, 2)`, zeros where a sample has no target or no prediction.
    """
    out = torch.zeros_like(data.fut)
    if rows.numel() == 0 or predictions.num_targets == 0:
        return out
    size = int(max(int(rows.max()), int(predictions.rows.max()))) + 1
    position = torch.full((size,), -1, dtype=torch.long)
    position[rows] = torch.arange(rows.numel())
    where = position[predictions.rows]
    keep = where >= 0
    out[where[keep], predictions.slot[keep] - 1] = predictions.pred[keep].to(out.dtype)
    return out


class MtpTask(Task):
    """The paper's multi-trajectory prediction: one ego, up to eight targets per sample."""

    name = "mtp"
    models = CHANNELS
    options = {"residual": True}
    plot_prefix = "mtp-"
    eval_batch_size = 256

    def load(self, data_dir: Path) -> MtpBuild:
        """An MTP build, read lazily (its arrays stay on disk until a batch needs them)."""
        return MtpBuild(data_dir)

    def batches(
        self,
        data: MtpBuild,
        index: Tensor,
        batch_size: int,
        shuffle: bool = False,
        generator: torch.Generator | None = None,
    ) -> MtpChunkLoader:
        """Batches of MTP graphs over the samples at ``index``, read chunk by chunk."""
        return MtpChunkLoader(data, index, batch_size, shuffle=shuffle, generator=generator)

    def num_targets(self, data: MtpBuild, index: Tensor) -> int:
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
        self, data: MtpBuild, evaluation: Evaluation, num_scenes: int, path: Path
    ) -> Path:
        """The paper's Fig. 4: the trained runs' predictions (the baseline's without runs).

        Scenes are picked among up to :data:`SCENE_CANDIDATES` samples of the split, spread
        evenly over it, which are all that is read into memory.
        """
        results = [r for r in evaluation.results if r.run is not None] or evaluation.results
        rows = data.split_index(evaluation.split)
        if rows.numel() > SCENE_CANDIDATES:
            rows = rows[torch.linspace(0, rows.numel() - 1, SCENE_CANDIDATES).long()]
        subset = data.read(rows)
        predictions = {
            r.label: (r.model, dense_predictions(r.predictions, subset, rows)) for r in results
        }
        picked = pick_mtp_scenes(subset, torch.arange(rows.numel()), num_scenes)
        return plot_mtp_scenes(subset, picked, predictions, path)
