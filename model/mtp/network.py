"""The GR network of docs/selection.md §6 applied to every node of an MTP graph (paper §IV-B)."""

from __future__ import annotations

from torch import Tensor

from model.networks import GNNRNN
from model.typing import Channels, EdgeIndex


class MtpGNNRNN(GNNRNN):
    r"""Multi-trajectory prediction: every present target decoded from its own features.

    The paper's point (§IV-B) is that nothing but the data changes: the shared history
    encoder gives every node its dynamics feature :math:`r^i`, the GAT encoder runs over
    the whole MTP graph (one star around the ego, one around each target) and gives every
    node an interaction feature :math:`g^i`, and the LSTM decodes target :math:`j`'s future
    from :math:`[r^j, g^j]`. So this is :class:`model.networks.GNNRNN` with the same layer
    sizes (88,562 parameters for GR) called with *all* target nodes of the batch as
    ``target_index``; ``g`` and ``r`` ablations come for free.

    One difference of the data shows up here: STP positions are relative to the target at
    ``t``, so STP's decoder predicts displacements from where the target is; MTP positions
    are relative to the *ego*. With ``residual=True`` (the default) the decoder's output is
    added to each target's position at ``t`` (its last history point), so it again
    predicts displacements, the same task as in STP; no parameter is added.

    Args:
        channels (str, optional): ``"gr"``, ``"g"`` or ``"r"``. (default: :obj:`"gr"`)
        future_points (int, optional): Output steps :math:`T_f`. (default: :obj:`10`)
        residual (bool, optional): Predict displacements from each target's position at
            ``t``. (default: :obj:`True`)

    Shapes:
        - **input:** node histories :math:`(|\mathcal{V}|, T_h, 2)`, edge indices
          :math:`(2, |\mathcal{E}|)`, the present targets' node indices :math:`(M,)`
        - **output:** their futures :math:`(M, T_f, 2)`, ft, relative to the ego at ``t``
    """

    def __init__(
        self, channels: Channels = "gr", future_points: int = 10, residual: bool = True
    ) -> None:
        super().__init__(channels, future_points=future_points)
        self.residual = residual

    def forward(self, x: Tensor, edge_index: EdgeIndex, target_index: Tensor) -> Tensor:
        """Predict every target's future."""
        out = super().forward(x, edge_index, target_index)
        if self.residual:
            out = out + x[target_index, -1].unsqueeze(1)
        return out

    def __repr__(self) -> str:
        return (
            f"{self.__class__.__name__}('{self.channels}', future_points={self.future_points}, "
            f"residual={self.residual})"
        )
