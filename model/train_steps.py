"""The steps of :func:`model.train.train` over one :class:`Session`: what it is made of (the
statistics, the network, the loaders), an epoch's training pass, its validation, the
checkpoint and the lines it prints.

Every file the run folder gets is written by :func:`write_config` or :func:`checkpoint`, and
each asks :func:`writes` first: the one place a run on several processes lets one of them
write.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from model import distributed
from model.metrics import HORIZONS_S
from model.predict import predict
from model.recipe import (
    STATS_FILE,
    Recipe,
    Standardisation,
    identity_statistics,
    recipe_loss,
    training_statistics,
    wrap,
)
from model.runs import (
    METRIC_FIELDS,
    RunState,
    epoch_generator,
    format_duration,
    metrics_csv,
    progress_bar,
    save_atomic,
    write_text_atomic,
)
from model.task import BatchLoader, Task, TaskData

#: The validation metric that picks the best epoch (the released code's: RMSE at 5 s).
LAST_KEY = f"val_rmse_{HORIZONS_S[-1]}s"


@dataclass
class Session:
    """One training run as its steps share it: what was prepared, and ``state`` they update."""

    leaf: Task
    recipe: Recipe
    run: Path
    device: torch.device
    net: torch.nn.Module
    #: ``net`` as the training forward sees it (DistributedDataParallel on several processes).
    train_net: torch.nn.Module
    ranks: distributed.Ranks
    optimizer: torch.optim.Optimizer
    schedule: torch.optim.lr_scheduler.LRScheduler | None
    train_loader: BatchLoader
    val_loader: BatchLoader
    #: Index of each horizon of :data:`model.metrics.HORIZONS_S` into the future steps.
    steps: list[int]
    config: dict[str, Any]
    stats: Standardisation | None
    state: RunState
    #: The epochs already done when this call started (0 for a new run).
    start: int
    epochs: int
    seed: int
    grad_clip: float
    console: Any
    say: Callable[[str], None]


def training_stats(
    run: Path, how: Recipe, leaf: Task, data: TaskData, train_index: torch.Tensor
) -> Standardisation | None:
    """The recipe's statistics: a resumed run's own, else the train split's (None: no wrap)."""
    if not how.wraps:
        return None
    stats_path = run / STATS_FILE
    if (run / "last.pt").is_file() and stats_path.is_file():
        return Standardisation.load(stats_path)
    if how.standardise:
        return training_statistics(leaf, data, train_index, how.offset_baseline)
    return identity_statistics(data, how.offset_baseline)


def make_network(
    how: Recipe,
    leaf: Task,
    model: str,
    data: TaskData,
    task_options: Mapping[str, Any],
    stats: Standardisation | None,
    dev: torch.device,
) -> torch.nn.Module:
    """The task's fresh network, wrapped by the recipe, on ``dev`` (the torch seed is set).

    The place a run on several processes wraps it (after the move, before the optimiser).
    """
    net = leaf.network(model, data.future_points, task_options)
    return wrap(how, leaf, net, stats).to(dev)


def make_loaders(
    leaf: Task,
    data: TaskData,
    train_index: torch.Tensor,
    val_index: torch.Tensor,
    batch: int,
    ranks: distributed.Ranks,
) -> tuple[BatchLoader, BatchLoader]:
    """The shuffled training loader (this rank's part of each global batch) and the
    validation loader (validation batches larger, every rank validating all of them)."""
    train_loader = distributed.batches(leaf, data, train_index, batch, ranks)
    val_loader = leaf.batches(data, val_index, max(batch, leaf.eval_batch_size))
    return train_loader, val_loader


def printer(console: Any) -> Callable[[str], None]:
    """A function printing one line on ``console`` (doing nothing without one)."""

    def say(text: str) -> None:
        if console is not None:
            console.print(text, highlight=False, soft_wrap=True)

    return say


def writes(s: Session) -> bool:
    """Whether this process writes the run folder (rank 0; always, on one process)."""
    return s.ranks.is_main


def write_config(s: Session) -> None:
    """The run folder with ``config.json`` and the recipe's statistics."""
    if not writes(s):
        return
    s.run.mkdir(parents=True, exist_ok=True)
    write_text_atomic(json.dumps(s.config, indent=2, sort_keys=True) + "\n", s.run / "config.json")
    if s.stats is not None:
        s.stats.save(s.run / STATS_FILE)


def announce(s: Session) -> None:
    """The lines printed before the first epoch: resuming, and what trains on what."""
    config, epochs = s.config, s.epochs
    if s.start:
        s.say(f"resuming {s.run} after epoch {s.start} of {epochs}")
    if s.start >= epochs:
        s.say(f"{s.run}: already trained for {s.start} epochs; raise --epochs to go on")
    targets = ""
    if config["train_targets"] != config["train_samples"]:
        targets = f" ({config['train_targets']:,} targets)"
    label = s.leaf.labels.get(config["model"], config["model"].upper())
    s.say(
        f"training {label} ({config['parameters']:,} parameters) on "
        f"{config['train_samples']:,} {s.leaf.name} samples"
        f"{targets}, validating on {config['val_samples']:,}; batch {config['batch_size']}, "
        f"{s.device}, recipe {s.recipe.name} "
        f"(lr {config['lr']:g}{', one-cycle' if s.schedule else ''})"
    )


