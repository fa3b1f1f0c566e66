"""The training loss and the paper's metric (SPEC §6), in plain tensor arithmetic."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

from model.errors import ModelError

FT_TO_M = 0.3048
#: The horizons of the paper's Table I, seconds.
HORIZONS_S: tuple[int, ...] = (1, 2, 3, 4, 5)
#: The loss weights of the released code: lateral x errors count 40 times more than y.
LOSS_WEIGHTS: tuple[float, float] = (20.0, 0.5)


def weighted_mse(pred: Tensor, fut: Tensor, weights: Sequence[float] = LOSS_WEIGHTS) -> Tensor:
    r"""``20 dx^2 + 0.5 dy^2`` in ft², averaged over samples and steps.

    Shapes:
        - **input:** ``pred``, ``fut`` :math:`(B, T_f, 2)`
        - **output:** a scalar
    """
    return _weighted_squares(pred, fut, weights).mean()


def masked_weighted_mse(
    pred: Tensor, fut: Tensor, mask: Tensor, weights: Sequence[float] = LOSS_WEIGHTS
) -> Tensor:
    r"""``20 dx^2 + 0.5 dy^2`` in ft², averaged over the steps ``mask`` marks (0 if none).

    Shapes:
        - **input:** ``pred``, ``fut`` :math:`(B, T_f, 2)`, ``mask`` :math:`(B, T_f)` bool
        - **output:** a scalar
    """
    per_step = _weighted_squares(pred, fut, weights)
    keep = mask.to(per_step.dtype)
    return (per_step * keep).sum() / keep.sum().clamp(min=1.0)


def _weighted_squares(pred: Tensor, fut: Tensor, weights: Sequence[float]) -> Tensor:
    """``w_x dx^2 + w_y dy^2`` per sample and step, :math:`(B, T_f)`."""
    d2 = (pred - fut).square()
    return weights[0] * d2[..., 0] + weights[1] * d2[..., 1]


def scaled_mse(pred: Tensor, fut: Tensor, scale: Tensor, mask: Tensor | None = None) -> Tensor:
    r"""``(dx / s_x)^2 + (dy / s_y)^2`` averaged over targets and the steps ``mask`` marks.

    Shapes:
        - **input:** ``pred``, ``fut`` :math:`(M, T_f, 2)`, ``scale`` :math:`(2,)`,
          ``mask`` :math:`(M, T_f)` bool or :obj:`None` (every step)
        - **output:** a scalar
    """
    d2 = ((pred - fut) / scale).square().sum(-1)
    if mask is not None:
        return d2[mask].mean()
    return d2.mean()


def squared_error(pred: Tensor, fut: Tensor) -> Tensor:
    r"""Per-sample, per-step ``dx^2 + dy^2`` in the units of the inputs, shape :math:`(B, T_f)`."""
    return (pred - fut).square().sum(dim=-1)


def displacement_m(pred: Tensor, fut: Tensor) -> Tensor:
    r"""Per-sample, per-step ``sqrt(dx^2 + dy^2)`` in metres (inputs in ft), :math:`(B, T_f)`."""
    return squared_error(pred, fut).sqrt() * FT_TO_M


def horizon_steps(
    future_step_s: float, num_steps: int, horizons_s: Sequence[float] = HORIZONS_S
) -> list[int]:
    """Index into the future steps of each horizon (``[1, 3, 5, 7, 9]`` on the 0.5 s grid)."""
    steps = []
    for h in horizons_s:
        k = round(h / future_step_s) - 1  # step k is at (k + 1) * future_step_s
        if k < 0 or k >= num_steps or abs((k + 1) * future_step_s - h) > 1e-6:
            raise ModelError(
                f"horizon {h} s is not on the future grid ({num_steps} steps of {future_step_s} s)"
            )
        steps.append(k)
    return steps


class RmseAccumulator:
    r"""``RMSE(t) = sqrt(mean over targets of (dx^2 + dy^2))`` in metres, batch by batch.

    Sums are kept in float64 on the CPU so that the result does not depend on batching.
    With a mask, each step's mean is over the targets whose future has that step.

    Args:
        num_steps (int): Future steps :math:`T_f`.
    """

    def __init__(self, num_steps: int) -> None:
        self.num_steps = num_steps
        self.sum_sq = torch.zeros(num_steps, dtype=torch.float64)
        self.count = torch.zeros(num_steps, dtype=torch.float64)

    def update(self, pred: Tensor, fut: Tensor, mask: Tensor | None = None) -> None:
        """Add predictions ``(M, T_f, 2)`` and ground truths in ft; ``mask`` ``(M, T_f)``."""
        sq = squared_error(pred.detach().double(), fut.double()).cpu()
        if mask is None:
            self.sum_sq += sq.sum(dim=0)
            self.count += sq.shape[0]
        else:
            keep = mask.cpu().to(torch.bool)
            self.sum_sq += torch.where(keep, sq, torch.zeros_like(sq)).sum(dim=0)
            self.count += keep.sum(dim=0).double()

    def compute(self) -> Tensor:
        """RMSE per future step, metres, shape :math:`(T_f,)` (NaN where nothing was added)."""
        return (self.sum_sq / self.count).sqrt() * FT_TO_M

    def __repr__(self) -> str:
        most = int(self.count.max()) if self.num_steps else 0
        return f"{self.__class__.__name__}({self.num_steps}, count={most})"
