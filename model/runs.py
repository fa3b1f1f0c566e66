"""Run-folder helpers shared by every task: config, atomic files, metrics, seeds, resuming."""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import torch

from model.checkpoints import load_checkpoint, save_checkpoint
from model.errors import ModelError
from model.metrics import HORIZONS_S
from model.recipe import DEFAULT_RECIPE, LEGACY_RECIPE, STATS_FILE, get_recipe
from model.registry import get_task
from model.shards import read_json_object

#: What a run folder holds; one stopped before its first last.pt is started afresh.
RUN_FILES = ("config.json", "metrics.csv", "best.pt", "last.pt", STATS_FILE)
METRIC_FIELDS = (
    "epoch",
    "train_loss",
    "val_loss",
    *(f"val_rmse_{h}s" for h in HORIZONS_S),
    "samples_per_s",
    "targets_per_s",
    "data_share",
    "epoch_s",
)
#: What a config key meant in run folders written before the key existed.
LEGACY_DEFAULTS: dict[str, Any] = {"task": "stp", "recipe": LEGACY_RECIPE}
#: The type of each ``config.json`` key that is read back (``int`` means a whole number).
CONFIG_TYPES: dict[str, type] = {
    "task": str,
    "model": str,
    "recipe": str,
    "data": str,
    "data_absolute": str,
    "data_manifest_sha256": str,
    "device": str,
    "future_points": int,
    "epochs": int,
    "batch_size": int,
    "seed": int,
    "lr": float,
    "grad_clip": float,
    "recipe_fields": dict,
}


def read_config(run: Path) -> dict[str, Any]:
    """The run's ``config.json`` (a one-line ModelError when it is missing or broken)."""
    path = run / "config.json"
    if not path.is_file():
        raise ModelError(f"{run}: not a run folder (no config.json)")
    config = read_json_object(path)
    for key in ("model", "future_points"):
        if key not in config:
            raise ModelError(f"{path}: no {key!r} key (not written by `ngsim train`?)")
    config = {**LEGACY_DEFAULTS, **config}
    check_config(path, config)
    return config


def _type_ok(value: Any, kind: type) -> bool:
    """Whether a JSON value is of ``kind`` (a bool is no number; a float must be finite)."""
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if kind is float:
        number = isinstance(value, int | float) and not isinstance(value, bool)
        return number and math.isfinite(value)
    return isinstance(value, kind)


def check_config(path: Path, config: dict[str, Any]) -> None:
    """A one-line ModelError naming the key of ``config`` (read from ``path``) of a wrong type."""
    for key, kind in CONFIG_TYPES.items():
        if key in config and not _type_ok(config[key], kind):
            what = {int: "a whole number", float: "a finite number", dict: "an object"}
            raise ModelError(
                f"{path}: {key} must be {what.get(kind, 'a string')}, got {config[key]!r}"
            )
    if config["future_points"] < 1:
        raise ModelError(f"{path}: future_points must be at least 1, got {config['future_points']}")
    try:
        task = get_task(config["task"])
        get_recipe(config["recipe"])
    except ModelError as exc:
        raise ModelError(f"{path}: {exc}") from None
    if config["model"] not in task.models:
        raise ModelError(
            f"{path}: model {config['model']!r} is not one of {', '.join(task.models)}"
        )
    for key, default in task.options.items():
        if key in config and type(config[key]) is not type(default):
            raise ModelError(f"{path}: {key} must be {type(default).__name__}, got {config[key]!r}")
    fields = config.get("recipe_fields")
    if fields is not None:
        reference = asdict(get_recipe(DEFAULT_RECIPE))
        bad = sorted(set(fields) ^ set(reference))
        bad += [
            k for k in reference if k in fields and not _type_ok(fields[k], _kind(reference[k]))
        ]
        if bad:
            raise ModelError(f"{path}: recipe_fields.{bad[0]} is missing, unknown or mistyped")


def _kind(value: Any) -> type:
    """The :data:`CONFIG_TYPES`-style type of a default value."""
    return float if isinstance(value, float) else type(value)


def data_for_config(data_dir: Path, run: Path) -> dict[str, str]:
    """How a run records its build: relative to the run folder, and absolute as a fallback."""
    build = data_dir.resolve()
    return {"data": os.path.relpath(build, run.resolve()), "data_absolute": str(build)}


def build_of(run: Path, config: dict[str, Any]) -> Path:
    """The build a run was trained on: found relative to the run, else at its absolute path."""
    tried = []
    for key, base in (("data", run), ("data_absolute", Path("/"))):
        if config.get(key):
            path = (base / config[key]).resolve()
            if (path / "manifest.json").is_file():
                return path
            tried.append(str(path))
    raise ModelError(
        f"{run}: its build is not at {' nor '.join(tried) or '(no path recorded)'}; "
        "give it with --data DIR"
    )


