"""Training a task's network on a build's ``train`` split, validated on its ``val`` split.

A run folder holds ``config.json``, ``metrics.csv`` (one row per epoch), ``last.pt``
(weights, optimiser, RNG state, history: what resuming needs) and ``best.pt`` (weights of
the epoch with the lowest validation RMSE at the last horizon, as the released code keeps).
Calling :func:`train` again with the same folder resumes after the last finished epoch.
The loop is the same for every task; what differs is asked of the build's
:class:`model.task.Task` (:func:`model.registry.task_of_build`).

:func:`train` is named steps over one :class:`model.train_steps.Session`: :func:`_check`
the options, :func:`_prepare` the run (data, loaders, network, optimiser, resumed state,
``config.json``), then per epoch :func:`model.train_steps.run_epoch` (a training pass and
:func:`model.train_steps.validate`) and :func:`model.train_steps.checkpoint`. The places a
run on several processes hooks into are all in :mod:`model.train_steps`: ``make_loaders``
(where the loaders are made), ``make_network`` (where the network is wrapped) and
``writes`` (the one test every file write of the run folder passes). (A little over 300
lines: the options, the recorded config and the order of the steps, each documented here.)
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import torch

from model import distributed
from model.build_digest import build_digest
from model.device import resolve_device
from model.errors import Interrupted, ModelError, is_no_space, no_space_message
from model.metrics import HORIZONS_S, horizon_steps
from model.recipe import (
    DEFAULT_RECIPE,
    Recipe,
    fast_forward,
    get_recipe,
    recipe_config,
    scheduler,
)
from model.registry import task_of_build
from model.runs import cpu_threads, data_for_config, deterministic, resume_or_start
from model.task import Task
from model.train_steps import (
    Session,
    announce,
    checkpoint,
    make_loaders,
    make_network,
    printer,
    run_epoch,
    training_stats,
    write_config,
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
class TrainOptions:
    """What :func:`train` is asked for (its arguments, :func:`train` documents each)."""

    data_dir: Path
    out: Path
    model: str = "gr"
    epochs: int | None = None  # None: the recipe's, else the paper's 50
    batch_size: int | None = None  # None: the recipe's, else 32
    device: str = "cpu"
    seed: int = 0
    lr: float | None = None
    grad_clip: float = 10.0
    threads: int = 1
    task: str | None = None
    options: Mapping[str, Any] = field(default_factory=dict)
    recipe: str | Recipe | None = None  # None: the task's choice for the model, else default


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
        model: A model of the task (``gr``, ``g`` or ``r`` for STP and MTP, docs/selection.md §6).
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
            learning rate: what trained best, :mod:`model.recipe`), ``paper`` (Adam at
            1e-3 on raw feet, docs/selection.md §6) or ``released`` (the CS-LSTM release's
            schedule); by default the task's choice for ``model``
            (:meth:`model.task.Task.recipe_for`), else ``default``.
    """
    opts = TrainOptions(
        Path(data_dir), Path(out), model=model, epochs=epochs, batch_size=batch_size,
        device=device, seed=seed, lr=lr, grad_clip=grad_clip, threads=threads, task=task,
        options=dict(options or {}), recipe=recipe,
    )  # fmt: skip
    return run_training(opts, console)


def run_training(opts: TrainOptions, console: Any = None) -> TrainResult:
    """Train as :func:`train` does, from its options; progress on ``console`` (or none)."""
    opts = _with_recipe_defaults(opts)
    s = _prepare(opts, console)
    announce(s)
    run_started = time.perf_counter()
    with deterministic(s.device), cpu_threads(opts.threads):
        try:
            for epoch in range(s.start + 1, opts.epochs + 1):
                row = run_epoch(s, epoch)
                checkpoint(s, epoch, row, run_started)
        except Exception as exc:
            if not is_no_space(exc):
                raise
            for tmp in s.run.glob("*.tmp"):  # a checkpoint or table cut short
                tmp.unlink(missing_ok=True)
            done = len(s.state.history)
            then = f"free some and the same command resumes after epoch {done}"
            raise ModelError(no_space_message(s.run, then)) from None
        except KeyboardInterrupt:
            done = len(s.state.history)
            raise Interrupted(
                f"interrupted during epoch {done + 1}; the same command resumes {s.run} "
                f"after epoch {done}"
            ) from None
    state = s.state
    s.say(
        f"best epoch {state.best_epoch}: val RMSE@{HORIZONS_S[-1]}s "
        f"{state.best_val_rmse_m:.3f} m; run in {s.run}"
    )
    return TrainResult(
        s.run, len(state.history), s.start, state.best_epoch, state.best_val_rmse_m, state.history
    )


