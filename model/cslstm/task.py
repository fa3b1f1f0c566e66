"""The CS-LSTM protocol as a :class:`model.task.Task`: star graphs from the 13 x 3 grid,
25 future points at 5 Hz, the loss and the metric over the steps present (``op_mask``)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor

from model.batching import RowLoader
from model.cslstm.data import SPLITS, CslstmSplit
from model.cslstm.graph import MaskedStarBatch, star_batch
from model.cslstm.scenes import plot_cslstm_scenes
from model.metrics import masked_weighted_mse
from model.networks import CHANNELS, GNNRNN
from model.results import Evaluation
from model.shards import read_manifest, step_seconds
from model.task import Task


@dataclass
class CslstmData:
    """The three splits of a CS-LSTM build; row numbers run train, then val, then test."""

    splits: dict[str, CslstmSplit]
    history_step_s: float
    future_step_s: float
    future_points: int
    split_names: tuple[str, ...] = SPLITS

    @property
    def num_samples(self) -> int:
        """Kept rows over the three splits."""
        return sum(len(s) for s in self.splits.values())

    def offset(self, name: str) -> int:
        """Row number of the first row of split `name`."""
        return sum(len(self.splits[n]) for n in SPLITS[: SPLITS.index(name)])

    def split_index(self, name: str) -> Tensor:
        """Row numbers of split `name`."""
        start = self.offset(name)
        return torch.arange(start, start + len(self.splits[name]), dtype=torch.long)

    def locate(self, rows: np.ndarray) -> tuple[str, np.ndarray]:
        """(split, row within the split) of build rows that all lie in one split."""
        for name in SPLITS:
            start = self.offset(name)
            if rows.size and start <= rows.min() and rows.max() < start + len(self.splits[name]):
                return name, rows - start
        raise ValueError("a batch mixes splits")


class CslstmLoader(RowLoader):
    """Batches of star graphs over build rows of one split, gathered by the native loader."""

    def __init__(
        self,
        data: CslstmData,
        index: Tensor,
        batch_size: int,
        shuffle: bool = False,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__(index, batch_size, shuffle, generator)
        self.data = data

    def collate(self, rows: Tensor) -> MaskedStarBatch:
        """The star graphs of build rows ``rows`` (all of one split)."""
        split, local = self.data.locate(rows.numpy())
        return star_batch(self.data.splits[split].batch(local), rows)


class CslstmTask(Task):
    """The CS-LSTM benchmark protocol: one target per kept row, its grid neighbours."""

    name = "cslstm"
    models = CHANNELS
    plot_prefix = "cslstm-"
    eval_batch_size = 1024

    def load(self, data_dir: Path) -> CslstmData:
        """The three splits of a `--preset cslstm` build, in memory."""
        manifest = read_manifest(data_dir)
        history_s, future_s = step_seconds(manifest)
        splits = {name: CslstmSplit(data_dir, name) for name in SPLITS}
        future = int(manifest["params"]["future_points"])
        return CslstmData(splits, history_s, future_s, future)

    def batches(
        self,
        data: CslstmData,
        index: Tensor,
        batch_size: int,
        shuffle: bool = False,
        generator: torch.Generator | None = None,
    ) -> CslstmLoader:
        """Star-graph batches over rows `index` (of one split)."""
        return CslstmLoader(data, index, batch_size, shuffle=shuffle, generator=generator)

    def network(
        self, model: str, future_points: int, options: Mapping[str, Any]
    ) -> torch.nn.Module:
        """The GNN-RNN with channels `model` (`gr`, `g` or `r`), 25 points at 5 Hz."""
        return GNNRNN(model, future_points=future_points)  # type: ignore[arg-type]

    def loss(self, output: Tensor, batch: MaskedStarBatch) -> Tensor:
        """The released code's weighted MSE over the future steps present (op_mask)."""
        return masked_weighted_mse(output, batch.y, batch.y_mask)

    def draw_scenes(
        self, data: CslstmData, evaluation: Evaluation, num_scenes: int, path: Path
    ) -> Path:
        """A few rows of the split: the target's history, its future and each prediction."""
        index = data.split_index(evaluation.split)
        picks = index[torch.linspace(0, index.numel() - 1, num_scenes).long()]
        predictions = {}
        for r in evaluation.results:
            where = {int(row): k for k, row in enumerate(r.predictions.rows)}
            predictions[r.label] = [r.predictions.pred[where[int(row)]] for row in picks]
        split, local = data.locate(picks.numpy())
        return plot_cslstm_scenes(data.splits[split].batch(local), predictions, path)
