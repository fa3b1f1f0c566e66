r"""Training recipes: the paper's (SPEC §6) and the measured default, for every task.

A recipe decides how a task's network is trained, not what it is: the layers stay the
paper's. ``paper`` is Adam at 1e-3 on raw feet with the task's loss (the released code).
``released`` is the CS-LSTM release's schedule: ``paper`` with 5 of its 8 epochs on the
task's pre-training loss (the mean squared error before the likelihood), batch 128.
``default`` is what trained best when measured (README, "Training recipes"):

- **standardised** inputs and outputs: history points enter as
  :math:`(p - \mu) / \sigma` per coordinate and the network's output is scaled by the
  RMS of what it has to predict, both from the *training split* only
  (:func:`training_statistics`), kept in the run folder (:data:`STATS_FILE`) and applied
  at evaluation (:class:`RecipeNetwork`);
- an **offset from the baseline**: the prediction is the task's baseline (constant
  velocity) plus the network's output, so an untrained network starts near CV;
- the loss is the mean squared error in those standardised units (x and y weighted by
  their own spread instead of the released code's 20 : 0.5);
- a **one-cycle** learning rate (``torch.optim.lr_scheduler.OneCycleLR``) peaking at
  3e-3 over the run's epochs.

Run folders written before recipes existed have no ``recipe`` key and load as ``paper``.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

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
class Recipe:
    """How a network is trained (recorded as ``recipe`` in ``config.json``).

    Attributes:
        name: ``default``, ``paper`` or ``released`` (the CS-LSTM release's schedule).
        lr: Adam's learning rate (the peak of the schedule).
        standardise: Inputs and outputs in units of the training split's statistics.
        offset_baseline: The network predicts the offset from the task's baseline.
        schedule: ``constant`` or ``onecycle``.
        loss: ``task`` (the task's own, the released code's weighted MSE in ft) or
            ``standardised`` (MSE in the units of the output scale).
        pretrain_share: The first ``int(epochs * pretrain_share)`` epochs train on the
            task's :meth:`~model.task.Task.pretrain_loss` (CS-LSTM: 5 of 8, MSE before NLL).
        epochs, batch_size: The recipe's own, used when the caller gives none.
    """

    name: str
    lr: float
    standardise: bool
    offset_baseline: bool
    schedule: str
    loss: str
    pretrain_share: float = 0.0
    epochs: int | None = None
    batch_size: int | None = None

    def pretrain_epochs(self, epochs: int) -> int:
        """How many of ``epochs`` train on the task's pre-training loss."""
        return int(epochs * self.pretrain_share)

    @property
    def wraps(self) -> bool:
        """Whether the task's network is wrapped in :class:`RecipeNetwork`."""
        return self.standardise or self.offset_baseline


RECIPES: dict[str, Recipe] = {
    "default": Recipe(
        "default",
        lr=3e-3,
        standardise=True,
        offset_baseline=True,
        schedule="onecycle",
        loss="standardised",
    ),
    "paper": Recipe(
        "paper", lr=1e-3, standardise=False, offset_baseline=False, schedule="constant", loss="task"
    ),
    # the CS-LSTM release's train.py: 5 epochs of MSE, then 3 of NLL, batch 128
    "released": Recipe(
        "released",
        lr=1e-3,
        standardise=False,
        offset_baseline=False,
        schedule="constant",
        loss="task",
        pretrain_share=5 / 8,
        epochs=8,
        batch_size=128,
    ),
}
DEFAULT_RECIPE = "default"
#: What a run folder without a ``recipe`` key was trained with.
LEGACY_RECIPE = "paper"


def get_recipe(name: str | Recipe) -> Recipe:
    """The recipe called ``name`` (a ModelError naming the known ones otherwise).

    A :class:`Recipe` itself is returned as it is (the benchmarks' variants of the default).
    """
    if isinstance(name, Recipe):
        return name
    if name not in RECIPES:
        raise ModelError(f"--recipe {name!r}: expected one of {', '.join(RECIPES)}")
    return RECIPES[name]


def recipe_config(recipe: Recipe) -> dict[str, Any]:
    """What ``config.json`` records of a recipe: its name, and its fields if it is unnamed."""
    if RECIPES.get(recipe.name) == recipe:
        return {"recipe": recipe.name}
    return {"recipe": recipe.name, "recipe_fields": asdict(recipe)}


def recipe_of_config(config: dict[str, Any]) -> Recipe:
    """The recipe a run's ``config.json`` records (``paper`` for runs from before recipes)."""
    fields = config.get("recipe_fields")
    if isinstance(fields, dict):
        return Recipe(**fields)
    return get_recipe(str(config.get("recipe", LEGACY_RECIPE)))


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
            return cls(
                input_mean=tuple(raw["input_mean"]),
                input_std=tuple(raw["input_std"]),
                output_scale=tuple(raw["output_scale"]),
                offset_baseline=bool(raw["offset_baseline"]),
                history_step_s=float(raw["history_step_s"]),
                future_step_s=float(raw["future_step_s"]),
                split=str(raw.get("split", "train")),
                samples=int(raw.get("samples", 0)),
            )
        except FileNotFoundError:
            raise ModelError(f"{path}: missing (the run's recipe standardises)") from None
        except json.JSONDecodeError as exc:
            raise ModelError(f"{path}, line {exc.lineno}: not valid JSON ({exc.msg})") from None
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"{path}: expected the keys of {STATS_FILE} ({exc})") from None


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


