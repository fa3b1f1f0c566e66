r"""The training split's statistics a recipe standardises with, and the network wrapped in
them (:class:`RecipeNetwork`): the half of :mod:`model.recipe` that is about units."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import torch
from torch import Tensor

from model.errors import ModelError
from model.task import Task, TaskData
from model.typing import EdgeIndex

#: The run folder's file of training-split statistics (only for recipes that standardise).
STATS_FILE = "standardisation.json"
#: Samples per pass when the statistics are gathered (no gradients, so large).
_STATS_BATCH = 4096


@dataclass(frozen=True)
class Standardisation:
    """Per-coordinate statistics of the training split (x lateral, y longitudinal, ft).

    ``input_mean``/``input_std`` are over every history point of every node the network
    reads; ``output_scale`` is the root mean square of what the network predicts (the
    future minus the baseline's extrapolation when the recipe offsets from it).
    """

    input_mean: tuple[float, float]
    input_std: tuple[float, float]
    output_scale: tuple[float, float]
    offset_baseline: bool
    history_step_s: float
    future_step_s: float
    split: str = "train"
    samples: int = 0

    def save(self, path: Path) -> None:
        """Write as JSON (the run folder's :data:`STATS_FILE`)."""
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(asdict(self), indent=2, sort_keys=True) + "\n", "utf-8")
        tmp.replace(path)

    @classmethod
    def load(cls, path: Path) -> Standardisation:
        """Read :meth:`save`'s file (a one-line ModelError when it is missing or broken)."""
        try:
            raw = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ModelError(f"{path}: missing (the run's recipe standardises)") from None
        except json.JSONDecodeError as exc:
            raise ModelError(f"{path}, line {exc.lineno}: not valid JSON ({exc.msg})") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise ModelError(f"{path}: cannot read ({exc})") from None
        if not isinstance(raw, dict):
            raise ModelError(f"{path}: expected a JSON object with the keys of {STATS_FILE}")
        missing = [k for k in _REQUIRED if k not in raw]
        if missing:
            raise ModelError(f"{path}: no {missing[0]!r} key (expected the keys of {STATS_FILE})")
        pairs = {k: _pair(path, k, raw[k], positive=k != "input_mean") for k in _PAIRS}
        steps = {k: _number(path, k, raw[k], positive=True) for k in _STEPS}
        if not isinstance(raw["offset_baseline"], bool):
            raise ModelError(f"{path}: offset_baseline must be true or false")
        samples = raw.get("samples", 0)
        if not isinstance(samples, int) or isinstance(samples, bool) or samples < 0:
            raise ModelError(f"{path}: samples must be a whole number >= 0, got {samples!r}")
        return cls(
            **pairs,
            **steps,
            offset_baseline=raw["offset_baseline"],
            split=str(raw.get("split", "train")),
            samples=samples,
        )


_PAIRS = ("input_mean", "input_std", "output_scale")
_STEPS = ("history_step_s", "future_step_s")
_REQUIRED = (*_PAIRS, *_STEPS, "offset_baseline")


def _number(path: Path, key: str, value: object, positive: bool) -> float:
    """A finite JSON number (above zero when ``positive``), or a one-line ModelError."""
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or (positive and value <= 0):
        what = "a finite number above 0" if positive else "a finite number"
        raise ModelError(f"{path}: {key} must be {what}, got {value!r}")
    return float(value)  # type: ignore[arg-type]


def _pair(path: Path, key: str, value: object, positive: bool) -> tuple[float, float]:
    """Two numbers (x, y) as :func:`_number` checks them."""
    if not isinstance(value, list) or len(value) != 2:
        raise ModelError(f"{path}: {key} must be a list of two numbers (x, y), got {value!r}")
    x, y = (_number(path, f"{key}[{i}]", v, positive) for i, v in enumerate(value))
    return (x, y)


def identity_statistics(data: TaskData, offset_baseline: bool) -> Standardisation:
    """Statistics that change nothing (a recipe that offsets without standardising)."""
    return Standardisation(
        (0.0, 0.0), (1.0, 1.0), (1.0, 1.0), offset_baseline, data.history_step_s, data.future_step_s
    )


@torch.no_grad()
def training_statistics(
    task: Task, data: TaskData, train_index: Tensor, offset_baseline: bool
) -> Standardisation:
    """Mean and spread of the inputs, RMS of the outputs, over the samples at ``train_index``.

    Sums run in float64 over batches of the task's own loader, so the figures do not
    depend on batching; only the rows of ``train_index`` are read.
    """
    baseline = task.baseline(data) if offset_baseline else None
    total = torch.zeros(2, dtype=torch.float64)
    total_sq = torch.zeros(2, dtype=torch.float64)
    points = 0
    out_sq = torch.zeros(2, dtype=torch.float64)
    out_points = 0
    for batch in task.batches(data, train_index, _STATS_BATCH):
        inputs = task.input_points(batch).reshape(-1, 2).double()
        total += inputs.sum(0)
        total_sq += inputs.square().sum(0)
        points += inputs.shape[0]
        target = batch.y.double()
        if baseline is not None:
            target = target - task.positions(task.forward(baseline, batch)).double()
        if batch.y_mask is not None:
            target = target[batch.y_mask]
        target = target.reshape(-1, 2)
        out_sq += target.square().sum(0)
        out_points += target.shape[0]
    if points < 2 or out_points < 1:
        raise ModelError("the training split is too small to standardise (fewer than 2 points)")
    mean = total / points
    std = ((total_sq / points - mean.square()).clamp_min(0) * points / (points - 1)).sqrt()
    scale = (out_sq / out_points).sqrt()
    # a coordinate that never varies (a degenerate build) keeps its unit scale
    std = torch.where(std > 0, std, torch.ones_like(std))
    scale = torch.where(scale > 0, scale, torch.ones_like(scale))
    return Standardisation(
        (float(mean[0]), float(mean[1])),
        (float(std[0]), float(std[1])),
        (float(scale[0]), float(scale[1])),
        offset_baseline,
        data.history_step_s,
        data.future_step_s,
        samples=int(train_index.numel()),
    )


class RecipeNetwork(torch.nn.Module):
    r"""A task's network in standardised units, optionally offset from the baseline.

    .. math::
        \hat{y} = b(x) + s \odot f\!\left(\frac{x - \mu}{\sigma}\right)

    with :math:`f` the task's network, :math:`\mu, \sigma, s` the
    :class:`Standardisation` (buffers that follow the device, read from the run folder's
    :data:`STATS_FILE`, not from the weights' file) and :math:`b` the
    baseline (constant velocity) or zero. Called as the task's network is,
    ``(x, edge_index, target_index)``; returns positions in ft.

    Args:
        net (torch.nn.Module): The task's network.
        stats (Standardisation): The training split's statistics.
        baseline (torch.nn.Module, optional): The baseline to offset from, or :obj:`None`.
    """

    def __init__(
        self, net: torch.nn.Module, stats: Standardisation, baseline: torch.nn.Module | None
    ) -> None:
        super().__init__()
        self.net = net
        self.baseline = baseline
        # not in the state dict: the run folder's STATS_FILE is the one record of them
        for name in ("input_mean", "input_std", "output_scale"):
            value = torch.tensor(getattr(stats, name), dtype=torch.float32)
            self.register_buffer(name, value, persistent=False)

    def forward(self, x: Tensor, edge_index: EdgeIndex, target_index: Tensor) -> Tensor:
        """Predict each target's future, ft."""
        out = self.net((x - self.input_mean) / self.input_std, edge_index, target_index)
        out = out * self.output_scale
        if self.baseline is not None:
            out = out + self.baseline(x, edge_index, target_index)
        return out

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}({self.net!r}, baseline={self.baseline!r})"
