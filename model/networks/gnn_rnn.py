"""The GNN-RNN of Mo, Xing & Lv (ITSC 2021) and its two ablations (docs/selection.md §6)."""

from __future__ import annotations

import torch
from torch import Tensor

from model.errors import ModelError
from model.networks.future_decoder import FutureDecoder
from model.networks.history_encoder import HistoryEncoder
from model.networks.interaction_encoder import InteractionEncoder
from model.typing import Channels, EdgeIndex

CHANNELS: tuple[Channels, ...] = ("gr", "g", "r")


class GNNRNN(torch.nn.Module):
    r"""Single-trajectory prediction from a batch of star graphs.

    From "Graph and Recurrent Neural Network-based Vehicle Trajectory Prediction For
    Highway Driving" (Mo, Xing & Lv, ITSC 2021): a shared history encoder gives
    each vehicle a dynamics feature :math:`r^i`, a GAT encoder gives the target an
    interaction feature :math:`g^0`, and an LSTM decodes the future from

    .. math::
        [r^0, g^0] \; (\texttt{gr}), \quad g^0 \; (\texttt{g}), \quad r^0 \; (\texttt{r}).

    ``r`` has no interaction encoder and encodes only the target nodes.

    Args:
        channels (str, optional): ``"gr"`` (two channels), ``"g"`` (interaction only) or
            ``"r"`` (dynamics only). (default: :obj:`"gr"`)
        future_points (int, optional): Output steps :math:`T_f`. (default: :obj:`10`)
        in_channels (int, optional): Size of one history point. (default: :obj:`2`)
        negative_slope (float, optional): LeakyReLU slope, the only activation.
            (default: :obj:`0.1`)

    Shapes:
        - **input:** node histories :math:`(|\mathcal{V}|, T_h, 2)`, edge indices
          :math:`(2, |\mathcal{E}|)`, target node indices :math:`(B,)`
        - **output:** the targets' futures :math:`(B, T_f, 2)`, ft, relative to ``t``
    """

    def __init__(
        self,
        channels: Channels = "gr",
        future_points: int = 10,
        in_channels: int = 2,
        negative_slope: float = 0.1,
    ) -> None:
        super().__init__()
        if channels not in CHANNELS:
            raise ModelError(f"unknown model {channels!r}; expected one of gr, g, r")
        self.channels = channels
        self.future_points = future_points
        self.in_channels = in_channels
        self.negative_slope = negative_slope
        self.history = HistoryEncoder(in_channels, 16, 32, 32, negative_slope)
        self.interaction = (
            InteractionEncoder(32, 32, 32, 3, negative_slope) if "g" in channels else None
        )
        width = 32 * len(channels)
        self.decoder = FutureDecoder(width, 64, 2, future_points, in_channels)
        self.reset_parameters()

    def reset_parameters(self) -> None:
        """Re-draw every weight."""
        self.history.reset_parameters()
        if self.interaction is not None:
            self.interaction.reset_parameters()
        self.decoder.reset_parameters()

    def forward(self, x: Tensor, edge_index: EdgeIndex, target_index: Tensor) -> Tensor:
        """Predict each target's future."""
        if self.interaction is None:
            return self.decoder(self.history(x[target_index]))
        r = self.history(x)
        g = self.interaction(r, edge_index, target_index)
        enc = torch.cat([r[target_index], g], dim=1) if "r" in self.channels else g
        return self.decoder(enc)

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}('{self.channels}', future_points={self.future_points})"
