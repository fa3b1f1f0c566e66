"""The graph-attention interaction encoder (docs/selection.md §6)."""

from __future__ import annotations

import torch
from torch import Tensor
from torch_geometric.nn import GATConv

from model.typing import EdgeIndex


class InteractionEncoder(torch.nn.Module):
    r"""The target's interaction feature from its star graph: ``GNN_inter`` of the paper.

    Two `GAT <https://arxiv.org/abs/1710.10903>`_ layers with concatenated heads (no
    activation between them, as in the released code), then the target node's features
    through a linear layer and a LeakyReLU:

    .. math::
        g^0 = \sigma\left(W \, \mathrm{GAT}_2(\mathrm{GAT}_1(R, E))_0\right)

    ``GATConv`` keeps its default ``add_self_loops=True``, as the released code does: it
    drops the graph's own self-loop and gives every node one.

    Args:
        in_channels (int, optional): Size of a node's dynamics feature. (default: :obj:`32`)
        hidden_channels (int, optional): Size per attention head. (default: :obj:`32`)
        out_channels (int, optional): Size of the interaction feature. (default: :obj:`32`)
        heads (int, optional): Number of attention heads, concatenated. (default: :obj:`3`)
        negative_slope (float, optional): LeakyReLU slope. (default: :obj:`0.1`)

    Shapes:
        - **input:** node features :math:`(|\mathcal{V}|, F_{in})`, edge indices
          :math:`(2, |\mathcal{E}|)`, target node indices :math:`(B,)`
        - **output:** interaction features :math:`(B, F_{out})`
    """

    def __init__(
        self,
        in_channels: int = 32,
        hidden_channels: int = 32,
        out_channels: int = 32,
        heads: int = 3,
        negative_slope: float = 0.1,
    ) -> None:
        super().__init__()
        self.in_channels = in_channels
        self.hidden_channels = hidden_channels
        self.out_channels = out_channels
        self.heads = heads
        self.negative_slope = negative_slope
        self.conv1 = GATConv(in_channels, hidden_channels, heads=heads, concat=True)
        self.conv2 = GATConv(heads * hidden_channels, hidden_channels, heads=heads, concat=True)
        self.lin = torch.nn.Linear(heads * hidden_channels, out_channels)
        self.act = torch.nn.LeakyReLU(negative_slope)
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """Re-draw every weight."""
        self.conv1.reset_parameters()
        self.conv2.reset_parameters()
        self.lin.reset_parameters()

    def forward(self, x: Tensor, edge_index: EdgeIndex, target_index: Tensor) -> Tensor:
        """Attend over each star graph and read out its target node."""
        h = self.conv2(self.conv1(x, edge_index), edge_index)
        return self.act(self.lin(h[target_index]))

    def __repr__(self) -> str:
        return (
            f"{self.__class__.__name__}({self.in_channels}, {self.out_channels}, "
            f"hidden={self.hidden_channels}, heads={self.heads})"
        )
