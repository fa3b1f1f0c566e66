r"""Training recipes: the paper's (docs/selection.md §6) and the measured default, for every task.

A recipe decides how a task's network is trained, not what it is: the layers stay the
paper's. ``paper`` is Adam at 1e-3 on raw feet with the task's loss (the released code).
``released`` is the CS-LSTM release's schedule: ``paper`` with 5 of its 8 epochs on the
task's pre-training loss (the mean squared error before the likelihood), batch 128.
``default`` is what trained best when measured (docs/models.md, "Training recipes"):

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

import warnings
from dataclasses import asdict, dataclass
from types import SimpleNamespace
from typing import Any

import torch
from torch import Tensor

from model.errors import ModelError
from model.metrics import scaled_mse
from model.standardisation import (
    STATS_FILE,
    RecipeNetwork,
    Standardisation,
    identity_statistics,
    training_statistics,
)
from model.task import Task

__all__ = [
    "DEFAULT_RECIPE",
    "LEGACY_RECIPE",
    "RECIPES",
    "STATS_FILE",
    "Recipe",
    "RecipeNetwork",
    "Standardisation",
    "fast_forward",
    "get_recipe",
    "identity_statistics",
    "recipe_config",
    "recipe_loss",
    "recipe_of_config",
    "scheduler",
    "training_statistics",
    "wrap",
]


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
    return scaled_mse(task.positions(output), batch.y, net.output_scale, batch.y_mask)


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
