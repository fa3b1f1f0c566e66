"""The released code's per-item loader, ported: ``ngsimDataset`` and its ``collate_fn``.

``__getitem__`` is the row-at-a-time port of tests/cslstm_loader_port.py (what the released
``ngsimDataset.__getitem__`` does with one row of the exported ``.mat``); ``collate`` is the
released ``collate_fn``: a Python loop over the samples and their 39 grid cells filling
``hist`` (16, B, 2), ``nbrs`` (16, N, 2), ``mask`` (B, 3, 13, 64) byte, ``lat_enc`` (B, 3),
``lon_enc`` (B, 2), ``fut`` (25, B, 2) and ``op_mask`` (25, B, 2). It is driven by a
``torch.utils.data.DataLoader`` with worker processes, as the released ``train.py`` drives it.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import scipy.io
import torch
from torch.utils.data import Dataset

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from tests.support.cslstm_loader_port import D_S, T_F, T_H, MatSplit  # noqa: E402

#: The released defaults: encoder size and the (cells, lanes) grid.
ENC_SIZE = 64
GRID_SIZE = (13, 3)


class NgsimDatasetPort(Dataset):
    """One exported split (``TrainSet.mat``...), item by item, as the released code reads it."""

    def __init__(self, mat_file: str | Path) -> None:
        self.split = MatSplit(scipy.io.loadmat(str(mat_file)))

    def __len__(self) -> int:
        return len(self.split.D)

    def __getitem__(self, idx: int) -> tuple:
        return self.split.item(idx)

    @staticmethod
    def collate(samples: list[tuple]) -> tuple[torch.Tensor, ...]:
        """The released ``collate_fn``: the batch tensors in its layout (time first)."""
        nbr_batch_size = sum(sum(len(n) != 0 for n in nbrs) for _, _, nbrs, _, _ in samples)
        maxlen = T_H // D_S + 1
        nbrs_batch = torch.zeros(maxlen, nbr_batch_size, 2)
        mask_batch = torch.zeros(len(samples), GRID_SIZE[1], GRID_SIZE[0], ENC_SIZE).byte()
        hist_batch = torch.zeros(maxlen, len(samples), 2)
        fut_batch = torch.zeros(T_F // D_S, len(samples), 2)
        op_mask_batch = torch.zeros(T_F // D_S, len(samples), 2)
        lat_enc_batch = torch.zeros(len(samples), 3)
        lon_enc_batch = torch.zeros(len(samples), 2)
        count = 0
        for sample_id, (hist, fut, nbrs, lat_enc, lon_enc) in enumerate(samples):
            hist_batch[0 : len(hist), sample_id, 0] = torch.from_numpy(hist[:, 0])
            hist_batch[0 : len(hist), sample_id, 1] = torch.from_numpy(hist[:, 1])
            fut_batch[0 : len(fut), sample_id, 0] = torch.from_numpy(fut[:, 0])
            fut_batch[0 : len(fut), sample_id, 1] = torch.from_numpy(fut[:, 1])
            op_mask_batch[0 : len(fut), sample_id, :] = 1
            lat_enc_batch[sample_id, :] = torch.from_numpy(lat_enc)
            lon_enc_batch[sample_id, :] = torch.from_numpy(lon_enc)
            for cell, nbr in enumerate(nbrs):
                if len(nbr) != 0:
                    nbrs_batch[0 : len(nbr), count, 0] = torch.from_numpy(nbr[:, 0])
                    nbrs_batch[0 : len(nbr), count, 1] = torch.from_numpy(nbr[:, 1])
                    lane, ahead = cell // GRID_SIZE[0], cell % GRID_SIZE[0]
                    mask_batch[sample_id, lane, ahead, :] = torch.ones(ENC_SIZE).byte()
                    count += 1
        return (
            hist_batch,
            nbrs_batch,
            mask_batch,
            lat_enc_batch,
            lon_enc_batch,
            fut_batch,
            op_mask_batch,
        )


def native_tensors(batch: object) -> tuple[torch.Tensor, ...]:
    """A :class:`model.cslstm.data.CslstmBatch` in the released layout (as :meth:`collate`)."""
    hist = torch.from_numpy(np.ascontiguousarray(batch.hist.transpose(1, 0, 2)))
    nbrs = torch.from_numpy(np.ascontiguousarray(batch.nbrs[batch.nbrs_mask].transpose(1, 0, 2)))
    cells = torch.from_numpy(batch.social_mask())
    mask = cells[..., None].expand(*cells.shape, ENC_SIZE).to(torch.uint8)
    fut = torch.from_numpy(np.ascontiguousarray(batch.fut.transpose(1, 0, 2)))
    op = torch.from_numpy(batch.op_mask.T.astype(np.float32))[..., None].expand(-1, -1, 2)
    return (
        hist,
        nbrs,
        mask,
        torch.from_numpy(batch.lat_enc),
        torch.from_numpy(batch.lon_enc),
        fut,
        op.contiguous(),
    )
