"""Training a task's network on a build's ``train`` split, validated on its ``val`` split.

A run folder holds ``config.json``, ``metrics.csv`` (one row per epoch), ``last.pt``
(weights, optimiser, RNG state, history: what resuming needs) and ``best.pt`` (weights of
the epoch with the lowest validation RMSE at the last horizon, as the released code keeps).
Calling :func:`train` again with the same folder resumes after the last finished epoch.
The loop is the same for every task; what differs is asked of the build's
:class:`model.task.Task` (:func:`model.registry.task_of_build`).
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch

from model.device import resolve_device
from model.errors import ModelError
from model.metrics import HORIZONS_S, horizon_steps
from model.recipe import (
    DEFAULT_RECIPE,
    STATS_FILE,
    Recipe,
    Standardisation,
    fast_forward,
    get_recipe,
    identity_statistics,
    recipe_config,
    recipe_loss,
    scheduler,
    training_statistics,
    wrap,
)
from model.registry import task_of_build
from model.results import predict
from model.runs import (
    METRIC_FIELDS,
    cpu_threads,
    data_for_config,
    deterministic,
    epoch_generator,
    format_duration,
    metrics_csv,
    progress_bar,
    resume_or_start,
    save_atomic,
    write_text_atomic,
)
from model.typing import StrPath

#: The options that must match for a run folder to be resumed (plus the task's options).
RESUME_KEYS = (
    "task",
    "recipe",
    "model",
    "data_manifest_sha256",
    "batch_size",
    "lr",
    "seed",
    "grad_clip",
)


@dataclass(frozen=True)
class TrainConfig:
    """Everything that decides a training run (written to ``config.json``, with the options)."""

    task: str
    model: str
    data: str
    data_absolute: str = ""
    data_manifest_sha256: str = ""
    epochs: int = 50
    batch_size: int = 32
    lr: float = 1e-3
    seed: int = 0
    grad_clip: float = 10.0
    device: str = "cpu"
    future_points: int = 10
    parameters: int = 0
    train_samples: int = 0
    val_samples: int = 0
    train_targets: int = 0
    val_targets: int = 0


@dataclass(frozen=True)
class TrainResult:
    """Where a run went and how it ended."""

    run: Path
    epochs_done: int
    resumed_from: int
    best_epoch: int
    best_val_rmse_m: float
    history: list[dict[str, float]]


def train(
    data_dir: StrPath,
    out: StrPath,
    model: str = "gr",
    epochs: int | None = None,
    batch_size: int | None = None,
    device: str = "cpu",
    seed: int = 0,
    lr: float | None = None,
    grad_clip: float = 10.0,
    threads: int = 1,
    console: Any = None,
    task: str | None = None,
    options: Mapping[str, Any] | None = None,
    recipe: str | Recipe | None = None,
) -> TrainResult:
    """Train ``model`` on ``data_dir`` into the run folder ``out``, resuming it if it exists.

    Args:
        data_dir: A build folder (``ngsim build`` output); its manifest names the task.
        out: The run folder; resumed from its ``last.pt`` when present.
        model: A model of the task (``gr``, ``g`` or ``r`` for STP and MTP, SPEC §6).
        epochs: Total epochs (default: the recipe's, else the paper's 50); raise it to
            continue a finished run.
        batch_size: Samples per optimiser step (default: the recipe's, else 32).
        device: ``cpu`` or ``cuda``.
        seed: Seeds the weights and the shuffling; same seed on the CPU, same numbers.
        lr: Adam's (peak) learning rate; by default the recipe's (``paper``: 0.001).
        grad_clip: Gradient-norm clipping of the released code (0 turns it off).
        threads: CPU threads for torch (0: torch's default). The layers are small, so more
            threads gain little, and on a busy machine they spin-wait: 1 was 10x faster
            than 2 on a shared 2-core box.
        console: A ``rich`` console for progress, or :obj:`None` for silence.
        task: A task name to insist on the build's task; by default the build's own.
        options: The task's own options (:attr:`model.task.Task.options`, e.g. MTP's
            ``residual``), recorded in ``config.json``.
        recipe: ``default`` (standardised, offset from constant velocity, one-cycle
            learning rate: what trained best, :mod:`model.recipe`) or ``paper`` (Adam at
            1e-3 on raw feet, SPEC §6); by default the task's choice for ``model``
            (:meth:`model.task.Task.recipe_for`), else ``default``.
    """
    data_dir = Path(data_dir)
    leaf = task_of_build(data_dir)
    if task is not None and task != leaf.name:
        raise ModelError(f"--task {task}: {data_dir} is a {leaf.name} build")
    if model not in leaf.models:
        raise ModelError(f"--model {model!r}: expected one of {', '.join(leaf.models)}")
    how = get_recipe(recipe if recipe is not None else leaf.recipe_for(model) or DEFAULT_RECIPE)
    epochs = epochs if epochs is not None else how.epochs or 50
    batch_size = batch_size if batch_size is not None else how.batch_size or 32
    if epochs < 1:
        raise ModelError(f"--epochs must be at least 1, got {epochs}")
    if batch_size < 1:
        raise ModelError(f"--batch-size must be at least 1, got {batch_size}")
    lr = how.lr if lr is None else lr
    if lr <= 0:
        raise ModelError(f"--lr must be positive, got {lr}")
    task_options = leaf.check_options(options or {})
    if how.offset_baseline:
        task_options = {**task_options, **leaf.offset_options}
    dev = resolve_device(device)
    run = Path(out)
    data = leaf.load(data_dir)
    train_index, val_index = data.split_index("train"), data.split_index("val")
    if train_index.numel() == 0 or val_index.numel() == 0:
        raise ModelError(
            f"{data_dir}: training needs 'train' and 'val' samples; the build has "
            f"{train_index.numel()} and {val_index.numel()}"
        )
    steps = horizon_steps(data.future_step_s, data.future_points)

    stats: Standardisation | None = None
    if how.wraps:
        # a resumed run keeps the statistics it started with; a new one takes the train split's
        stats_path = run / STATS_FILE
        if (run / "last.pt").is_file() and stats_path.is_file():
            stats = Standardisation.load(stats_path)
        elif how.standardise:
            stats = training_statistics(leaf, data, train_index, how.offset_baseline)
        else:
            stats = identity_statistics(data, how.offset_baseline)

    torch.manual_seed(seed)
    net = wrap(how, leaf, leaf.network(model, data.future_points, task_options), stats).to(dev)
    optimizer = torch.optim.Adam(net.parameters(), lr=lr)
    train_loader = leaf.batches(data, train_index, batch_size, shuffle=True)
    schedule = scheduler(how, optimizer, epochs * len(train_loader))
    config = {
        **asdict(
            TrainConfig(
                task=leaf.name,
                model=model,
                **data_for_config(data_dir, run),
                # the build's identity: a rebuilt folder must not be resumed into the same run
                data_manifest_sha256=hashlib.sha256(
                    (data_dir / "manifest.json").read_bytes()
                ).hexdigest(),
                epochs=epochs,
                batch_size=batch_size,
                lr=lr,
                seed=seed,
                grad_clip=grad_clip,
                device=str(dev),
                future_points=data.future_points,
                parameters=sum(p.numel() for p in net.parameters()),
                train_samples=int(train_index.numel()),
                val_samples=int(val_index.numel()),
                train_targets=leaf.num_targets(data, train_index),
                val_targets=leaf.num_targets(data, val_index),
            )
        ),
        **task_options,
        **recipe_config(how),
    }

    last_path, best_path = run / "last.pt", run / "best.pt"
    resume_keys = (*RESUME_KEYS, *task_options)
    resumed = resume_or_start(run, config, resume_keys, data_dir, net, optimizer, dev)
    history, best_rmse = resumed.history, resumed.best_val_rmse_m
    best_epoch, start = resumed.best_epoch, resumed.epoch
    if schedule is not None and start:
        # the schedule is a function of the step: an interrupted run resumes on it exactly;
        # one resumed with more --epochs goes on along the schedule stretched to them
        fast_forward(schedule, start * len(train_loader))
    run.mkdir(parents=True, exist_ok=True)
    write_text_atomic(json.dumps(config, indent=2, sort_keys=True) + "\n", run / "config.json")
    if stats is not None:
        stats.save(run / STATS_FILE)

    def say(text: str) -> None:
        if console is not None:
            console.print(text, highlight=False, soft_wrap=True)

    if start:
        say(f"resuming {run} after epoch {start} of {epochs}")
    if start >= epochs:
        say(f"{run}: already trained for {start} epochs; raise --epochs to go on")
    targets = ""
    if config["train_targets"] != config["train_samples"]:
        targets = f" ({config['train_targets']:,} targets)"
    say(
        f"training {'' if leaf.name == 'stp' else leaf.name.upper() + ' '}"
        f"{leaf.labels.get(model, model.upper())} "
        f"({config['parameters']:,} parameters) on {config['train_samples']:,} samples"
        f"{targets}, validating on {config['val_samples']:,}; batch {batch_size}, {dev}, "
        f"recipe {how.name} (lr {lr:g}{', one-cycle' if schedule else ''})"
    )

    val_loader = leaf.batches(data, val_index, max(batch_size, leaf.eval_batch_size))
    last_key = f"val_rmse_{HORIZONS_S[-1]}s"
    run_started = time.perf_counter()
    with deterministic(dev), cpu_threads(threads):
        try:
            for epoch in range(start + 1, epochs + 1):
                train_loader.generator = epoch_generator(seed, epoch)
                pretraining = epoch <= how.pretrain_epochs(epochs)
                net.train()
                # the loss is a mean over the task's weight units (targets), so is the epoch's
                loss_sum, weight, seen, targets_seen, data_s = 0.0, 0, 0, 0, 0.0
                t0 = time.perf_counter()
                progress = progress_bar(console, f"epoch {epoch}/{epochs}", len(train_loader))
                with progress:
                    bar = progress.add_task(
                        "", total=len(train_loader), loss=float("nan"), rate=0.0
                    )
                    batches = iter(train_loader)
                    for _ in range(len(train_loader)):
                        t_data = time.perf_counter()
                        batch = next(batches).to(dev, non_blocking=True)
                        data_s += time.perf_counter() - t_data
                        optimizer.zero_grad(set_to_none=True)
                        output = leaf.forward(net, batch)
                        loss = recipe_loss(how, leaf, net, output, batch, pretraining)
                        loss.backward()
                        if grad_clip > 0:
                            torch.nn.utils.clip_grad_norm_(net.parameters(), grad_clip)
                        optimizer.step()
                        if schedule is not None:
                            schedule.step()
                        # float() syncs a GPU each step; the running loss is what progress shows
                        w = leaf.weight(batch)
                        loss_sum += float(loss.detach()) * w
                        weight += w
                        seen += batch.num_graphs
                        targets_seen += batch.num_targets
                        rate = seen / (time.perf_counter() - t0)
                        progress.update(bar, advance=1, loss=loss_sum / weight, rate=rate)
                # a loader that reads chunks holds its last one until the iterator goes
                del batches
                train_s = time.perf_counter() - t0
                val = predict(leaf, net, val_loader, dev)
                rmse = val.rmse_m()[steps]
                epoch_s = time.perf_counter() - t0
                row: dict[str, float] = {
                    "epoch": epoch,
                    "train_loss": loss_sum / weight,
                    "val_loss": val.loss,
                    **{f"val_rmse_{h}s": float(v) for h, v in zip(HORIZONS_S, rmse, strict=True)},
                    "samples_per_s": seen / train_s,
                    "targets_per_s": targets_seen / train_s,
                    "data_share": data_s / train_s,
                    "epoch_s": epoch_s,
                }
                history.append(row)
                improved = row[last_key] < best_rmse
                if improved:
                    best_rmse, best_epoch = row[last_key], epoch
                    save_atomic(
                        {"model": net.state_dict(), "epoch": epoch, "config": config}, best_path
                    )
                # last.pt first: metrics.csv is rewritten from its history, so they never disagree
                save_atomic(
                    {
                        "model": net.state_dict(),
                        "optimizer": optimizer.state_dict(),
                        "rng": torch.get_rng_state(),
                        "epoch": epoch,
                        "history": history,
                        "best_epoch": best_epoch,
                        "best_val_rmse_m": best_rmse,
                        "config": config,
                    },
                    last_path,
                )
                write_text_atomic(metrics_csv(history, METRIC_FIELDS), run / "metrics.csv")
                elapsed = time.perf_counter() - run_started
                left = elapsed / (epoch - start) * (epochs - epoch)
                per_target = ""
                if targets_seen != seen:
                    per_target = f" ({row['targets_per_s']:,.0f} targets/s)"
                say(
                    f"epoch {epoch}/{epochs}  loss {row['train_loss']:.4g}  "
                    f"RMSE@{HORIZONS_S[-1]}s {row[last_key]:.3f} m"
                    f"{' (best)' if improved else ''}  {row['samples_per_s']:,.0f} samples/s"
                    f"{per_target}  data {100 * row['data_share']:.1f}%  "
                    f"{format_duration(epoch_s)}"
                    f"{f', ~{format_duration(left)} left' if epoch < epochs else ''}"
                )
        except KeyboardInterrupt:
            done = len(history)
            raise ModelError(
                f"interrupted during epoch {done + 1}; the same command resumes {run} "
                f"after epoch {done}"
            ) from None
    say(f"best epoch {best_epoch}: val RMSE@{HORIZONS_S[-1]}s {best_rmse:.3f} m; run in {run}")
    return TrainResult(run, len(history), start, best_epoch, best_rmse, history)
