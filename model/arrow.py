"""Parquet columns to numpy/torch in one buffer per column: the readers every task shares."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from model.errors import ModelError

#: The split names a shard may hold.
SPLITS = ("train", "val", "test")


def read_table(path: Path, columns: Sequence[str]) -> Any:
    """The ``columns`` of one Parquet file that it has (a ModelError naming it when unreadable)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        names = pq.read_schema(path).names
        return pq.read_table(path, columns=[c for c in columns if c in names])
    except (OSError, pa.ArrowException) as exc:
        raise ModelError(f"{path}: cannot read as Parquet ({exc})") from None


def column_values(table: Any, name: str, dtype: Any) -> Any:
    """Column ``name`` as one writable numpy array, fixed-size lists flattened."""
    import numpy as np
    import pyarrow as pa

    # one buffer per column; flatten() honours slice offsets; the copy makes it writable
    # (arrow memory is read-only), once per column, never once per sample
    column = table.column(name).combine_chunks()
    if pa.types.is_fixed_size_list(column.type):
        column = column.flatten()
    return np.array(column.to_numpy(zero_copy_only=False), dtype=dtype, copy=True)


def column_tensor(table: Any, name: str, dtype: Any, *shape: int) -> Tensor:
    """Column ``name`` as a tensor of shape ``(rows, *shape)``."""
    return torch.from_numpy(column_values(table, name, dtype).reshape(table.num_rows, *shape))


def column_codes(table: Any, name: str) -> tuple[Tensor, tuple[str, ...]]:
    """A string column as int64 codes and the names they index."""
    import numpy as np

    encoded = table.column(name).combine_chunks().dictionary_encode()
    names = tuple(str(v) for v in encoded.dictionary.to_pylist())
    return torch.from_numpy(encoded.indices.to_numpy().astype(np.int64)), names


def recode(codes: Tensor, names: Sequence[str], into: Sequence[str]) -> Tensor:
    """``codes`` into ``names`` re-expressed as codes into ``into`` (which holds every name)."""
    lookup = torch.tensor([list(into).index(n) for n in names], dtype=torch.long)
    return lookup[codes] if codes.numel() else codes


def check_splits(where: Any, names: Sequence[str]) -> None:
    """A ModelError when a ``split`` column holds a value other than train, val, test."""
    unknown = set(names) - set(SPLITS)
    if unknown:
        raise ModelError(
            f"{where}, column split: values {sorted(unknown)} (expected {', '.join(SPLITS)})"
        )
