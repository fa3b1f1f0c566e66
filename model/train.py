"""Training a network on a build's ``train`` split, validated on its ``val`` split.

A run folder holds ``config.json``, ``metrics.csv`` (one row per epoch), ``last.pt``
(weights, optimiser, RNG state, history: what resuming needs) and ``best.pt`` (weights of
the epoch with the lowest validation RMSE at the last horizon, as the released code keeps).
Calling :func:`train` again with the same folder resumes after the last finished epoch.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch

from model.data import StarGraphLoader, StarGraphShards
from model.errors import ModelError
from model.evaluate import cpu_threads, predict, resolve_device
from model.metrics import HORIZONS_S, horizon_steps, weighted_mse
from model.networks import CHANNELS, GNNRNN
from model.typing import Channels, StrPath

#: What a run folder holds; one stopped before its first last.pt is started afresh.
_RUN_FILES = ("config.json", "metrics.csv", "best.pt", "last.pt")
#: The options that must match for a run folder to be resumed.
_RESUME_KEYS = ("model", "data", "data_manifest_sha256", "batch_size", "lr", "seed", "grad_clip")
_METRIC_FIELDS = (
    "epoch",
    "train_loss",
    "val_loss",
    *(f"val_rmse_{h}s" for h in HORIZONS_S),
    "samples_per_s",
    "data_share",
    "epoch_s",
)


@dataclass(frozen=True)
class TrainConfig:
    """Everything that decides a training run (written to ``config.json``)."""

    model: Channels
    data: str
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


@dataclass(frozen=True)
class TrainResult:
    """Where a run went and how it ended."""

    run: Path
    epochs_done: int
    resumed_from: int
    best_epoch: int
    best_val_rmse_m: float
    history: list[dict[str, float]]


def _epoch_generator(seed: int, epoch: int) -> torch.Generator:
    # one generator per epoch, so a resumed run draws the same permutations
    return torch.Generator().manual_seed(seed * 1_000_003 + epoch)


def _save_atomic(obj: Any, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def _write_text_atomic(text: str, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def _metrics_csv(history: list[dict[str, float]]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=_METRIC_FIELDS, lineterminator="\n")
    writer.writeheader()
    for row in history:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()


@contextmanager
def _deterministic(device: torch.device):
    """Deterministic kernels for the run, the caller's setting restored after."""
    before = torch.are_deterministic_algorithms_enabled()
    warn_before = torch.is_deterministic_algorithms_warn_only_enabled()
    # CUDA scatter kernels (GATConv's aggregation) have no deterministic variant: warn there.
    torch.use_deterministic_algorithms(True, warn_only=device.type != "cpu")
    try:
        yield
    finally:
        torch.use_deterministic_algorithms(before, warn_only=warn_before)


def _format_duration(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}h{m:02d}m" if h else f"{m}m{s:02d}s" if m else f"{s}s"


