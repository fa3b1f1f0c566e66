r"""The graphs of a batch of MTP samples (docs/mtp.md, "Graph"), built in one vectorised step."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from model.tensors import TensorRows
from model.typing import EdgeIndex


@dataclass(frozen=True)
class MtpBatch(TensorRows):
    r"""A batch of ``B`` MTP graphs laid out as ``torch_geometric.data.Batch`` lays them out.

    Shapes (``V`` present nodes over the batch, ``E`` edges, ``M`` present targets):
        - ``x`` :math:`(V, T_h, 2)` node histories, samples one after another, nodes in
          position order (ego first)
        - ``edge_index`` :math:`(2, E)`, source row first, offsets applied
        - ``batch`` :math:`(V,)`; ``ptr`` :math:`(B + 1,)` first node of each sample (its ego)
        - ``target_index`` :math:`(M,)` node of each present target, sample by sample, in
          target position order
        - ``y`` :math:`(M, T_f, 2)` their futures; ``target_sample`` :math:`(M,)` their sample
          within the batch; ``target_position`` :math:`(M,)` their position 1-8
        - ``rows`` :math:`(B,)` the samples' row numbers in the build (or :obj:`None`)
    """

    x: Tensor
    edge_index: EdgeIndex
    batch: Tensor
    ptr: Tensor
    target_index: Tensor
    y: Tensor
    target_sample: Tensor
    target_position: Tensor
    rows: Tensor | None = None
    #: Every future step of a present target is present in MTP.
    y_mask: None = None

    @property
    def target_rows(self) -> Tensor:
        """Row number in the build of each target's sample (its batch index without rows)."""
        return self.target_sample if self.rows is None else self.rows[self.target_sample]

    @property
    def target_slot(self) -> Tensor:
        """Each target's position 1-8 (:class:`model.task.TaskBatch`)."""
        return self.target_position

    @property
    def num_graphs(self) -> int:
        """Number of samples ``B``."""
        return int(self.ptr.numel()) - 1

    @property
    def num_targets(self) -> int:
        """Number of present targets ``M``."""
        return int(self.target_index.numel())


def mtp_edge_index(node_slots: Tensor, hist_mask: Tensor) -> tuple[EdgeIndex, Tensor]:
    r"""The batched MTP ``edge_index`` and ``ptr`` of samples with ``node_slots`` and masks.

    Per sample, for each centre ``c`` in (the ego, the present targets 1-8) and its slot
    nodes ``i`` in slot order: ``c -> c``, every ``i -> c``, then every ``c -> i``; an edge
    already made (in this star or an earlier one) is dropped, the first kept. Node numbers
    are those of the present nodes in position order, offset by the sample's first node.

    All ``9 x 17`` candidate edges of every sample are laid out in that order at once, and
    the first occurrence of each ``(sample, source, target)`` is found with one
    ``unique`` + ``scatter_reduce``: no loop over samples or centres.

    Shapes:
        - **input:** ``node_slots`` :math:`(B, 9, 8)` (node index, -1 = none), ``hist_mask``
          :math:`(B, N)` bool, node 0 always set
        - **output:** ``edge_index`` :math:`(2, E)`, ``ptr`` :math:`(B + 1,)`
    """
    device = hist_mask.device
    b, n = hist_mask.shape
    centres = node_slots.shape[1]
    slots = node_slots.to(device=device, dtype=torch.long)
    # new number of each present node (position order), -1 for empty ones
    counts = hist_mask.sum(dim=1)
    ptr = torch.zeros(b + 1, dtype=torch.long, device=device)
    torch.cumsum(counts, dim=0, out=ptr[1:])
    local = torch.cumsum(hist_mask.long(), dim=1) - 1  # (B, N)

    c = torch.arange(centres, device=device).view(1, centres, 1).expand(b, centres, 1)
    # candidate (source, target) per sample: [c->c, i_1..8->c, c->i_1..8] per centre
    src = torch.cat([c, slots, c.expand_as(slots)], dim=2).reshape(b, -1)
    dst = torch.cat([c, c.expand_as(slots), slots], dim=2).reshape(b, -1)
    centre_present = hist_mask[:, :centres].unsqueeze(2)  # (B, 9, 1)
    slot_present = (slots >= 0) & torch.gather(
        hist_mask, 1, slots.clamp(min=0).reshape(b, -1)
    ).view_as(slots)
    ok = torch.cat([centre_present, slot_present, slot_present], dim=2) & centre_present
    ok = ok.reshape(b, -1)

    # first occurrence of each (sample, source, target) among the valid candidates, in order
    sample = torch.arange(b, device=device).unsqueeze(1).expand_as(src)
    key = (sample * n + src.clamp(min=0)) * n + dst.clamp(min=0)
    key, position = key[ok], torch.nonzero(ok.flatten()).flatten()
    uniq, inverse = torch.unique(key, return_inverse=True)
    first = torch.full_like(uniq, position.numel() and int(position.max()) + 1)
    first = first.scatter_reduce(0, inverse, position, reduce="amin")
    keep = first[inverse] == position
    s, d, smp = src[ok][keep], dst[ok][keep], sample[ok][keep]
    offset = ptr[smp]
    edge_index = torch.stack([local[smp, s] + offset, local[smp, d] + offset])
    return edge_index, ptr


def collate_mtp(
    hist: Tensor,
    hist_mask: Tensor,
    node_slots: Tensor,
    fut: Tensor,
    fut_mask: Tensor,
    rows: Tensor | None = None,
) -> MtpBatch:
    r"""One :class:`MtpBatch` from position-major sample tensors, with no loop over samples.

    Shapes:
        - **input:** ``hist`` :math:`(B, N, T_h, 2)`, ``hist_mask`` :math:`(B, N)`,
          ``node_slots`` :math:`(B, 9, 8)`, ``fut`` :math:`(B, 8, T_f, 2)`, ``fut_mask``
          :math:`(B, 8)`
        - **output:** a :class:`MtpBatch` whose ``x`` is ``hist[hist_mask]`` and ``y`` is
          ``fut[fut_mask]``
    """
    edge_index, ptr = mtp_edge_index(node_slots, hist_mask)
    b = hist.shape[0]
    samples = torch.arange(b, device=hist.device)
    batch = torch.repeat_interleave(samples, ptr[1:] - ptr[:-1])
    local = torch.cumsum(hist_mask.long(), dim=1) - 1
    # a target position p (1-8) is node p of its sample
    target_sample, target_slot = torch.nonzero(fut_mask, as_tuple=True)
    target_position = target_slot + 1
    target_index = local[target_sample, target_position] + ptr[target_sample]
    return MtpBatch(
        x=hist[hist_mask],
        edge_index=edge_index,
        batch=batch,
        ptr=ptr,
        target_index=target_index,
        y=fut[fut_mask],
        target_sample=target_sample,
        target_position=target_position,
        rows=rows,
    )
