"""The history encoder shared by all nodes (docs/selection.md §6)."""

from __future__ import annotations

import torch
from torch import Tensor


class HistoryEncoder(torch.nn.Module):
    r"""Dynamics features of vehicles from their histories: ``Emb`` and ``RNN_hist`` of the paper.

    .. math::
        r = \sigma(W_d \, \sigma(h_T)), \quad h_T = \mathrm{GRU}(\sigma(W_e p_{1..T}))

    with :math:`\sigma` a LeakyReLU.

    Args:
        in_channels (int, optional): Size of one history point. (default: :obj:`2`)
        embedding_channels (int, optional): Size of the point embedding. (default: :obj:`16`)
        hidden_channels (int, optional): Hidden size of the 1-layer GRU. (default: :obj:`32`)
        out_channels (int, optional): Size of the dynamics embedding. (default: :obj:`32`)
        negative_slope (float, optional): LeakyReLU slope. (default: :obj:`0.1`)

    Shapes:
        - **input:** histories :math:`(|\mathcal{V}|, T_h, F_{in})`
        - **output:** dynamics features :math:`(|\mathcal{V}|, F_{out})`
    """

    def __init__(
        self,
        in_channels: int = 2,
        embedding_channels: int = 16,
        hidden_channels: int = 32,
        out_channels: int = 32,
        negative_slope: float = 0.1,
    ) -> None:
        super().__init__()
        self.in_channels = in_channels
        self.embedding_channels = embedding_channels
        self.hidden_channels = hidden_channels
        self.out_channels = out_channels
        self.negative_slope = negative_slope
        self.embedding = torch.nn.Linear(in_channels, embedding_channels)
        self.rnn = torch.nn.GRU(embedding_channels, hidden_channels, num_layers=1, batch_first=True)
        self.dynamics = torch.nn.Linear(hidden_channels, out_channels)
        self.act = torch.nn.LeakyReLU(negative_slope)
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """Re-draw every weight (PyTorch's default initialisations)."""
        self.embedding.reset_parameters()
        self.rnn.reset_parameters()
        self.dynamics.reset_parameters()

    def forward(self, x: Tensor) -> Tensor:
        """Encode each history into one dynamics feature."""
        _, h_last = self.rnn(self.act(self.embedding(x)))  # h_last: (1, |V|, hidden)
        return self.act(self.dynamics(self.act(h_last[0])))

    def __repr__(self) -> str:
        return (
            f"{self.__class__.__name__}({self.in_channels}, {self.out_channels}, "
            f"embedding={self.embedding_channels}, hidden={self.hidden_channels})"
        )
