"""Training on several processes (``torchrun ... ngsim train``): DistributedDataParallel.

``torchrun --standalone --nproc-per-node=N --no-python ngsim train BUILD --out RUN`` starts N
copies of ``ngsim train``; each reads the torchrun environment here (:func:`setup`): gloo
on the CPU, nccl on GPUs with each rank on its ``LOCAL_RANK`` device. Every rank draws the
same seed-determined permutation a single process draws and takes its own contiguous part
of each global batch (:class:`RankLoader`), so the global batch size, the order and the
number of optimiser steps are those of one process. :func:`backward` weighs each rank's
loss by its share of the batch's loss units, so the all-reduced gradient is the gradient
of the one-process batch loss. Rank 0 alone writes the run folder and prints
(:func:`is_main`). With one process (no torchrun) every function here is a no-op.
"""

from __future__ import annotations

import atexit
import inspect
import os
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import timedelta
from typing import Any, NamedTuple

import torch
import torch.distributed as dist
from torch import Tensor

from model.errors import ModelError

#: How long a rank waits for the others (validation and checkpoints run between steps).
TIMEOUT = timedelta(hours=2)


@dataclass(frozen=True)
class Ranks:
    """This process's place among the training processes."""

    rank: int = 0
    world_size: int = 1
    device: torch.device = torch.device("cpu")

    @property
    def is_main(self) -> bool:
        """Rank 0: the one that writes files and prints."""
        return self.rank == 0


def _env_int(name: str, default: int) -> int:
    value = os.environ.get(name, "")
    try:
        return int(value) if value else default
    except ValueError:
        raise ModelError(f"environment variable {name}={value!r}: expected an integer") from None


def setup(device: torch.device) -> Ranks:
    """This process's rank from the torchrun environment, the process group started once.

    Without torchrun (``WORLD_SIZE`` unset or 1) nothing starts and ``device`` is kept.
    On CUDA each rank trains on ``cuda:LOCAL_RANK`` with nccl; on the CPU ranks use gloo.
    """
    world = _env_int("WORLD_SIZE", 1)
    if world <= 1:
        return Ranks(0, 1, device)
    rank, local = _env_int("RANK", 0), _env_int("LOCAL_RANK", 0)
    if device.type == "cuda":
        if local >= torch.cuda.device_count():
            raise ModelError(
                f"rank {rank}: LOCAL_RANK {local} but only {torch.cuda.device_count()} GPUs; "
                "give --nproc-per-node at most the number of GPUs"
            )
        device = torch.device("cuda", local)
        torch.cuda.set_device(device)
    if not dist.is_initialized():
        if "MASTER_ADDR" not in os.environ:
            raise ModelError(
                f"WORLD_SIZE is {world} but MASTER_ADDR is not set; start several processes "
                "with `torchrun --standalone --nproc-per-node=N --no-python ngsim train ...`"
            )
        backend = "nccl" if device.type == "cuda" else "gloo"
        dist.init_process_group(backend, rank=rank, world_size=world, timeout=TIMEOUT)
        atexit.register(_shutdown)
    return Ranks(dist.get_rank(), dist.get_world_size(), device)


def _shutdown() -> None:
    if dist.is_initialized():
        dist.destroy_process_group()


def is_main() -> bool:
    """True in rank 0, and in a process that is not one of several."""
    return not dist.is_initialized() or dist.get_rank() == 0


def config(ranks: Ranks) -> dict[str, int]:
    """What ``config.json`` records of the processes (not a resume key: any N resumes)."""
    return {"world_size": ranks.world_size}


def wrap(net: torch.nn.Module, ranks: Ranks) -> torch.nn.Module:
    """``net`` in DistributedDataParallel for the training forward pass (``net`` with one rank).

    Only the forward of training goes through the wrapper; the caller keeps ``net`` for
    validation, ``state_dict`` and checkpoints, so their keys are those of one process.
    """
    if ranks.world_size == 1:
        return net
    from torch.nn.parallel import DistributedDataParallel

    ids = [ranks.device.index] if ranks.device.type == "cuda" else None
    # no buffers change while training: broadcasting them each step would be a wasted collective
    # (torch 2.13 renamed the option; the old name still works, with a warning)
    names = inspect.signature(DistributedDataParallel.__init__).parameters
    quiet = "forward_sync_buffers" if "forward_sync_buffers" in names else "broadcast_buffers"
    return DistributedDataParallel(net, device_ids=ids, **{quiet: False})


