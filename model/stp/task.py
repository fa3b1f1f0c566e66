"""STP as a :class:`model.task.Task`: star graphs, the GNN-RNN, the weighted MSE, Fig. 3."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from model.networks import CHANNELS, GNNRNN
from model.results import Evaluation
from model.stp.data import ShardTensors, StarGraphLoader, StarGraphShards
from model.stp.scenes import pick_scenes, plot_scenes
from model.task import Task


class StpTask(Task):
    """The paper's single-trajectory prediction: one target per sample, its star graph."""

    name = "stp"
    models = CHANNELS

    def load(self, data_dir: Path) -> ShardTensors:
        """Every sample of an STP build as whole tensors."""
        return StarGraphShards(data_dir).data

    def batches(
        self,
        data: ShardTensors,
        index: Tensor,
        batch_size: int,
        shuffle: bool = False,
        generator: torch.Generator | None = None,
    ) -> StarGraphLoader:
        """Batches of star graphs over the samples at ``index``."""
        return StarGraphLoader(data, index, batch_size, shuffle=shuffle, generator=generator)

    def network(
        self, model: str, future_points: int, options: Mapping[str, Any]
    ) -> torch.nn.Module:
        """The GNN-RNN with channels ``model`` (``gr``, ``g`` or ``r``)."""
        return GNNRNN(model, future_points=future_points)  # type: ignore[arg-type]

    def draw_scenes(
        self, data: ShardTensors, evaluation: Evaluation, num_scenes: int, path: Path
    ) -> Path:
        """The paper's Fig. 3: every model's prediction of a few samples of the split."""
        rows = pick_scenes(data, data.split_index(evaluation.split), num_scenes)
        predictions = {}
        for r in evaluation.results:
            full = torch.zeros_like(data.fut)
            full[r.predictions.rows] = r.predictions.pred
            predictions[r.label] = (r.model, full)
        return plot_scenes(data, rows, predictions, path)
