"""The CS-LSTM protocol as a :class:`model.task.Task`: star graphs from the 13 x 3 grid for
GR, G and R, the protocol's own tensors for CS-LSTM(M), CS-LSTM and V-LSTM, 25 future
points at 5 Hz, the losses and the metrics over the steps present (``op_mask``)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor

from model.batching import RowLoader
from model.cslstm.batch import ProtocolBatch
from model.cslstm.data import SPLITS, CslstmSplit
from model.cslstm.networks import CSLSTM_MODELS, CslstmOutput, HighwayNet
from model.cslstm.scenes import plot_cslstm_scenes
from model.metrics import Mixture, masked_step_mean, masked_weighted_mse, nll_released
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

    def collate(self, rows: Tensor) -> ProtocolBatch:
        """The protocol's tensors (and, on demand, star graphs) of build rows ``rows``."""
        split, local = self.data.locate(rows.numpy())
        return ProtocolBatch(self.data.splits[split].batch(local), rows)


class CslstmTask(Task):
    """The CS-LSTM benchmark protocol: one target per kept row, its grid neighbours."""

    name = "cslstm"
    models = (*CHANNELS, *CSLSTM_MODELS)
    labels = {"cslstm-m": "CS-LSTM(M)", "cslstm": "CS-LSTM", "vlstm": "V-LSTM"}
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
        """The GNN-RNN with channels `model` (`gr`, `g` or `r`), or a CS-LSTM variant."""
        if model in CSLSTM_MODELS:
            return HighwayNet(model, future_points=future_points)
        return GNNRNN(model, future_points=future_points)  # type: ignore[arg-type]

    def recipe_for(self, model: str) -> str | None:
        """CS-LSTM and V-LSTM train with the release's schedule unless told otherwise."""
        return "released" if model in CSLSTM_MODELS else None

    def forward(self, net: torch.nn.Module, batch: ProtocolBatch) -> Any:
        """CS-LSTM variants read the protocol's tensors; the other networks the star graph."""
        inner = getattr(net, "net", None)
        if isinstance(net, HighwayNet):
            return net(batch.hist, batch.nbrs, batch.cells, batch.lat_enc, batch.lon_enc)
        if isinstance(inner, HighwayNet):
            return _recipe_forward(net, inner, batch)
        return net(batch.x, batch.edge_index, batch.target_index)

    def loss(self, output: Any, batch: ProtocolBatch) -> Tensor:
        """The release's losses over the future steps present (op_mask).

        A point prediction: the GNN-RNN release's weighted MSE. A distribution: the NLL
        (``L`` of ``docs/cslstm-model.md`` §4, mixed over the modes in evaluation), plus
        the two manoeuvre cross-entropies in training.
        """
        if not isinstance(output, CslstmOutput):
            return masked_weighted_mse(output, batch.y, batch.y_mask)
        mix = self.distribution(output)
        loss = masked_step_mean(nll_released(mix, batch.y), batch.y_mask)
        if output.lat_pred is not None and output.num_modes == 1:
            bce = torch.nn.functional.binary_cross_entropy
            loss = loss + bce(output.lat_pred, batch.lat_enc) + bce(output.lon_pred, batch.lon_enc)
        return loss

    def pretrain_loss(self, output: Any, batch: ProtocolBatch) -> Tensor:
        """The release's pre-training loss: the MSE of the true manoeuvre's mean (ft²)."""
        if not isinstance(output, CslstmOutput):
            return self.loss(output, batch)
        mean = output.mean[:, 0]
        if output.num_modes > 1:
            mean = output.mean[torch.arange(mean.shape[0]), batch.true_mode()]
        return masked_step_mean((mean - batch.y).square().sum(-1), batch.y_mask)

    def positions(self, output: Any) -> Tensor:
        """Point predictions: the scored mode's mean for a distribution."""
        return output.positions() if isinstance(output, CslstmOutput) else output

    def distribution(self, output: Any) -> Mixture | None:
        """A CS-LSTM output as a mixture; None for point predictions."""
        if not isinstance(output, CslstmOutput):
            return None
        return Mixture(
            output.mean,
            output.inv_sigma,
            output.rho,
            output.log_mode_weights(),
            output.scored_mode(),
        )

    def sample_keys(self, data: CslstmData, rows: Tensor) -> dict[str, Any]:
        """``ds_id``, ``vehicle_id`` and ``frame`` of the rows (all of one split)."""
        split, local = data.locate(rows.numpy())
        part = data.splits[split]
        return {
            "ds_id": part.ds_id[local],
            "vehicle_id": part.vehicle_id[local],
            "frame": part.frame[local],
        }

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


def _recipe_forward(net: Any, inner: HighwayNet, batch: ProtocolBatch) -> CslstmOutput:
    """A CS-LSTM variant inside :class:`model.recipe.RecipeNetwork`, done by hand.

    The wrapper calls its network on one tensor of points; CS-LSTM reads the protocol's
    tensors, so the standardisation and the baseline's offset are applied here: inputs as
    ``(p - mu) / sigma``, means scaled and offset, inverse sigmas divided by the scale.
    """
    mu, sd, scale = net.input_mean, net.input_std, net.output_scale
    hist, nbrs = (batch.hist - mu) / sd, (batch.nbrs - mu) / sd
    out = inner(hist, nbrs, batch.cells, batch.lat_enc, batch.lon_enc)
    mean = out.mean * scale
    if net.baseline is not None:
        mean = mean + net.baseline(batch.x, batch.edge_index, batch.target_index)[:, None]
    return replace(out, mean=mean, inv_sigma=out.inv_sigma / scale)