def batches(task: Any, data: Any, index: Tensor, batch_size: int, ranks: Ranks) -> Any:
    """The training batches of this rank: the task's own loader when there is one rank."""
    if ranks.world_size == 1:
        return task.batches(data, index, batch_size, shuffle=True)
    return RankLoader(task, data, index, batch_size, ranks.rank, ranks.world_size)


class RankLoader:
    r"""One rank's part of every global batch, in the order one process draws.

    The permutation is ``index[randperm(n, generator)]`` cut into ``batch_size`` rows, as the
    task loaders draw it; rank ``r`` of ``W`` takes part ``r`` of ``tensor_split(rows, W)``
    and the task gathers it (:meth:`model.task.Task.batches` over those rows). A rank whose
    part of a short last batch is empty gets the batch's first row as a placeholder
    (:attr:`placeholder` is then true) that :func:`backward` weighs by zero: every rank must
    run each step for the gradients' all-reduce.
    """

    def __init__(
        self, task: Any, data: Any, index: Tensor, batch_size: int, rank: int, world_size: int
    ) -> None:
        self.task, self.data, self.index = task, data, index.to(torch.long)
        self.batch_size, self.rank, self.world_size = batch_size, rank, world_size
        self.generator: torch.Generator | None = None
        self.placeholder = False

    def __len__(self) -> int:
        return -(-int(self.index.numel()) // self.batch_size)

    def global_batches(self) -> Iterator[Tensor]:
        """The rows of each global batch, as one process draws them."""
        order = self.index[torch.randperm(self.index.numel(), generator=self.generator)]
        for b in range(len(self)):
            yield order[b * self.batch_size : (b + 1) * self.batch_size]

    def __iter__(self) -> Iterator[Any]:
        for rows in self.global_batches():
            part = torch.tensor_split(rows, self.world_size)[self.rank]
            self.placeholder = part.numel() == 0
            if self.placeholder:
                part = rows[:1]  # any row of the split will do: its loss is weighed by 0
            yield next(iter(self.task.batches(self.data, part, int(part.numel()))))


class Step(NamedTuple):
    """A training step's figures over the whole global batch (what the epoch sums)."""

    loss: Tensor  # the batch's loss, detached (float() of it syncs a GPU)
    weight: int  # the task's weight units (:meth:`model.task.Task.weight`)
    samples: int
    targets: int


def loss_units(task: Any, batch: Any) -> int:
    """What a batch's loss is a mean over: the future steps present, else the task's weight."""
    mask = getattr(batch, "y_mask", None)
    return int(mask.sum()) if mask is not None else int(task.weight(batch))


def backward(loss: Tensor, batch: Any, task: Any, loader: Any, ranks: Ranks) -> Step:
    """``loss.backward()`` so the averaged gradient is that of the global batch's loss.

    Rank ``r`` holds the mean over its ``u_r`` loss units; the global batch's loss is
    ``sum_r u_r L_r / U``, so each rank back-propagates ``L_r * u_r * W / U`` and DDP's mean
    over the ``W`` ranks gives its gradient. One all-reduce carries ``u_r``, ``u_r L_r`` and
    the counts the epoch's figures need.
    """
    if ranks.world_size == 1:
        loss.backward()
        return Step(loss.detach(), task.weight(batch), batch.num_graphs, batch.num_targets)
    live = not getattr(loader, "placeholder", False)
    units = loss_units(task, batch) if live else 0
    figures = torch.tensor(
        [
            units,
            float(loss.detach()) * units,
            task.weight(batch) if live else 0,
            batch.num_graphs if live else 0,
            batch.num_targets if live else 0,
        ],
        dtype=torch.float64,
        device=ranks.device,
    )
    dist.all_reduce(figures)
    total_units, total_loss, weight, samples, targets = figures.tolist()
    (loss * (units * ranks.world_size / max(total_units, 1.0))).backward()
    mean = torch.tensor(total_loss / max(total_units, 1.0))
    return Step(mean, int(weight), int(samples), int(targets))
