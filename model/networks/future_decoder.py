"""The LSTM future decoder (docs/selection.md §6)."""

from __future__ import annotations

import torch
from torch import Tensor


class FutureDecoder(torch.nn.Module):
    r"""The target's future from its encoding: ``RNN_fut`` of the paper.

    The encoding is repeated over the ``future_points`` output steps, run through a
    stacked LSTM, and each hidden state is mapped to a position.

    Args:
        in_channels (int): Size of the target's encoding (64 for GR, 32 for G and R).
        hidden_channels (int, optional): Hidden size of the LSTM. (default: :obj:`64`)
        num_layers (int, optional): LSTM layers. (default: :obj:`2`)
        future_points (int, optional): Output steps :math:`T_f`. (default: :obj:`10`)
        out_channels (int, optional): Size of one predicted point. (default: :obj:`2`)

    Shapes:
        - **input:** encodings :math:`(B, F_{in})`
        - **output:** futures :math:`(B, T_f, F_{out})`
    """

    def __init__(
        self,
        in_channels: int,
        hidden_channels: int = 64,
        num_layers: int = 2,
        future_points: int = 10,
        out_channels: int = 2,
    ) -> None:
        super().__init__()
        self.in_channels = in_channels
        self.hidden_channels = hidden_channels
        self.num_layers = num_layers
        self.future_points = future_points
        self.out_channels = out_channels
        self.rnn = torch.nn.LSTM(
            in_channels, hidden_channels, num_layers=num_layers, batch_first=True
        )
        self.lin = torch.nn.Linear(hidden_channels, out_channels)
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """Re-draw every weight."""
        self.rnn.reset_parameters()
        self.lin.reset_parameters()

    def forward(self, enc: Tensor) -> Tensor:
        """Roll the encoding out into ``future_points`` positions."""
        h, _ = self.rnn(enc.unsqueeze(1).expand(-1, self.future_points, -1))
        return self.lin(h)

    def __repr__(self) -> str:
        return (
            f"{self.__class__.__name__}({self.in_channels}, {self.out_channels}, "
            f"hidden={self.hidden_channels}, layers={self.num_layers}, steps={self.future_points})"
        )
