r"""The STP samples of a build as a ``torch_geometric.data.Dataset``, for your own PyG models.

Each item is one ``torch_geometric.data.Data`` star graph, so a stock
``torch_geometric.loader.DataLoader`` batches them; the project's own training uses the
faster whole-tensor :class:`model.stp.data.StarGraphLoader`, which lays batches out the same
way.
"""

from __future__ import annotations

from typing import Any

import torch
from torch_geometric.data import Data, Dataset

from model.errors import ModelError
from model.graph import star_edge_index
from model.stp.data import StarGraphShards
from model.typing import StrPath


class StpDataset(Dataset):
    r"""The STP samples of an ``ngsim build`` folder (one split, or all), one ``Data`` each.

    An item holds, for a sample with ``n`` present slots (the target first):

    - ``x`` :math:`(n, T_h, 2)` the slots' histories, ft, relative to the target at ``t``;
    - ``edge_index`` :math:`(2, 2n - 1)` the star graph (``0 -> 0``, ``j -> 0``, ``0 -> j``);
    - ``y`` :math:`(1, T_f, 2)` the target's future (batches to :math:`(B, T_f, 2)`);
    - ``slot`` :math:`(n,)` each node's slot (0 the target, 1-8 the neighbours, selection §3) and
      ``vehicle_id`` :math:`(n,)` its vehicle;
    - the sample's key: ``segment`` (str), ``target_id`` and ``frame`` (:math:`(1,)` each),
      and ``row``, its row number in the build.

    Args:
        root (str or Path): The build folder.
        split (str, optional): ``train``, ``val`` or ``test``; :obj:`None` for every sample.
            (default: :obj:`None`)
        transform (callable, optional): Applied to each ``Data`` on access.
            (default: :obj:`None`)
    """

    def __init__(self, root: StrPath, split: str | None = None, transform: Any = None) -> None:
        # no raw/processed folders: the shards are read as they are and the build stays read-only
        super().__init__(None, transform)
        self.build_root = root
        self.shards = StarGraphShards(root)
        data = self.shards.data
        if split is None:
            self.rows = torch.arange(data.num_samples)
        else:
            if split not in ("train", "val", "test"):
                raise ModelError(f"split {split!r}: expected train, val or test")
            self.rows = data.split_index(split)
        self.split = split

    def len(self) -> int:
        """Samples in the dataset."""
        return int(self.rows.numel())

    def get(self, idx: int) -> Data:
        """Sample ``idx`` of the dataset as a star graph."""
        d = self.shards.data
        row = int(self.rows[idx])
        mask = d.hist_mask[row]
        edge_index, _ = star_edge_index(mask.unsqueeze(0))
        slot = torch.nonzero(mask).flatten()
        # clone: a view would carry (and torch.save would write) the whole build's storage
        return Data(
            x=d.hist[row, mask].clone(),
            edge_index=edge_index,
            y=d.fut[row].unsqueeze(0).clone(),
            slot=slot,
            vehicle_id=d.slot_ids[row, slot].long(),
            segment=d.segment_names[int(d.segment[row])],
            target_id=d.target_id[row : row + 1].long(),
            frame=d.frame[row : row + 1].long(),
            row=torch.tensor([row]),
        )

    def __repr__(self) -> str:
        split = "" if self.split is None else f", split={self.split!r}"
        return f"{self.__class__.__name__}({len(self)}{split})"
