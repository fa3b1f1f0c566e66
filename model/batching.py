"""The skeleton every task's loader shares: batches over some row numbers of a build.

A loader holds the row numbers it draws from, a batch size, whether to shuffle and the
permutation's generator (set by the core once per epoch: :func:`model.runs.epoch_generator`).
A pass takes one permutation of the rows (:meth:`RowLoader.order`, the place where a run on
several processes would take its own share) and cuts it into batches of ``batch_size``
rows; a subclass says how its rows make a batch (:meth:`RowLoader.collate`). A loader that
reads its rows otherwise (chunk by chunk) overrides :meth:`RowLoader.__iter__`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator
from typing import Any

import torch
from torch import Tensor

from model.errors import ModelError


class RowLoader(ABC):
    r"""Batches over the row numbers ``index`` of a build.

    Args:
        index (Tensor): Row numbers to draw from (e.g. ``data.split_index("train")``).
        batch_size (int): Samples per batch (at least 1).
        shuffle (bool, optional): A fresh permutation each pass. (default: :obj:`False`)
        generator (torch.Generator, optional): The permutation's generator, for
            reproducible shuffling. (default: :obj:`None`)
        drop_last (bool, optional): Skip the last, smaller batch. (default: :obj:`False`)
    """

    def __init__(
        self,
        index: Tensor,
        batch_size: int,
        shuffle: bool = False,
        generator: torch.Generator | None = None,
        drop_last: bool = False,
    ) -> None:
        if batch_size < 1:
            raise ModelError(f"batch size must be at least 1, got {batch_size}")
        self.index = index.to(torch.long)
        self.batch_size = batch_size
        self.shuffle = shuffle
        self.generator = generator
        self.drop_last = drop_last

    @property
    def num_samples(self) -> int:
        """Samples per pass."""
        if self.drop_last:
            return len(self) * self.batch_size
        return int(self.index.numel())

    def __len__(self) -> int:
        n = int(self.index.numel())
        return n // self.batch_size if self.drop_last else -(-n // self.batch_size)

    def order(self) -> Tensor:
        """The rows of one pass: ``index``, permuted by ``generator`` when shuffling."""
        if self.shuffle:
            return self.index[torch.randperm(self.index.numel(), generator=self.generator)]
        return self.index

    def __iter__(self) -> Iterator[Any]:
        order = self.order()
        for b in range(len(self)):
            yield self.collate(order[b * self.batch_size : (b + 1) * self.batch_size])

    @abstractmethod
    def collate(self, rows: Tensor) -> Any:
        """The batch of the samples at row numbers ``rows``."""

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}({self.index.numel()}, batch_size={self.batch_size})"