def train(
    data_dir: StrPath,
    out: StrPath,
    model: Channels = "gr",
    epochs: int = 50,
    batch_size: int = 32,
    device: str = "cpu",
    seed: int = 0,
    lr: float = 1e-3,
    grad_clip: float = 10.0,
    threads: int = 1,
    console: Any = None,
) -> TrainResult:
    """Train ``model`` on ``data_dir`` into the run folder ``out``, resuming it if it exists.

    Args:
        data_dir: A build folder (``ngsim build`` output).
        out: The run folder; resumed from its ``last.pt`` when present.
        model: ``gr``, ``g`` or ``r`` (SPEC §6).
        epochs: Total epochs (the paper's 50); raise it to continue a finished run.
        batch_size: Samples per optimiser step.
        device: ``cpu`` or ``cuda``.
        seed: Seeds the weights and the shuffling; same seed on the CPU, same numbers.
        lr: Adam's learning rate (the paper's 0.001).
        grad_clip: Gradient-norm clipping of the released code (0 turns it off).
        threads: CPU threads for torch (0: torch's default). The layers are small, so more
            threads gain little, and on a busy machine they spin-wait: 1 was 10x faster
            than 2 on a shared 2-core box.
        console: A ``rich`` console for progress, or :obj:`None` for silence.
    """
    if model not in CHANNELS:
        raise ModelError(f"--model {model!r}: expected one of {', '.join(CHANNELS)}")
    if epochs < 1:
        raise ModelError(f"--epochs must be at least 1, got {epochs}")
    dev = resolve_device(device)
    run = Path(out)
    shards = StarGraphShards(data_dir)
    data = shards.data
    train_index, val_index = data.split_index("train"), data.split_index("val")
    if train_index.numel() == 0 or val_index.numel() == 0:
        raise ModelError(
            f"{data_dir}: training needs 'train' and 'val' samples; the build has "
            f"{train_index.numel()} and {val_index.numel()}"
        )
    steps = horizon_steps(data.future_step_s, data.future_points)

    torch.manual_seed(seed)
    net = GNNRNN(model, future_points=data.future_points).to(dev)
    optimizer = torch.optim.Adam(net.parameters(), lr=lr)
    config = TrainConfig(
        model=model,
        data=str(Path(data_dir).resolve()),
        # the build's identity: a rebuilt folder must not be resumed into the same run
        data_manifest_sha256=hashlib.sha256(
            (Path(data_dir) / "manifest.json").read_bytes()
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
    )

    history: list[dict[str, float]] = []
    best_rmse, best_epoch, start = float("inf"), 0, 0
    last_path, best_path = run / "last.pt", run / "best.pt"
    if last_path.is_file():
        state = torch.load(last_path, map_location=dev, weights_only=True)
        old = state["config"]
        changed = [k for k in _RESUME_KEYS if old.get(k) != getattr(config, k)]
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
        net.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        torch.set_rng_state(state["rng"].cpu())
        history = state["history"]
        best_rmse, best_epoch, start = state["best_val_rmse_m"], state["best_epoch"], state["epoch"]
    elif run.exists() and any(
        p.name not in _RUN_FILES and not p.name.endswith(".tmp") for p in run.iterdir()
    ):
        raise ModelError(f"{run}: exists and is not a run folder to resume (no last.pt)")
    run.mkdir(parents=True, exist_ok=True)
    _write_text_atomic(
        json.dumps(asdict(config), indent=2, sort_keys=True) + "\n", run / "config.json"
    )

    def say(text: str) -> None:
        if console is not None:
            console.print(text, highlight=False, soft_wrap=True)

    if start:
        say(f"resuming {run} after epoch {start} of {epochs}")
    if start >= epochs:
        say(f"{run}: already trained for {start} epochs; raise --epochs to go on")
    say(
        f"training {model.upper()} ({config.parameters:,} parameters) on "
        f"{config.train_samples:,} samples, validating on {config.val_samples:,}; "
        f"batch {batch_size}, {dev}"
    )

    train_loader = StarGraphLoader(data, train_index, batch_size, shuffle=True)
    val_loader = StarGraphLoader(data, val_index, max(batch_size, 512))
    run_started = time.perf_counter()
    with _deterministic(dev), cpu_threads(threads):
        try:
            for epoch in range(start + 1, epochs + 1):
                train_loader.generator = _epoch_generator(seed, epoch)
                net.train()
                loss_sum, seen, data_s = 0.0, 0, 0.0
                t0 = time.perf_counter()
                progress = _progress(console, f"epoch {epoch}/{epochs}", len(train_loader))
                with progress:
                    task = progress.add_task(
                        "", total=len(train_loader), loss=float("nan"), rate=0.0
                    )
                    batches = iter(train_loader)
                    for _ in range(len(train_loader)):
                        t_data = time.perf_counter()
                        batch = next(batches).to(dev, non_blocking=True)
                        data_s += time.perf_counter() - t_data
                        optimizer.zero_grad(set_to_none=True)
                        loss = weighted_mse(
                            net(batch.x, batch.edge_index, batch.target_index), batch.y
                        )
                        loss.backward()
                        if grad_clip > 0:
                            torch.nn.utils.clip_grad_norm_(net.parameters(), grad_clip)
                        optimizer.step()
                        # float() syncs a GPU each step; the running loss is what progress shows
                        n = batch.num_graphs
                        loss_sum += float(loss.detach()) * n
                        seen += n
                        rate = seen / (time.perf_counter() - t0)
                        progress.update(task, advance=1, loss=loss_sum / seen, rate=rate)
                train_s = time.perf_counter() - t0
                val = predict(net, val_loader, dev)
                rmse = val.rmse_m()[steps]
                epoch_s = time.perf_counter() - t0
                row: dict[str, float] = {
                    "epoch": epoch,
                    "train_loss": loss_sum / seen,
                    "val_loss": val.loss(),
                    **{f"val_rmse_{h}s": float(v) for h, v in zip(HORIZONS_S, rmse, strict=True)},
                    "samples_per_s": seen / train_s,
                    "data_share": data_s / train_s,
                    "epoch_s": epoch_s,
                }
                history.append(row)
                improved = row[f"val_rmse_{HORIZONS_S[-1]}s"] < best_rmse
                if improved:
                    best_rmse, best_epoch = row[f"val_rmse_{HORIZONS_S[-1]}s"], epoch
                    _save_atomic(
                        {"model": net.state_dict(), "epoch": epoch, "config": asdict(config)},
                        best_path,
                    )
                # last.pt first: metrics.csv is rewritten from its history, so they never disagree
                _save_atomic(
                    {
                        "model": net.state_dict(),
                        "optimizer": optimizer.state_dict(),
                        "rng": torch.get_rng_state(),
                        "epoch": epoch,
                        "history": history,
                        "best_epoch": best_epoch,
                        "best_val_rmse_m": best_rmse,
                        "config": asdict(config),
                    },
                    last_path,
                )
                _write_text_atomic(_metrics_csv(history), run / "metrics.csv")
                elapsed = time.perf_counter() - run_started
                left = elapsed / (epoch - start) * (epochs - epoch)
                say(
                    f"epoch {epoch}/{epochs}  loss {row['train_loss']:.4g}  "
                    f"RMSE@{HORIZONS_S[-1]}s {row[f'val_rmse_{HORIZONS_S[-1]}s']:.3f} m"
                    f"{' (best)' if improved else ''}  {row['samples_per_s']:,.0f} samples/s  "
                    f"data {100 * row['data_share']:.1f}%  {_format_duration(epoch_s)}"
                    f"{f', ~{_format_duration(left)} left' if epoch < epochs else ''}"
                )
        except KeyboardInterrupt:
            done = len(history)
            raise ModelError(
                f"interrupted during epoch {done + 1}; the same command resumes {run} "
                f"after epoch {done}"
            ) from None
    say(f"best epoch {best_epoch}: val RMSE@{HORIZONS_S[-1]}s {best_rmse:.3f} m; run in {run}")
    return TrainResult(run, len(history), start, best_epoch, best_rmse, history)


def _progress(console: Any, description: str, total: int) -> Any:
    """A transient rich progress bar for one epoch (a no-op without a console)."""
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
