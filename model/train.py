"""Training a network on a build's ``train`` split, validated on its ``val`` split.

A run folder holds ``config.json``, ``metrics.csv`` (one row per epoch), ``last.pt``
(weights, optimiser, RNG state, history: what resuming needs) and ``best.pt`` (weights of
the epoch with the lowest validation RMSE at the last horizon, as the released code keeps).
Calling :func:`train` again with the same folder resumes after the last finished epoch.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch

from model.data import StarGraphLoader, StarGraphShards
from model.errors import ModelError
from model.evaluate import predict, resolve_device
from model.metrics import HORIZONS_S, horizon_steps, weighted_mse
from model.networks import CHANNELS, GNNRNN
from model.runs import (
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
from model.typing import Channels, StrPath

#: The options that must match for a run folder to be resumed.
_RESUME_KEYS = ("model", "data", "data_manifest_sha256", "batch_size", "lr", "seed", "grad_clip")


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
    task: str | None = None,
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
        task: ``stp`` or ``mtp`` to insist on the build's task; by default the build's own.

    An MTP build (``ngsim build --task mtp``) is trained by :func:`model.mtp.train.train_mtp`.
    """
    from model.mtp.data import is_mtp_build

    build_task = "mtp" if is_mtp_build(data_dir) else "stp"
    if task is not None and task != build_task:
        raise ModelError(f"--task {task}: {data_dir} is a {build_task} build")
    if build_task == "mtp":
        from model.mtp.train import train_mtp

        return train_mtp(
            data_dir,
            out,
            epochs=epochs,
            batch_size=batch_size,
            device=device,
            seed=seed,
            lr=lr,
            threads=threads,
            console=console,
            model=model,
            grad_clip=grad_clip,
        )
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
        f"training {model.upper()} ({config.parameters:,} parameters) on "
        f"{config.train_samples:,} samples, validating on {config.val_samples:,}; "
        f"batch {batch_size}, {dev}"
    )

    train_loader = StarGraphLoader(data, train_index, batch_size, shuffle=True)
    val_loader = StarGraphLoader(data, val_index, max(batch_size, 512))
    run_started = time.perf_counter()
    with deterministic(dev), cpu_threads(threads):
        try:
            for epoch in range(start + 1, epochs + 1):
                train_loader.generator = epoch_generator(seed, epoch)
                net.train()
                loss_sum, seen, data_s = 0.0, 0, 0.0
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
                write_text_atomic(metrics_csv(history), run / "metrics.csv")
                elapsed = time.perf_counter() - run_started
                left = elapsed / (epoch - start) * (epochs - epoch)
                say(
                    f"epoch {epoch}/{epochs}  loss {row['train_loss']:.4g}  "
                    f"RMSE@{HORIZONS_S[-1]}s {row[f'val_rmse_{HORIZONS_S[-1]}s']:.3f} m"
                    f"{' (best)' if improved else ''}  {row['samples_per_s']:,.0f} samples/s  "
                    f"data {100 * row['data_share']:.1f}%  {format_duration(epoch_s)}"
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
