"""Training the MTP network on a build's ``train`` split, validated on its ``val`` split.

The run folder is STP's (:mod:`model.train`): ``config.json`` (with ``"task": "mtp"``),
``metrics.csv`` (one row per epoch, STP's columns plus ``targets_per_s``), ``last.pt``
(what resuming needs) and ``best.pt`` (the epoch with the lowest validation RMSE at 5 s
over all targets).
Calling :func:`train_mtp` again with the same folder resumes after the last finished epoch.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch

from model.errors import ModelError
from model.evaluate import resolve_device
from model.metrics import HORIZONS_S, horizon_steps, weighted_mse
from model.mtp.data import MtpLoader, MtpShards
from model.mtp.evaluate import predict_mtp
from model.mtp.network import MtpGNNRNN
from model.networks import CHANNELS
from model.runs import (
    MTP_METRIC_FIELDS,
    cpu_threads,
    deterministic,
    epoch_generator,
    format_duration,
    metrics_csv,
    progress_bar,
    resume_or_start,
    save_atomic,
    write_text_atomic,
)
from model.train import TrainResult
from model.typing import Channels, StrPath

#: The options that must match for a run folder to be resumed.
_RESUME_KEYS = (
    "task",
    "model",
    "residual",
    "data",
    "data_manifest_sha256",
    "batch_size",
    "lr",
    "seed",
    "grad_clip",
)


@dataclass(frozen=True)
class MtpTrainConfig:
    """Everything that decides an MTP training run (written to ``config.json``)."""

    data: str
    task: str = "mtp"
    model: Channels = "gr"
    residual: bool = True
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


def train_mtp(
    data_dir: StrPath,
    out: StrPath,
    epochs: int = 50,
    batch_size: int = 32,
    device: str = "cpu",
    seed: int = 0,
    lr: float = 1e-3,
    threads: int = 1,
    console: Any = None,
    model: Channels = "gr",
    grad_clip: float = 10.0,
    residual: bool = True,
) -> TrainResult:
    """Train the MTP network on ``data_dir`` into the run folder ``out``, resuming it if it exists.

    Args:
        data_dir: An MTP build folder (``ngsim build --task mtp`` output).
        out: The run folder; resumed from its ``last.pt`` when present.
        epochs: Total epochs (the paper's 50); raise it to continue a finished run.
        batch_size: Samples (egos, each with 1-8 targets) per optimiser step.
        device: ``cpu`` or ``cuda``.
        seed: Seeds the weights and the shuffling; same seed on the CPU, same numbers.
        lr: Adam's learning rate (the paper's 0.001).
        threads: CPU threads for torch (0: torch's default).
        console: A ``rich`` console for progress, or :obj:`None` for silence.
        model: ``gr`` (the paper's), or the ablations ``g`` and ``r``.
        grad_clip: Gradient-norm clipping, as STP (0 turns it off).
        residual: Decode displacements from each target's position at ``t``
            (:class:`model.mtp.network.MtpGNNRNN`).
    """
    if model not in CHANNELS:
        raise ModelError(f"--model {model!r}: expected one of {', '.join(CHANNELS)}")
    if epochs < 1:
        raise ModelError(f"--epochs must be at least 1, got {epochs}")
    if batch_size < 1:
        raise ModelError(f"--batch-size must be at least 1, got {batch_size}")
    dev = resolve_device(device)
    run = Path(out)
    data = MtpShards(data_dir).data
    train_index, val_index = data.split_index("train"), data.split_index("val")
    if train_index.numel() == 0 or val_index.numel() == 0:
        raise ModelError(
            f"{data_dir}: training needs 'train' and 'val' samples; the build has "
            f"{train_index.numel()} and {val_index.numel()}"
        )
    steps = horizon_steps(data.future_step_s, data.future_points)

    torch.manual_seed(seed)
    net = MtpGNNRNN(model, future_points=data.future_points, residual=residual).to(dev)
    optimizer = torch.optim.Adam(net.parameters(), lr=lr)
    config = MtpTrainConfig(
        data=str(Path(data_dir).resolve()),
        model=model,
        residual=residual,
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
        train_targets=data.num_targets(train_index),
        val_targets=data.num_targets(val_index),
    )

    last_path, best_path = run / "last.pt", run / "best.pt"
    resumed = resume_or_start(run, config, _RESUME_KEYS, data_dir, net, optimizer, dev)
    history, best_rmse = resumed.history, resumed.best_val_rmse_m
    best_epoch, start = resumed.best_epoch, resumed.epoch
    run.mkdir(parents=True, exist_ok=True)
    write_text_atomic(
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
        f"training MTP {model.upper()} ({config.parameters:,} parameters) on "
        f"{config.train_samples:,} samples ({config.train_targets:,} targets), validating on "
        f"{config.val_samples:,} ({config.val_targets:,}); batch {batch_size}, {dev}"
    )

    train_loader = MtpLoader(data, train_index, batch_size, shuffle=True)
    val_loader = MtpLoader(data, val_index, max(batch_size, 256))
    last_key = f"val_rmse_{HORIZONS_S[-1]}s"
    run_started = time.perf_counter()
    with deterministic(dev), cpu_threads(threads):
        try:
            for epoch in range(start + 1, epochs + 1):
                train_loader.generator = epoch_generator(seed, epoch)
                net.train()
                # the loss is a mean over targets, so the epoch's is weighted by targets
                loss_sum, seen, targets, data_s = 0.0, 0, 0, 0.0
                t0 = time.perf_counter()
                progress = progress_bar(console, f"epoch {epoch}/{epochs}", len(train_loader))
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
                        pred = net(batch.x, batch.edge_index, batch.target_index)
                        loss = weighted_mse(pred, batch.y)
                        loss.backward()
                        if grad_clip > 0:
                            torch.nn.utils.clip_grad_norm_(net.parameters(), grad_clip)
                        optimizer.step()
                        m = batch.num_targets
                        loss_sum += float(loss.detach()) * m
                        targets += m
                        seen += batch.num_graphs
                        rate = seen / (time.perf_counter() - t0)
                        progress.update(task, advance=1, loss=loss_sum / targets, rate=rate)
                train_s = time.perf_counter() - t0
                val = predict_mtp(net, val_loader, dev)
                rmse = val.rmse_m()[steps]
                epoch_s = time.perf_counter() - t0
                row: dict[str, float] = {
                    "epoch": epoch,
                    "train_loss": loss_sum / targets,
                    "val_loss": val.loss(),
                    **{f"val_rmse_{h}s": float(v) for h, v in zip(HORIZONS_S, rmse, strict=True)},
                    "samples_per_s": seen / train_s,
                    "targets_per_s": targets / train_s,
                    "data_share": data_s / train_s,
                    "epoch_s": epoch_s,
                }
                history.append(row)
                improved = row[last_key] < best_rmse
                if improved:
                    best_rmse, best_epoch = row[last_key], epoch
                    save_atomic(
                        {"model": net.state_dict(), "epoch": epoch, "config": asdict(config)},
                        best_path,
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
                        "config": asdict(config),
                    },
                    last_path,
                )
                write_text_atomic(metrics_csv(history, MTP_METRIC_FIELDS), run / "metrics.csv")
                elapsed = time.perf_counter() - run_started
                left = elapsed / (epoch - start) * (epochs - epoch)
                say(
                    f"epoch {epoch}/{epochs}  loss {row['train_loss']:.4g}  "
                    f"RMSE@{HORIZONS_S[-1]}s {row[last_key]:.3f} m"
                    f"{' (best)' if improved else ''}  {row['samples_per_s']:,.0f} samples/s  "
                    f"({row['targets_per_s']:,.0f} targets/s)  "
                    f"data {100 * row['data_share']:.1f}%  "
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