def epoch_generator(seed: int, epoch: int) -> torch.Generator:
    """One generator per epoch, so a resumed run draws the same permutations."""
    return torch.Generator().manual_seed(seed * 1_000_003 + epoch)


def save_atomic(obj: dict[str, Any], path: Path) -> None:
    """Save a checkpoint with its digest to a temporary file, then rename (a kill-safe write)."""
    save_checkpoint(obj, path)


def write_text_atomic(text: str, path: Path) -> None:
    """Write ``text`` to a temporary file, then rename."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def metrics_csv(history: list[dict[str, float]], fields: tuple[str, ...] = METRIC_FIELDS) -> str:
    """The rows of ``metrics.csv``, six significant digits."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    for row in history:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()


@contextmanager
def deterministic(device: torch.device) -> Iterator[None]:
    """Deterministic kernels for the run, the caller's setting restored after."""
    before = torch.are_deterministic_algorithms_enabled()
    warn_before = torch.is_deterministic_algorithms_warn_only_enabled()
    # CUDA scatter kernels (GATConv's aggregation) have no deterministic variant: warn there.
    torch.use_deterministic_algorithms(True, warn_only=device.type != "cpu")
    try:
        yield
    finally:
        torch.use_deterministic_algorithms(before, warn_only=warn_before)


@contextmanager
def cpu_threads(threads: int) -> Iterator[None]:
    """``torch.set_num_threads(threads)`` inside the block (0: leave it), restored after.

    The layers are small, so more threads gain little, and on a busy machine they
    spin-wait: one thread was 10x faster than two on a shared 2-core box.
    """
    before = torch.get_num_threads()
    if threads > 0:
        torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def format_duration(seconds: float) -> str:
    """``1h02m``, ``3m05s`` or ``7s``."""
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}h{m:02d}m" if h else f"{m}m{s:02d}s" if m else f"{s}s"


def progress_bar(console: Any, description: str, total: int) -> Any:
    """A transient rich progress bar for one epoch (a no-op without a terminal console)."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TaskProgressColumn,
        TextColumn,
        TimeRemainingColumn,
    )

    return Progress(
        TextColumn(description),
        BarColumn(),
        MofNCompleteColumn(),
        TaskProgressColumn(),
        TextColumn("loss {task.fields[loss]:.2f}"),
        TextColumn("{task.fields[rate]:,.0f} samples/s"),
        TimeRemainingColumn(),
        console=console,
        transient=True,
        disable=console is None or not console.is_terminal,
    )


@dataclass
class RunState:
    """Where training stands: the epochs so far and the best of them."""

    history: list[dict[str, float]] = field(default_factory=list)
    best_val_rmse_m: float = float("inf")
    best_epoch: int = 0
    epoch: int = 0


def resume_or_start(
    run: Path,
    config: dict[str, Any],
    resume_keys: tuple[str, ...],
    data_dir: Any,
    net: torch.nn.Module,
    optimizer: torch.optim.Optimizer,
    device: torch.device,
) -> RunState:
    """Load ``run/last.pt`` into ``net`` and ``optimizer`` if it exists, else check ``run`` is new.

    A run resumes only with the options it started with (``resume_keys`` of ``config``) and
    on the same build; anything else is a ModelError, so no run mixes two set-ups.
    """
    last_path = run / "last.pt"
    if last_path.is_file():
        state = load_checkpoint(last_path, device)
        keys = ("config", "optimizer", "rng", "history", "best_val_rmse_m", "best_epoch", "epoch")
        for key in keys:
            if key not in state:
                raise ModelError(f"{last_path}: no {key!r} (not a last.pt of `ngsim train`)")
        old = {**LEGACY_DEFAULTS, **state["config"]}
        changed = [k for k in resume_keys if old.get(k) != config[k]]
        if changed == ["data_manifest_sha256"]:
            raise ModelError(
                f"{run}: the build in {data_dir} changed since this run started "
                "(its manifest.json differs); use another --out for a new run"
            )
        if changed:
            was = ", ".join(f"{k}={old.get(k)!r}" for k in changed)
            raise ModelError(
                f"{run}: this run was started with {was}; give the same options to resume it "
                "or another --out for a new run"
            )
        try:
            net.load_state_dict(state["model"])
            optimizer.load_state_dict(state["optimizer"])
            torch.set_rng_state(state["rng"].cpu())
        except (RuntimeError, ValueError, KeyError, TypeError, AttributeError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ModelError(f"{last_path}: does not fit this run's network ({first})") from None
        return RunState(
            state["history"], state["best_val_rmse_m"], state["best_epoch"], state["epoch"]
        )
    if run.exists() and (
        not run.is_dir()
        or any(p.name not in RUN_FILES and not p.name.endswith(".tmp") for p in run.iterdir())
    ):
        raise ModelError(f"{run}: exists and is not a run folder to resume (no last.pt)")
    return RunState()
