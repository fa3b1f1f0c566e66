"""Helpers every task's dataclasses of tensors share: splits, row selection, devices."""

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
