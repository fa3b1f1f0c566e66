"""Helpers every task's dataclasses of tensors share (splits, row selection, devices) and
their bases, :class:`TensorRows` and :class:`SplitRows`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import fields, replace
from typing import Any, TypeVar

import torch
from torch import Tensor

T = TypeVar("T")


def split_rows(split: Tensor, split_names: Sequence[str], name: str) -> Tensor:
    """Row numbers (int64) whose ``split`` code is that of ``name``, in order (none if absent)."""
    if name not in split_names:
        return torch.empty(0, dtype=torch.long)
    return torch.nonzero(split == list(split_names).index(name)).flatten()


def select_rows(obj: T, index: Tensor) -> T:
    """The dataclass ``obj`` with every tensor field gathered at ``index`` (dim 0)."""
    changes: dict[str, Any] = {}
    for f in fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        if isinstance(value, Tensor):
            changes[f.name] = value[index]
    return replace(obj, **changes)  # type: ignore[type-var]


def concat_rows(a: T, b: T) -> T:
    """The dataclass ``a`` with each tensor field followed by ``b``'s (dim 0)."""
    changes: dict[str, Any] = {}
    for f in fields(a):  # type: ignore[arg-type]
        value = getattr(a, f.name)
        if isinstance(value, Tensor):
            changes[f.name] = torch.cat([value, getattr(b, f.name)])
    return replace(a, **changes)  # type: ignore[type-var]


def move_to(obj: T, device: torch.device | str, non_blocking: bool = False) -> T:
    """The dataclass ``obj`` with every tensor field on ``device``."""
    moved: dict[str, Any] = {}
    for f in fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        if isinstance(value, Tensor):
            moved[f.name] = value.to(device, non_blocking=non_blocking)
    return replace(obj, **moved)  # type: ignore[type-var]


class TensorRows:
    """The base of every dataclass of tensors whose fields hold one row per sample on dim 0.

    It gives the row selection and device moves every such dataclass needs; a subclass is a
    frozen ``@dataclass`` and may hold fields that are not tensors (names, step lengths),
    which these keep as they are.
    """

    def select(self: T, index: Tensor) -> T:
        """The same dataclass with every tensor field gathered at ``index`` (dim 0)."""
        return select_rows(self, index)

    def concat(self: T, other: T) -> T:
        """The same dataclass with each tensor field followed by ``other``'s (dim 0)."""
        return concat_rows(self, other)

    def to(self: T, device: torch.device | str, non_blocking: bool = False) -> T:
        """The same dataclass with every tensor field on ``device``."""
        return move_to(self, device, non_blocking)


class SplitRows(TensorRows):
    """A :class:`TensorRows` of samples with a ``split`` code per row into ``split_names``."""

    split: Tensor
    split_names: tuple[str, ...]

    def split_index(self, name: str) -> Tensor:
        """Row numbers (int64) of the samples whose ``split`` is ``name``, in shard order."""
        return split_rows(self.split, self.split_names, name)