def run_epoch(s: Session, epoch: int) -> dict[str, float]:
    """One training pass over the train split, then validation: the epoch's metrics row."""
    t0 = time.perf_counter()
    train_loss, seen, targets_seen, data_s = _train_pass(s, epoch)
    train_s = time.perf_counter() - t0
    return {
        "epoch": epoch,
        "train_loss": train_loss,
        **validate(s),
        "samples_per_s": seen / train_s,
        "targets_per_s": targets_seen / train_s,
        "data_share": data_s / train_s,
        "epoch_s": time.perf_counter() - t0,
    }


def _train_pass(s: Session, epoch: int) -> tuple[float, int, int, float]:
    """The optimiser steps of one epoch: (mean loss, samples, targets, seconds on data)."""
    leaf, net, loader = s.leaf, s.net, s.train_loader
    loader.generator = epoch_generator(s.seed, epoch)
    pretraining = epoch <= s.recipe.pretrain_epochs(s.epochs)
    net.train()
    # the loss is a mean over the task's weight units (targets), so is the epoch's
    loss_sum, weight, seen, targets_seen, data_s = 0.0, 0, 0, 0, 0.0
    t0 = time.perf_counter()
    progress = progress_bar(s.console, f"epoch {epoch}/{s.epochs}", len(loader))
    with progress:
        bar = progress.add_task("", total=len(loader), loss=float("nan"), rate=0.0)
        batches = iter(loader)
        for _ in range(len(loader)):
            t_data = time.perf_counter()
            batch = next(batches).to(s.device, non_blocking=True)
            data_s += time.perf_counter() - t_data
            s.optimizer.zero_grad(set_to_none=True)
            output = leaf.forward(s.train_net, batch)
            loss = recipe_loss(s.recipe, leaf, net, output, batch, pretraining)
            # the gradient and figures of the whole global batch, whatever the ranks
            step = distributed.backward(loss, batch, leaf, loader, s.ranks)
            if s.grad_clip > 0:
                torch.nn.utils.clip_grad_norm_(net.parameters(), s.grad_clip)
            s.optimizer.step()
            if s.schedule is not None:
                s.schedule.step()
            # float() syncs a GPU each step; the running loss is what progress shows
            loss_sum += float(step.loss) * step.weight
            weight += step.weight
            seen += step.samples
            targets_seen += step.targets
            rate = seen / (time.perf_counter() - t0)
            progress.update(bar, advance=1, loss=loss_sum / weight, rate=rate)
    # a loader that reads chunks holds its last one until the iterator goes
    del batches
    return loss_sum / weight, seen, targets_seen, data_s


def validate(s: Session) -> dict[str, float]:
    """The validation loss (``val_loss``) and RMSE at each horizon (``val_rmse_Hs``, m)."""
    val = predict(s.leaf, s.net, s.val_loader, s.device)
    rmse = val.rmse_m()[s.steps]
    return {
        "val_loss": val.loss,
        **{f"val_rmse_{h}s": float(v) for h, v in zip(HORIZONS_S, rmse, strict=True)},
    }


def checkpoint(s: Session, epoch: int, row: dict[str, float], run_started: float) -> None:
    """Record the epoch: ``best.pt`` if it is the best, ``last.pt``, ``metrics.csv``, a line."""
    state = s.state
    state.history.append(row)
    improved = row[LAST_KEY] < state.best_val_rmse_m
    if improved:
        state.best_val_rmse_m, state.best_epoch = row[LAST_KEY], epoch
    state.epoch = epoch
    if writes(s):
        if improved:
            save_atomic(
                {"model": s.net.state_dict(), "epoch": epoch, "config": s.config},
                s.run / "best.pt",
            )
        # last.pt first: metrics.csv is rewritten from its history, so they never disagree
        save_atomic(
            {
                "model": s.net.state_dict(),
                "optimizer": s.optimizer.state_dict(),
                "rng": torch.get_rng_state(),
                "epoch": epoch,
                "history": state.history,
                "best_epoch": state.best_epoch,
                "best_val_rmse_m": state.best_val_rmse_m,
                "config": s.config,
            },
            s.run / "last.pt",
        )
        write_text_atomic(metrics_csv(state.history, METRIC_FIELDS), s.run / "metrics.csv")
    elapsed = time.perf_counter() - run_started
    left = elapsed / (epoch - s.start) * (s.epochs - epoch)
    per_target = ""
    if row["targets_per_s"] != row["samples_per_s"]:
        per_target = f" ({row['targets_per_s']:,.0f} targets/s)"
    s.say(
        f"epoch {epoch}/{s.epochs}  loss {row['train_loss']:.4g}  "
        f"RMSE@{HORIZONS_S[-1]}s {row[LAST_KEY]:.3f} m"
        f"{' (best)' if improved else ''}  {row['samples_per_s']:,.0f} samples/s"
        f"{per_target}  data {100 * row['data_share']:.1f}%  "
        f"{format_duration(row['epoch_s'])}"
        f"{f', ~{format_duration(left)} left' if epoch < s.epochs else ''}"
    )
