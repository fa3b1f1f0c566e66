"""The training loss and the paper's metric (docs/selection.md §6), in plain tensor arithmetic; the
CS-LSTM protocol's NLLs of a mixture of bivariate normals (``docs/cslstm-model.md`` §4)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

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
    return masked_step_mean(_weighted_squares(pred, fut, weights), mask)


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


# --------------------------------------------------------------- distributions (CS-LSTM)
#: ``2 log(0.3048)``: a density per ft² is this much larger in log than the same per m².
_LOG_FT2_PER_M2 = 2.0 * math.log(FT_TO_M)


@dataclass(frozen=True)
class Mixture:
    r"""A mixture of bivariate normals per target and future step, in ft.

    - ``mean`` :math:`(M, K, T_f, 2)`; ``inv_sigma`` :math:`(M, K, T_f, 2)` the inverse
      standard deviations ``sX``, ``sY`` per ft; ``rho`` :math:`(M, K, T_f)` correlations
    - ``log_weights`` :math:`(M, K)` log mode weights (zeros with one mode)
    - ``scored_mode`` :math:`(M,)` the mode the point metrics (RMSE) score
    """

    mean: Tensor
    inv_sigma: Tensor
    rho: Tensor
    log_weights: Tensor
    scored_mode: Tensor

    @property
    def num_modes(self) -> int:
        """Modes ``K``."""
        return int(self.mean.shape[1])

    def double(self) -> Mixture:
        """The same mixture in float64."""
        return Mixture(
            self.mean.double(),
            self.inv_sigma.double(),
            self.rho.double(),
            self.log_weights.double(),
            self.scored_mode,
        )

    def cpu(self) -> Mixture:
        """The same mixture on the CPU, detached."""
        return Mixture(*(t.detach().cpu() for t in self._parts()))

    def _parts(self) -> tuple[Tensor, ...]:
        return (self.mean, self.inv_sigma, self.rho, self.log_weights, self.scored_mode)

    @staticmethod
    def cat(parts: Sequence[Mixture]) -> Mixture:
        """The targets of ``parts`` one after another (same number of modes)."""
        return Mixture(*(torch.cat(t) for t in zip(*(p._parts() for p in parts), strict=True)))


def _quadratic_and_log_scale(mix: Mixture, fut: Tensor) -> tuple[Tensor, Tensor]:
    """``Q`` and ``log(sX sY ohr)`` per target, mode and step, :math:`(M, K, T_f)`."""
    d = fut[:, None] - mix.mean
    sx, sy = mix.inv_sigma[..., 0], mix.inv_sigma[..., 1]
    ohr2 = 1.0 / (1.0 - mix.rho.square())
    q = ohr2 * (
        (sx * d[..., 0]).square()
        + (sy * d[..., 1]).square()
        - 2.0 * mix.rho * sx * sy * d[..., 0] * d[..., 1]
    )
    return q, (sx * sy).log() + 0.5 * ohr2.log()


def _mix(per_mode: Tensor, log_weights: Tensor) -> Tensor:
    """``-logsumexp_m(-L_m + log w_m)`` over the modes: :math:`(M, K, T_f) \to (M, T_f)`."""
    return -torch.logsumexp(-per_mode + log_weights[:, :, None], dim=1)


def nll_released(mix: Mixture, fut: Tensor) -> Tensor:
    r"""The released evaluation's NLL, ft, :math:`(M, T_f)`: ``L = Q - log(sX sY ohr)``, mixed.

    Not a density (no 1/2, no ``log 2 pi``): what published NLL tables on the protocol use.
    """
    q, log_scale = _quadratic_and_log_scale(mix, fut)
    return _mix(q - log_scale, mix.log_weights)


def nll_normal_m(mix: Mixture, fut: Tensor) -> Tensor:
    r"""The bivariate normal's negative log density per m², nats, :math:`(M, T_f)`, mixed.

    ``N = log(2 pi) + Q / 2 - log(sX sY ohr) + 2 log(0.3048)`` per mode (``sX``, ``sY`` per ft).
    """
    q, log_scale = _quadratic_and_log_scale(mix, fut)
    per_mode = math.log(2.0 * math.pi) + 0.5 * q - log_scale + _LOG_FT2_PER_M2
    return _mix(per_mode, mix.log_weights)


def masked_step_mean(values: Tensor, mask: Tensor | None) -> Tensor:
    """The mean over present entries of ``values`` :math:`(M, T_f)`: one scalar (a loss)."""
    if mask is None:
        return values.mean()
    keep = mask.to(values.dtype)
    return (values * keep).sum() / keep.sum().clamp(min=1.0)


class StepMeanAccumulator:
    r"""Per-step means over the targets whose future has the step, float64, batch by batch.

    Args:
        num_steps (int): Future steps :math:`T_f`.
    """

    def __init__(self, num_steps: int) -> None:
        self.total = torch.zeros(num_steps, dtype=torch.float64)
        self.count = torch.zeros(num_steps, dtype=torch.float64)

    def update(self, values: Tensor, mask: Tensor | None = None) -> None:
        """Add values :math:`(M, T_f)`; ``mask`` :math:`(M, T_f)` the present steps."""
        v = values.detach().double().cpu()
        if mask is None:
            self.total += v.sum(0)
            self.count += v.shape[0]
        else:
            keep = mask.cpu().to(torch.bool)
            self.total += torch.where(keep, v, torch.zeros_like(v)).sum(0)
            self.count += keep.sum(0).double()

    def compute(self) -> Tensor:
        """The mean per step :math:`(T_f,)` (NaN where nothing was added)."""
        return self.total / self.count


def ade_fde_m(
    pred: Tensor, fut: Tensor, mask: Tensor | None, steps: Sequence[int]
) -> tuple[list[float], list[float]]:
    """ADE and FDE (m) at each horizon step: mean displacement over steps 0..k, and at step k.

    Both are means over the present (target, step) pairs, so a missing step counts nowhere.
    """
    disp = displacement_m(pred.double(), fut.double())
    keep = torch.ones_like(disp, dtype=torch.bool) if mask is None else mask.to(torch.bool)
    disp = torch.where(keep, disp, torch.zeros_like(disp))
    ade, fde = [], []
    for k in steps:
        ade.append(float(disp[:, : k + 1].sum() / keep[:, : k + 1].sum()))
        fde.append(float(disp[:, k].sum() / keep[:, k].sum()))
    return ade, fde
