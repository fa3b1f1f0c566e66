r"""Loading ``ngsim build --task mtp`` shards (docs/mtp.md, "Arrays") straight into tensors.

As :mod:`model.stp.data` does for STP: each fixed-size list column goes pyarrow -> numpy ->
torch as one array, with no Python object per sample (:mod:`model.mtp.build` reads, checked
by :mod:`model.mtp.checks`, into :class:`model.mtp.tensors.MtpTensors`); here
:class:`MtpLoader` cuts whole-build tensors into batches of graphs
(:func:`model.mtp.graph.collate_mtp`) and :class:`MtpChunkLoader` does so chunk by chunk.
The names of those modules stay importable from this one.
"""

from __future__ import annotations

from collections.abc import Iterator

import torch
from torch import Tensor

from model.batching import RowLoader
from model.mtp.build import MtpBuild, MtpShards, is_mtp_build, read_mtp_manifest
from model.mtp.graph import MtpBatch, collate_mtp
from model.mtp.tensors import (
    NUM_CENTRES,
    NUM_SLOTS,
    NUM_TARGETS,
    ROLE_EGO,
    ROLE_EMPTY,
    ROLE_SURROUNDING,
    ROLE_TARGET,
    MtpTensors,
)

__all__ = [
    "CHUNK_ROWS",
    "NUM_CENTRES",
    "NUM_SLOTS",
    "NUM_TARGETS",
    "ROLE_EGO",
    "ROLE_EMPTY",
    "ROLE_SURROUNDING",
    "ROLE_TARGET",
    "MtpBuild",
    "MtpChunkLoader",
    "MtpLoader",
    "MtpShards",
    "MtpTensors",
    "is_mtp_build",
    "read_mtp_manifest",
]

#: Samples :class:`MtpChunkLoader` reads at once by default (two 8,192-row row groups
#: of ``ngsim build`` are about 80 MB of arrays).
CHUNK_ROWS = 32_768


def _collate(d: MtpTensors, rows: Tensor, k: Tensor | slice | None = None) -> MtpBatch:
    """The batch of the samples ``k`` of ``d`` (all when :obj:`None`), labelled ``rows``."""
    k = slice(None) if k is None else k
    return collate_mtp(d.hist[k], d.hist_mask[k], d.node_slots[k], d.fut[k], d.fut_mask[k], rows)


class MtpLoader(RowLoader):
    r"""Batches of MTP graphs over some samples of in-memory tensors, one gather each.

    Args:
        data (MtpTensors): The samples.
        index (Tensor): Row numbers of ``data`` to draw from.
        batch_size (int): Samples (egos) per batch.
        shuffle (bool, optional): A fresh permutation each pass. (default: :obj:`False`)
        generator (torch.Generator, optional): The permutation's generator.
            (default: :obj:`None`)
    """

    def __init__(
        self,
        data: MtpTensors,
        index: Tensor,
        batch_size: int,
        shuffle: bool = False,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__(index, batch_size, shuffle, generator)
        self.data = data

    def collate(self, rows: Tensor) -> MtpBatch:
        """The MTP graphs of the samples at ``rows``."""
        return _collate(self.data, rows, rows)


class MtpChunkLoader(RowLoader):
    r"""Batches of MTP graphs read from the shards chunk by chunk (:class:`MtpBuild`).

    A pass reads the row groups that hold ``index`` a few at a time (about ``chunk_rows``
    samples), so memory holds one chunk. Shuffled, the row groups come in a random order
    and the samples of each chunk in a random order (both from ``generator``); a batch
    never waits for a row group outside its chunk. Unshuffled, the batches are those of
    :class:`MtpLoader` over the same ``index`` in shard order.

    Args:
        build (MtpBuild): The build.
        index (Tensor): Row numbers to draw from.
        batch_size (int): Samples (egos) per batch.
        shuffle (bool, optional): Random row-group and sample order. (default: :obj:`False`)
        generator (torch.Generator, optional): Their generator. (default: :obj:`None`)
        chunk_rows (int, optional): Samples read at once, at least one row group.
            (default: :data:`CHUNK_ROWS`)
    """

    def __init__(
        self,
        build: MtpBuild,
        index: Tensor,
        batch_size: int,
        shuffle: bool = False,
        generator: torch.Generator | None = None,
        chunk_rows: int | None = None,
    ) -> None:
        # shard order, so that the rows of a row group are consecutive
        super().__init__(torch.sort(index.to(torch.long)).values, batch_size, shuffle, generator)
        self.build = build
        self.chunk_rows = CHUNK_ROWS if chunk_rows is None else chunk_rows

    def collate(self, rows: Tensor) -> MtpBatch:
        """The MTP graphs of the samples at ``rows`` (read from their row groups)."""
        return _collate(self.build.read(rows), rows)

    def _chunks(self) -> Iterator[Tensor]:
        """Row numbers of each chunk, in the order they are read."""
        group_of = self.build.row_groups_of(self.index)
        groups, counts = torch.unique_consecutive(group_of, return_counts=True)
        starts = torch.cumsum(counts, 0) - counts
        order = torch.arange(groups.numel())
        if self.shuffle:
            order = order[torch.randperm(groups.numel(), generator=self.generator)]
        chunk: list[Tensor] = []
        size = 0
        for g in order.tolist():
            chunk.append(self.index[starts[g] : starts[g] + counts[g]])
            size += int(counts[g])
            if size >= self.chunk_rows:
                yield torch.cat(chunk)
                chunk, size = [], 0
        if chunk:
            yield torch.cat(chunk)

    def __iter__(self) -> Iterator[MtpBatch]:
        left: MtpTensors | None = None
        left_rows = torch.empty(0, dtype=torch.long)
        for rows in self._chunks():
            if self.shuffle:
                rows = rows[torch.randperm(rows.numel(), generator=self.generator)]
            part = self.build.read(rows)
            if left is not None and left.num_samples:
                part = left.concat(part)
                rows = torch.cat([left_rows, rows])
            full = rows.numel() // self.batch_size * self.batch_size
            for k in range(0, full, self.batch_size):
                yield _collate(part, rows[k : k + self.batch_size], slice(k, k + self.batch_size))
            left = part.select(torch.arange(full, rows.numel()))
            left_rows = rows[full:]
        if left is not None and left.num_samples:
            yield _collate(left, left_rows)

    def __repr__(self) -> str:
        return (
            f"{self.__class__.__name__}({self.index.numel()}, batch_size={self.batch_size}, "
            f"chunk_rows={self.chunk_rows})"
        )
