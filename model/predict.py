"""Running a task's network over batches: the predictions evaluation and validation score."""

from __future__ import annotations

import torch

from model.errors import ModelError
from model.metrics import Mixture, StepMeanAccumulator, nll_normal_m, nll_released
from model.results import Predictions
from model.task import BatchLoader, Task, TaskData


@torch.no_grad()
def predict(
    task: Task,
    net: torch.nn.Module,
    loader: BatchLoader,
    device: torch.device,
    keep_mixture: bool = False,
) -> Predictions:
    """Run ``net`` over every batch of ``loader`` (in evaluation mode) and gather the targets.

    NLLs are summed batch by batch; the distributions are kept only with ``keep_mixture``
    (they are 6 modes x 125 numbers per target for CS-LSTM(M)).
    """
    was_training = net.training
    net.eval()
    preds, futs, masks, rows, slots = [], [], [], [], []
    mixtures: list[Mixture] = []
    nlls: tuple[StepMeanAccumulator, StepMeanAccumulator] | None = None
    loss_sum, weight = 0.0, 0
    for batch in loader:
        batch = batch.to(device)
        output = task.forward(net, batch)
        mix = task.distribution(output)
        if mix is not None:
            if nlls is None:
                steps = batch.y.shape[1]
                nlls = (StepMeanAccumulator(steps), StepMeanAccumulator(steps))
            fut, mix64 = batch.y.double(), mix.double()
            nlls[0].update(nll_released(mix64, fut), batch.y_mask)
            nlls[1].update(nll_normal_m(mix64, fut), batch.y_mask)
            if keep_mixture:
                mixtures.append(mix.cpu())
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
    mixture = Mixture.cat(mixtures) if mixtures else None
    return Predictions(
        torch.cat(preds),
        torch.cat(futs),
        torch.cat(rows),
        torch.cat(slots),
        mask,
        loss_sum / max(weight, 1),
        None if nlls is None else nlls[0].compute(),
        None if nlls is None else nlls[1].compute(),
        mixture,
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
