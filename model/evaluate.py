"""A task's table (the paper's Table I for STP, Table II for MTP) beside its baseline.

The same for every task: the build's (or the runs') task is asked for the data, the
batches, the networks and the baseline (:class:`model.task.Task`); the metric is
:mod:`model.metrics`'.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

from model.build_digest import build_digest, build_identity, check_build_digest
from model.checkpoints import load_checkpoint
from model.device import resolve_device
from model.errors import ModelError
from model.metrics import HORIZONS_S, ade_fde_m, horizon_steps
from model.predict import choose_split, predict
from model.recipe import STATS_FILE, Standardisation, recipe_of_config, wrap
from model.registry import task_of_build, task_of_config
from model.results import LABELS, Evaluation, ModelResult, label_of
from model.runs import build_of, cpu_threads, read_config
from model.task import Task, TaskData
from model.typing import StrPath


def load_run(run: StrPath, device: torch.device | None = None) -> tuple[torch.nn.Module, dict]:
    """The network of a run folder at its best epoch, and the run's ``config.json``."""
    run = Path(run)
    config = _finished_config(run)
    task = task_of_config(config)
    options = {k: config.get(k, v) for k, v in task.options.items()}
    net = task.network(config["model"], int(config["future_points"]), options)
    recipe = recipe_of_config(config)
    # the training split's statistics, as the run saved them, apply at evaluation too
    stats = Standardisation.load(run / STATS_FILE) if recipe.wraps else None
    net = wrap(recipe, task, net, stats)
    state = load_checkpoint(run / "best.pt", device or "cpu", expect=config)
    try:
        net.load_state_dict(state["model"])
    except (RuntimeError, KeyError, OSError, EOFError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ModelError(f"{run / 'best.pt'}: cannot load ({first})") from None
    return net.to(device or "cpu"), {**config, "best_epoch": int(state["epoch"])}


def _finished_config(run: Path) -> dict[str, Any]:
    """The ``config.json`` of a run folder that has a ``best.pt`` (a ModelError otherwise)."""
    if not (run / "config.json").is_file() or not (run / "best.pt").is_file():
        raise ModelError(f"{run}: not a finished run folder (needs config.json and best.pt)")
    return read_config(run)


def evaluate(
    runs: list[StrPath],
    data_dir: StrPath | None = None,
    split: str | None = None,
    batch_size: int | None = None,
    device: str = "cpu",
    baseline: bool = True,
    threads: int = 1,
    other_build: bool = False,
    note: Callable[[str], None] | None = None,
    predictions: StrPath | None = None,
) -> Evaluation:
    """The task's table of each run (best epoch) and of its baseline on one build.

    Args:
        runs: Run folders written by :func:`model.train.train` (may be empty with ``data_dir``).
        data_dir: The build to evaluate on; by default the one the runs were trained on.
        split: ``train``, ``val`` or ``test``; by default ``test`` if present, else ``val``.
        batch_size: Samples per forward pass (default: the task's evaluation batch size).
        device: ``cpu`` or ``cuda``.
        baseline: Add the baseline's row (constant velocity).
        threads: CPU threads for torch (0: torch's default).
        other_build: Evaluate on a build other than the runs' own on purpose (a build
            whose digest differs from the one a run recorded is refused otherwise).
        note: Called once with each note on the builds (a run without a digest...).
        predictions: Write the one run's prediction of every scored sample to this
            Parquet file (:mod:`model.predictions`); its row of the result says where.
    """
    if predictions is not None and len(runs) != 1:
        raise ModelError(f"--predictions writes one run's predictions; {len(runs)} given")
    evaluation, data, task = evaluate_with_data(
        runs,
        data_dir,
        split,
        batch_size,
        device,
        baseline,
        threads,
        other_build,
        note,
        keep_mixture=predictions is not None,
    )
    if predictions is not None:
        from model.predictions import write_predictions

        path, rows = write_predictions(evaluation, task, data, predictions)
        if note is not None:
            note(f"{rows:,} predictions written to {path}")
    return evaluation


def evaluate_with_data(
    runs: list[StrPath],
    data_dir: StrPath | None = None,
    split: str | None = None,
    batch_size: int | None = None,
    device: str = "cpu",
    baseline: bool = True,
    threads: int = 1,
    other_build: bool = False,
    note: Callable[[str], None] | None = None,
    keep_mixture: bool = False,
) -> tuple[Evaluation, TaskData, Task]:
    """:func:`evaluate`, also returning the loaded build and its task (for the plots).

    ``keep_mixture`` keeps each distribution model's predicted distributions (for
    :mod:`model.predictions`), not only its NLLs.
    """
    dev = resolve_device(device)
    configs = [(Path(r), _finished_config(Path(r))) for r in runs]
    identities: dict[tuple[str, ...], Path] = {}
    for path, cfg in configs:
        identities.setdefault(build_identity(path, cfg), path)
    if len(identities) > 1:
        first, other = list(identities.values())[:2]
        raise ModelError(
            f"{first} and {other} were trained on different builds "
            f"({build_of(first, read_config(first))} and {build_of(other, read_config(other))}, "
            "or the same folder rebuilt); one table compares runs of one build"
        )
    if data_dir is None:
        builds = sorted({str(build_of(path, cfg)) for path, cfg in configs})
        if not builds:
            raise ModelError("give at least one run folder or --data DIR")
        if len(builds) > 1:
            raise ModelError(
                f"the runs were trained on different builds ({', '.join(builds)}); "
                "pick one with --data DIR"
            )
        data_dir = builds[0]
    task = task_of_build(data_dir)
    for path, cfg in configs:
        if cfg["task"] != task.name:
            raise ModelError(
                f"{path}: a {cfg['task']!r} run, but {data_dir} is a {task.name} build"
            )
    # [digest] the build each run recorded, or a one-line refusal naming both
    digest = build_digest(data_dir)
    for path, cfg in configs:
        said = check_build_digest(path, cfg.get("build_digest"), digest, data_dir, other_build)
        if said is not None and note is not None:
            note(said)
    loaded = [(path, *load_run(path, dev)) for path, _ in configs]
    data = task.load(Path(data_dir))
    split = choose_split(data, split)
    for path, _, cfg in loaded:
        if cfg["future_points"] != data.future_points:
            raise ModelError(
                f"{path}: trained for {cfg['future_points']} future points, "
                f"the build has {data.future_points}"
            )
    steps = horizon_steps(data.future_step_s, data.future_points)
    index = data.split_index(split)
    loader = task.batches(data, index, batch_size or task.eval_batch_size)
    models: list[tuple[str, str, str | None, int | None, Any]] = [
        (
            task.labels.get(cfg["model"], label_of(cfg["model"])),
            cfg["model"],
            str(path),
            cfg["best_epoch"],
            net,
        )
        for path, net, cfg in loaded
    ]
    if baseline:
        models.append((LABELS["cv"], "cv", None, None, task.baseline(data).to(dev)))
    results = []
    for label, kind, run, epoch, net in models:
        with cpu_threads(threads):
            p = predict(task, net, loader, dev, keep_mixture=keep_mixture)
        rmse = p.rmse_m()[steps]
        ade, fde = ade_fde_m(p.pred, p.fut, p.mask, steps)
        results.append(
            ModelResult(
                label,
                kind,
                run,
                epoch,
                [float(v) for v in rmse],
                p.displacement_m(steps),
                p,
                ade_m=ade,
                fde_m=fde,
                nll_released=_at(p.nll_released, steps),
                nll_normal_m=_at(p.nll_normal_m, steps),
            )
        )
    evaluation = Evaluation(
        task.name,
        str(data_dir),
        split,
        int(index.numel()),
        task.num_targets(data, index),
        HORIZONS_S,
        results,
        build_digest=digest,
    )
    return evaluation, data, task


def _at(per_step: torch.Tensor | None, steps: list[int]) -> list[float] | None:
    """The per-step figures at the horizon steps (None stays None)."""
    return None if per_step is None else [float(per_step[k]) for k in steps]
