r"""Star graphs of a batch of samples (docs/selection.md §3, Graph), built in one vectorised step.

The core's: STP batches them from its slots, CS-LSTM from its grid (a leaf never imports
another leaf)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
from torch import Tensor

from model.tensors import TensorRows
from model.typing import EdgeIndex


@dataclass(frozen=True)
class StarBatch(TensorRows):
    r"""A batch of ``B`` star graphs laid out as ``torch_geometric.data.Batch`` lays them out.

    Shapes (``N`` nodes over the batch, ``E`` edges):
        - ``x`` :math:`(N, T_h, 2)` node histories, samples one after another
        - ``edge_index`` :math:`(2, E)`, source row first, offsets applied
        - ``batch`` :math:`(N,)` graph of each node; ``ptr`` :math:`(B + 1,)` first node of each
        - ``y`` :math:`(B, T_f, 2)` the targets' futures
        - ``rows`` :math:`(B,)` the samples' row numbers in the build (or :obj:`None`)

    One target per sample: ``num_targets`` is ``num_graphs``, ``target_rows`` is ``rows``
    and ``target_slot`` is 0 (:class:`model.task.TaskBatch`).
    """

    x: Tensor
    edge_index: EdgeIndex
    batch: Tensor
    ptr: Tensor
    y: Tensor
    rows: Tensor | None = None
    #: Every future step is present in STP.
    y_mask: None = None

    @property
    def num_graphs(self) -> int:
        """Number of samples ``B``."""
        return int(self.ptr.numel()) - 1

    @property
    def num_targets(self) -> int:
        """One target per sample."""
        return self.num_graphs

    @property
    def target_rows(self) -> Tensor:
        """Row number of each target's sample (``arange(B)`` when ``rows`` is not known)."""
        if self.rows is None:
            return torch.arange(self.num_graphs, device=self.ptr.device)
        return self.rows

    @property
    def target_slot(self) -> Tensor:
        """The target is slot 0 of its sample."""
        return torch.zeros(self.num_graphs, dtype=torch.long, device=self.ptr.device)

    @property
    def target_index(self) -> Tensor:
        """Node index of each sample's target (its first node)."""
        return self.ptr[:-1]

    def to_pyg(self) -> Any:
        """The same batch as a ``torch_geometric.data.Batch`` (``x``, ``edge_index``, ``y``)."""
        from torch_geometric.data import Batch

        return Batch(x=self.x, edge_index=self.edge_index, y=self.y, batch=self.batch, ptr=self.ptr)


def star_edge_index(hist_mask: Tensor) -> tuple[EdgeIndex, Tensor]:
    r"""The batched star-graph ``edge_index`` and ``ptr`` of samples with slot masks ``hist_mask``.

    Per sample with ``m`` neighbours, in PyG ``(source, target)`` order: ``0 -> 0``, every
    ``j -> 0``, then every ``0 -> j`` (``j = 1 .. m``): ``2m + 1`` edges, node numbers
    offset by the sample's first node, as ``Batch.from_data_list`` would lay them out.

    Shapes:
        - **input:** ``hist_mask`` :math:`(B, S)` bool, slot 0 (the target) always set
        - **output:** ``edge_index`` :math:`(2, \sum_b 2 m_b + 1)`, ``ptr`` :math:`(B + 1,)`
    """
    device = hist_mask.device
    num_neighbours = hist_mask[:, 1:].sum(dim=1)  # m per sample
    ptr = torch.zeros(hist_mask.shape[0] + 1, dtype=torch.long, device=device)
    torch.cumsum(num_neighbours + 1, dim=0, out=ptr[1:])
    # One row of 2S - 1 edge slots per sample: self-loop, S - 1 in-edges, S - 1 out-edges.
    k = torch.arange(1, hist_mask.shape[1], device=device)
    zeros = torch.zeros_like(k)
    first = torch.zeros(1, dtype=torch.long, device=device)
    src = torch.cat([first, k, zeros])
    dst = torch.cat([first, zeros, k])
    present = k.unsqueeze(0) <= num_neighbours.unsqueeze(1)  # (B, S - 1)
    keep = torch.cat([torch.ones_like(present[:, :1]), present, present], dim=1)
    offset = ptr[:-1].unsqueeze(1)
    # Boolean indexing walks rows in order, so edges come out sample by sample.
    edge_index = torch.stack([(src + offset)[keep], (dst + offset)[keep]])
    return edge_index, ptr


def collate_star_graphs(
    hist: Tensor, hist_mask: Tensor, fut: Tensor, rows: Tensor | None = None
) -> StarBatch:
    r"""One :class:`StarBatch` from slot-major sample tensors, with no loop over samples.

    Shapes:
        - **input:** ``hist`` :math:`(B, S, T_h, 2)`, ``hist_mask`` :math:`(B, S)`,
          ``fut`` :math:`(B, T_f, 2)`
        - **output:** a :class:`StarBatch` whose ``x`` is ``hist[hist_mask]``
    """
    edge_index, ptr = star_edge_index(hist_mask)
    counts = ptr[1:] - ptr[:-1]
    batch = torch.repeat_interleave(torch.arange(hist.shape[0], device=hist.device), counts)
    return StarBatch(
        x=hist[hist_mask], edge_index=edge_index, batch=batch, ptr=ptr, y=fut, rows=rows
    )