def _with_recipe_defaults(opts: TrainOptions) -> TrainOptions:
    """The options with the recipe, epochs and batch size a caller left out filled in."""
    recipe = opts.recipe
    if recipe is None:
        recipe = task_of_build(opts.data_dir).recipe_for(opts.model) or DEFAULT_RECIPE
    how = get_recipe(recipe)
    return replace(
        opts,
        recipe=recipe,
        epochs=opts.epochs if opts.epochs is not None else how.epochs or 50,
        batch_size=opts.batch_size if opts.batch_size is not None else how.batch_size or 32,
    )


def _check(opts: TrainOptions) -> tuple[Task, Recipe, float, dict[str, Any]]:
    """The build's task, the recipe, the learning rate and the task's options, or a ModelError."""
    leaf = task_of_build(opts.data_dir)
    if opts.task is not None and opts.task != leaf.name:
        raise ModelError(f"--task {opts.task}: {opts.data_dir} is a {leaf.name} build")
    if opts.model not in leaf.models:
        raise ModelError(f"--model {opts.model!r}: expected one of {', '.join(leaf.models)}")
    if opts.epochs < 1:
        raise ModelError(f"--epochs must be at least 1, got {opts.epochs}")
    if opts.batch_size < 1:
        raise ModelError(f"--batch-size must be at least 1, got {opts.batch_size}")
    how = get_recipe(opts.recipe)
    lr = how.lr if opts.lr is None else opts.lr
    if lr <= 0:
        raise ModelError(f"--lr must be positive, got {lr}")
    task_options = leaf.check_options(opts.options)
    if how.offset_baseline:
        task_options = {**task_options, **leaf.offset_options}
    return leaf, how, lr, task_options


def _prepare(opts: TrainOptions, console: Any) -> Session:
    """Everything the epochs need, the run folder resumed or started and its config written."""
    leaf, how, lr, task_options = _check(opts)
    # under torchrun: this rank's device and process group; rank 0 alone prints and writes
    ranks = distributed.setup(resolve_device(opts.device))
    dev, console = ranks.device, console if ranks.is_main else None
    run = opts.out
    data = leaf.load(opts.data_dir)
    train_index, val_index = data.split_index("train"), data.split_index("val")
    if train_index.numel() == 0 or val_index.numel() == 0:
        raise ModelError(
            f"{opts.data_dir}: training needs 'train' and 'val' samples; the build has "
            f"{train_index.numel()} and {val_index.numel()}"
        )
    stats = training_stats(run, how, leaf, data, train_index)
    torch.manual_seed(opts.seed)
    net = make_network(how, leaf, opts.model, data, task_options, stats, dev)
    optimizer = torch.optim.Adam(net.parameters(), lr=lr)
    train_loader, val_loader = make_loaders(
        leaf, data, train_index, val_index, opts.batch_size, ranks
    )
    schedule = scheduler(how, optimizer, opts.epochs * len(train_loader))
    config = {
        **asdict(
            TrainConfig(
                task=leaf.name,
                model=opts.model,
                **data_for_config(opts.data_dir, run),
                # the build's identity: a rebuilt folder must not be resumed into the same run
                data_manifest_sha256=hashlib.sha256(
                    (opts.data_dir / "manifest.json").read_bytes()
                ).hexdigest(),
                epochs=opts.epochs,
                batch_size=opts.batch_size,
                lr=lr,
                seed=opts.seed,
                grad_clip=opts.grad_clip,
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
        **distributed.config(ranks),
        "build_digest": build_digest(opts.data_dir),  # what evaluate and plot check
    }
    resume_keys = (*RESUME_KEYS, *task_options)
    state = resume_or_start(run, config, resume_keys, opts.data_dir, net, optimizer, dev)
    if schedule is not None and state.epoch:
        # the schedule is a function of the step: an interrupted run resumes on it exactly;
        # one resumed with more --epochs goes on along the schedule stretched to them
        fast_forward(schedule, state.epoch * len(train_loader))
    s = Session(
        leaf=leaf,
        recipe=how,
        run=run,
        device=dev,
        net=net,
        train_net=distributed.wrap(net, ranks),
        ranks=ranks,
        optimizer=optimizer,
        schedule=schedule,
        train_loader=train_loader,
        val_loader=val_loader,
        steps=horizon_steps(data.future_step_s, data.future_points),
        config=config,
        stats=stats,
        state=state,
        start=state.epoch,
        epochs=opts.epochs,
        seed=opts.seed,
        grad_clip=opts.grad_clip,
        console=console,
        say=printer(console),
    )
    write_config(s)
    return s