def wrap(
    recipe: Recipe, task: Task, net: torch.nn.Module, stats: Standardisation | None
) -> torch.nn.Module:
    """``net`` as the recipe trains and evaluates it (itself for ``paper``)."""
    if not recipe.wraps:
        return net
    if stats is None:
        raise ModelError(f"recipe {recipe.name!r} needs the training split's statistics")
    baseline = None
    if recipe.offset_baseline:
        steps = SimpleNamespace(
            history_step_s=stats.history_step_s,
            future_step_s=stats.future_step_s,
            future_points=int(getattr(net, "future_points", 10)),
        )
        baseline = task.baseline(steps)  # type: ignore[arg-type]
    return RecipeNetwork(net, stats, baseline)


def recipe_loss(
    recipe: Recipe,
    task: Task,
    net: torch.nn.Module,
    output: Tensor,
    batch: Any,
    pretraining: bool = False,
) -> Tensor:
    """The recipe's training loss of a batch: the task's, or the MSE in standardised units.

    A network that predicts a distribution trains on the task's likelihood outside the
    pre-training epochs even when standardised: a likelihood in ft and one in standardised
    units differ by a constant (the log of the scales), so their gradients are the same.
    """
    if recipe.loss == "task" or not isinstance(net, RecipeNetwork):
        return task.pretrain_loss(output, batch) if pretraining else task.loss(output, batch)
    if not pretraining and task.distribution(output) is not None:
        return task.loss(output, batch)
    d2 = ((task.positions(output) - batch.y) / net.output_scale).square().sum(-1)
    if batch.y_mask is not None:
        return d2[batch.y_mask].mean()
    return d2.mean()


def scheduler(
    recipe: Recipe, optimizer: torch.optim.Optimizer, total_steps: int
) -> torch.optim.lr_scheduler.LRScheduler | None:
    """The recipe's learning-rate schedule over ``total_steps`` optimiser steps, or None."""
    if recipe.schedule == "constant":
        return None
    if recipe.schedule == "onecycle":
        return torch.optim.lr_scheduler.OneCycleLR(
            optimizer, max_lr=recipe.lr, total_steps=max(total_steps, 1)
        )
    raise ModelError(f"recipe {recipe.name!r}: unknown schedule {recipe.schedule!r}")


def fast_forward(schedule: torch.optim.lr_scheduler.LRScheduler, steps: int) -> None:
    """Advance ``schedule`` by ``steps`` optimiser steps without taking them (resuming)."""
    with warnings.catch_warnings():
        # it warns that no optimizer.step() came first: here none is meant to
        warnings.simplefilter("ignore", UserWarning)
        for _ in range(steps):
            schedule.step()
