"""Star graphs of CS-LSTM rows: the target and its non-empty grid neighbours (docs/cslstm.md §8)."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from model.cslstm.data import CslstmBatch
from model.graph import StarBatch, collate_star_graphs


@dataclass(frozen=True)
class MaskedStarBatch(StarBatch):
    """A :class:`StarBatch` whose futures may be shorter than 5 s: ``y_mask`` marks the steps."""

    y_mask: Tensor | None = None  # type: ignore[assignment]


def star_batch(rows: CslstmBatch, build_rows: Tensor) -> MaskedStarBatch:
    """Node 0 the target's history, then each non-empty neighbour's; futures with op_mask."""
    hist = torch.from_numpy(rows.hist[:, None])
    nbrs = torch.from_numpy(rows.nbrs)
    mask = torch.from_numpy(rows.nbrs_mask)
    target_mask = torch.ones(mask.shape[0], 1, dtype=torch.bool)
    star = collate_star_graphs(
        torch.cat([hist, nbrs], dim=1),
        torch.cat([target_mask, mask], dim=1),
        torch.from_numpy(rows.fut),
        rows=build_rows,
    )
    return MaskedStarBatch(**vars(star) | {"y_mask": torch.from_numpy(rows.op_mask)})
