"""One batch of CS-LSTM rows in both shapes: the protocol's tensors and a star graph.

CS-LSTM and V-LSTM read the protocol's tensors (``docs/cslstm-model.md`` §1); GR, G, R and
the constant-velocity baseline read the star graph, which is built only when one of them asks.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import torch
from torch import Tensor

from model.cslstm.data import CslstmBatch
from model.cslstm.graph import MaskedStarBatch, star_batch
from model.typing import EdgeIndex


class ProtocolBatch:
    r"""``B`` rows of one split as tensors on ``device``.

    - ``hist`` :math:`(B, T_h, 2)`, ``y`` :math:`(B, T_f, 2)`, ``y_mask`` :math:`(B, T_f)`
    - ``nbrs`` :math:`(N, T_h, 2)` the non-empty cells' histories, batch then cell order
    - ``cells`` :math:`(B, 3, 13)` bool, the non-empty cells
    - ``lat_enc`` :math:`(B, 3)`, ``lon_enc`` :math:`(B, 2)` one-hot true manoeuvres
    - ``x``, ``edge_index``, ``target_index``: the star graph (:func:`star_batch`)
    """

    def __init__(
        self, rows: CslstmBatch, build_rows: Tensor, device: torch.device | str = "cpu"
    ) -> None:
        self.rows, self.build_rows, self.device = rows, build_rows, torch.device(device)
        self.hist = self._tensor(rows.hist)
        self.nbrs = self._tensor(rows.nbrs[rows.nbrs_mask])
        self.cells = self._tensor(rows.social_mask())
        self.lat_enc = self._tensor(rows.lat_enc)
        self.lon_enc = self._tensor(rows.lon_enc)
        self.y = self._tensor(rows.fut)
        self.y_mask: Tensor | None = self._tensor(rows.op_mask)
        self.target_rows = build_rows.to(self.device)

    def _tensor(self, array: np.ndarray) -> Tensor:
        return torch.from_numpy(np.ascontiguousarray(array)).to(self.device)

    @cached_property
    def star(self) -> MaskedStarBatch:
        """The rows as star graphs (the target, then its non-empty neighbours)."""
        return star_batch(self.rows, self.build_rows.cpu()).to(self.device)  # type: ignore[return-value]

    @property
    def x(self) -> Tensor:
        """Node histories of the star graphs."""
        return self.star.x

    @property
    def edge_index(self) -> EdgeIndex:
        """Edges of the star graphs."""
        return self.star.edge_index

    @property
    def target_index(self) -> Tensor:
        """Node index of each target in the star graphs."""
        return self.star.target_index

    @property
    def num_graphs(self) -> int:
        """Samples ``B``."""
        return int(self.hist.shape[0])

    @property
    def num_targets(self) -> int:
        """One target per row."""
        return self.num_graphs

    @property
    def target_slot(self) -> Tensor:
        """The target is slot 0 of its row."""
        return torch.zeros(self.num_graphs, dtype=torch.long, device=self.device)

    def true_mode(self) -> Tensor:
        """:math:`(B,)` the true manoeuvre's mode, ``lon * 3 + lat``."""
        return self.lon_enc.argmax(1) * 3 + self.lat_enc.argmax(1)

    def to(self, device: torch.device | str, non_blocking: bool = False) -> ProtocolBatch:
        """The same rows on ``device``."""
        if torch.device(device) == self.device:
            return self
        return ProtocolBatch(self.rows, self.build_rows, device)
