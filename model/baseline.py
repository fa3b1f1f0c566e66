"""The constant-velocity baseline: no parameters, no training."""

from __future__ import annotations

import torch
from torch import Tensor

from model.typing import EdgeIndex


class ConstantVelocity(torch.nn.Module):
    r"""Extrapolates the target's last history step at constant velocity.

    The velocity is the difference of the last two history points (``history_step_s``
    apart, 0.2 s in the paper's sampling) and the prediction at future step ``k`` is

    .. math::
        \hat{p}_k = p_{T_h} + k \, \Delta t_f \, \frac{p_{T_h} - p_{T_h - 1}}{\Delta t_h}.

    It takes the same inputs as :class:`model.networks.GNNRNN`, so evaluation treats both
    alike; neighbours are ignored.

    Args:
        history_step_s (float, optional): Time between history points. (default: :obj:`0.2`)
        future_step_s (float, optional): Time between future points. (default: :obj:`0.5`)
        future_points (int, optional): Output steps :math:`T_f`. (default: :obj:`10`)

    Shapes:
        - **input:** node histories :math:`(|\mathcal{V}|, T_h, 2)`, edge indices
          :math:`(2, |\mathcal{E}|)` (unused), target node indices :math:`(B,)`
        - **output:** the targets' futures :math:`(B, T_f, 2)`
    """

    def __init__(
        self, history_step_s: float = 0.2, future_step_s: float = 0.5, future_points: int = 10
    ) -> None:
        super().__init__()
        self.history_step_s = history_step_s
        self.future_step_s = future_step_s
        self.future_points = future_points

    def forward(self, x: Tensor, edge_index: EdgeIndex, target_index: Tensor) -> Tensor:
        """Extrapolate each target."""
        last, previous = x[target_index, -1], x[target_index, -2]
        velocity = (last - previous) / self.history_step_s  # (B, 2), ft/s
        t = torch.arange(1, self.future_points + 1, device=x.device, dtype=x.dtype)
        t = t * self.future_step_s
        return last.unsqueeze(1) + t.view(1, -1, 1) * velocity.unsqueeze(1)

    def __repr__(self) -> str:
        return (
            f"{self.__class__.__name__}(history_step_s={self.history_step_s}, "
            f"future_step_s={self.future_step_s}, future_points={self.future_points})"
        )
