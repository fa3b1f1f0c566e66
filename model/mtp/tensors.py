r"""All the MTP samples of a build (or some of its rows) as tensors, and the numbers of its
layout: 8 targets around the ego, 8 slots around each centre."""

from __future__ import annotations

from dataclasses import dataclass

from torch import Tensor

from model.tensors import SplitRows

#: Target positions 1-8 (the ego's slots) and the rows of ``node_slots`` (the ego, then them).
NUM_TARGETS = 8
NUM_CENTRES = 1 + NUM_TARGETS
NUM_SLOTS = 8
#: ``node_role`` codes.
ROLE_EGO, ROLE_TARGET, ROLE_SURROUNDING, ROLE_EMPTY = 0, 1, 2, -1


@dataclass(frozen=True)
class MtpTensors(SplitRows):
    r"""All MTP samples of a build as tensors, in shard order.

    Shapes (``B`` samples, ``N`` nodes, ``T_h`` history and ``T_f`` future points):
        - ``hist`` :math:`(B, N, T_h, 2)` float32, ft, relative to the ego at ``t``
        - ``hist_mask`` :math:`(B, N)` bool; ``node_ids`` :math:`(B, N)` int32
        - ``fut`` :math:`(B, 8, T_f, 2)` float32, ft; ``fut_mask`` :math:`(B, 8)` bool
        - ``node_slots`` :math:`(B, 9, 8)` int8, node index or -1
        - ``origin`` :math:`(B, 2)` float64; ``node_lane`` :math:`(B, N)`;
          ``node_size`` :math:`(B, N, 2)`; ``node_role`` :math:`(B, N)`
        - ``ego_id``, ``frame`` :math:`(B,)`; ``segment``, ``split`` :math:`(B,)` int64 codes
    """

    hist: Tensor
    hist_mask: Tensor
    fut: Tensor
    fut_mask: Tensor
    node_slots: Tensor
    node_ids: Tensor
    ego_id: Tensor
    frame: Tensor
    segment: Tensor
    segment_names: tuple[str, ...]
    split: Tensor
    split_names: tuple[str, ...]
    history_step_s: float
    future_step_s: float
    node_role: Tensor | None = None
    origin: Tensor | None = None
    node_lane: Tensor | None = None
    node_size: Tensor | None = None

    @property
    def num_samples(self) -> int:
        """Number of samples ``B``."""
        return int(self.hist.shape[0])

    @property
    def num_nodes(self) -> int:
        """Node positions per sample ``N`` (33 by default)."""
        return int(self.hist.shape[1])

    @property
    def history_points(self) -> int:
        """Number of history points ``T_h``."""
        return int(self.hist.shape[2])

    @property
    def future_points(self) -> int:
        """Number of future points ``T_f``."""
        return int(self.fut.shape[2])

    def num_targets(self, index: Tensor) -> int:
        """Present targets over the samples at ``index``."""
        return int(self.fut_mask[index].sum())
