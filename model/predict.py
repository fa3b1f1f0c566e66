"""Running a task's network over batches: the predictions evaluation and validation score."""

from __future__ import annotations

import torch

from model.errors import ModelError
from model.results import Predictions
from model.task import BatchLoader, Task, TaskData


@torch.no_grad()
def predict(
    task: Task, net: torch.nn.Module, loader: BatchLoader, device: torch.device
) -> Predictions:
    """Run ``net`` over every batch of ``loader`` (in evaluation mode) and gather the targets."""
    was_training = net.training
    net.eval()
    preds, futs, masks, rows, slots = [], [], [], [], []
    loss_sum, weight = 0.0, 0
    for batch in loader:
        batch = batch.to(device)
        output = task.forward(net, batch)
        w = task.weight(batch)
        loss_sum += float(task.loss(output, batch).double()) * w
        weight += w
        preds.append(task.positions(output).float().cpu())
        futs.append(batch.y.cpu())
        masks.append(None if batch.y_mask is None else batch.y_mask.cpu())
        rows.append(batch.target_rows.cpu())
        slots.append(batch.target_slot.cpu())
    net.train(was_training)
    if not preds:
        empty, none = torch.empty(0, 0, 2), torch.empty(0, dtype=torch.long)
        return Predictions(empty, empty, none, none)
    mask = None if all(m is None for m in masks) else torch.cat(masks)
    return Predictions(
        torch.cat(preds),
        torch.cat(futs),
        torch.cat(rows),
        torch.cat(slots),
        mask,
        loss_sum / max(weight, 1),
    )


def choose_split(data: TaskData, split: str | None) -> str:
    """``split`` if given, else ``test`` when the build holds one, else ``val``."""
    if split is None:
        split = "test" if data.split_index("test").numel() else "val"
    if data.split_index(split).numel() == 0:
        raise ModelError(
            f"the build has no {split!r} samples (it has {', '.join(data.split_names)})"
        )
    return split
