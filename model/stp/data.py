r"""Loading STP ``ngsim build`` shards (docs/selection.md §5) straight into tensors.

Each fixed-size list column goes pyarrow -> numpy -> torch as one array: there is no
Python object per sample. :class:`StarGraphShards` follows the shape of a PyG dataset
(``raw_file_names``, ``processed_file_names``, ``process()``, ``pre_transform``) but keeps
whole-split tensors; :class:`StarGraphLoader` cuts them into batches of star graphs
(:func:`model.graph.collate_star_graphs`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from model.arrow import check_splits, column_codes, column_values, read_table
from model.batching import RowLoader
from model.errors import ModelError
from model.graph import StarBatch, collate_star_graphs
from model.shards import check_points, check_task, read_manifest, shard_files, step_seconds
from model.tensors import SplitRows
from model.typing import StrPath

# column -> (element type name as pyarrow prints it, width in units of the slot count or None)
_REQUIRED = ("segment", "target_id", "frame", "split", "slot_ids", "hist", "hist_mask", "fut")
_OPTIONAL = ("lc_frame", "lc_direction", "origin", "slot_lane", "slot_size")


@dataclass(frozen=True)
class ShardTensors(SplitRows):
    r"""All samples of a build as tensors, in shard order.

    Shapes (``N`` samples, ``S`` slots, ``T_h`` history and ``T_f`` future points):
        - ``hist`` :math:`(N, S, T_h, 2)` float32, ft, relative to the target at ``t``
        - ``hist_mask`` :math:`(N, S)` bool
        - ``fut`` :math:`(N, T_f, 2)` float32, ft
        - ``slot_ids``, ``slot_lane`` :math:`(N, S)`; ``slot_size`` :math:`(N, S, 2)`
        - ``origin`` :math:`(N, 2)` float64; ``target_id``, ``frame``, ``lc_frame`` :math:`(N,)`
        - ``segment`` :math:`(N,)` int64 codes into ``segment_names``
        - ``split`` :math:`(N,)` int64 codes into ``split_names``
    """

    hist: Tensor
    hist_mask: Tensor
    fut: Tensor
    slot_ids: Tensor
    target_id: Tensor
    frame: Tensor
    segment: Tensor
    segment_names: tuple[str, ...]
    split: Tensor
    split_names: tuple[str, ...]
    history_step_s: float
    future_step_s: float
    lc_frame: Tensor | None = None
    origin: Tensor | None = None
    slot_lane: Tensor | None = None
    slot_size: Tensor | None = None

    @property
    def num_samples(self) -> int:
        """Number of samples ``N``."""
        return int(self.hist.shape[0])

    @property
    def num_slots(self) -> int:
        """Number of neighbour slots ``S``, the target included."""
        return int(self.hist.shape[1])

    @property
    def history_points(self) -> int:
        """Number of history points ``T_h``."""
        return int(self.hist.shape[2])

    @property
    def future_points(self) -> int:
        """Number of future points ``T_f``."""
        return int(self.fut.shape[1])


class StarGraphShards:
    r"""The STP samples of one ``ngsim build`` folder, as whole tensors.

    A sample is a star graph (docs/selection.md §3, Graph): nodes are the non-empty slots,
    target first, each with its :math:`(T_h, 2)` history; the label is the target's
    :math:`(T_f, 2)` future.

    Args:
        root (str or Path): The build folder (``manifest.json``, ``part-NNNNN.parquet``).
        pre_transform (callable, optional): A function of :class:`ShardTensors` returning
            :class:`ShardTensors`, applied once to the whole build after reading.
            (default: :obj:`None`)
    """

    def __init__(
        self,
        root: StrPath,
        pre_transform: Callable[[ShardTensors], ShardTensors] | None = None,
    ) -> None:
        self.root = Path(root)
        self.pre_transform = pre_transform
        self.manifest = read_manifest(self.root)
        check_task(self.root, self.manifest, "stp", "a build made with `ngsim build`")
        self.data = self.process()

    @property
    def raw_paths(self) -> list[Path]:
        """The shard files, in order (:func:`model.shards.shard_files`)."""
        return shard_files(self.root)

    @property
    def raw_file_names(self) -> list[str]:
        """The shard files' names, in order."""
        return [p.name for p in self.raw_paths]

    @property
    def processed_file_names(self) -> list[str]:
        """Nothing is cached on disk: the shards are already tensor-ready (and stay read-only)."""
        return []

    def process(self) -> ShardTensors:
        """Read every shard into one :class:`ShardTensors`."""
        import numpy as np
        import pyarrow as pa

        tables = []
        paths = self.raw_paths
        for path in paths:
            table = read_table(path, (*_REQUIRED, *_OPTIONAL))
            _check_columns(path, table.schema, pa)
            tables.append(table)
        try:
            table = pa.concat_tables(tables)
        except pa.ArrowInvalid as exc:
            raise ModelError(f"{self.root}: shards disagree on their schema ({exc})") from None

        slots = table.schema.field("slot_ids").type.list_size
        hist_width = table.schema.field("hist").type.list_size
        fut_width = table.schema.field("fut").type.list_size
        if hist_width % (2 * slots) or fut_width % 2:
            raise ModelError(
                f"{paths[0]}, column hist: {hist_width} values is not slots ({slots}) x points x 2"
            )
        t_h, t_f = hist_width // (2 * slots), fut_width // 2
        check_points(self.root, self.manifest, t_h, t_f)
        history_step_s, future_step_s = step_seconds(self.manifest)

        def values(name: str, dtype: Any) -> np.ndarray:
            return column_values(table, name, dtype)

        n = table.num_rows
        segment, segment_names = column_codes(table, "segment")
        split, split_names = column_codes(table, "split")
        check_splits(self.root, split_names)
        optional: dict[str, Tensor] = {}
        if "lc_frame" in table.schema.names:
            optional["lc_frame"] = torch.from_numpy(values("lc_frame", np.int32))
        if "origin" in table.schema.names:
            optional["origin"] = torch.from_numpy(values("origin", np.float64).reshape(n, 2))
        if "slot_lane" in table.schema.names:
            optional["slot_lane"] = torch.from_numpy(values("slot_lane", np.int8).reshape(n, slots))
        if "slot_size" in table.schema.names:
            optional["slot_size"] = torch.from_numpy(
                values("slot_size", np.float32).reshape(n, slots, 2)
            )
        hist_mask = torch.from_numpy(values("hist_mask", np.bool_).reshape(n, slots))
        if n and not bool(hist_mask[:, 0].all()):
            row = int(torch.nonzero(~hist_mask[:, 0])[0])
            raise ModelError(f"{self.root}, column hist_mask: row {row} has no target (slot 0)")
        data = ShardTensors(
            hist=torch.from_numpy(values("hist", np.float32).reshape(n, slots, t_h, 2)),
            hist_mask=hist_mask,
            fut=torch.from_numpy(values("fut", np.float32).reshape(n, t_f, 2)),
            slot_ids=torch.from_numpy(values("slot_ids", np.int32).reshape(n, slots)),
            target_id=torch.from_numpy(values("target_id", np.int32)),
            frame=torch.from_numpy(values("frame", np.int32)),
            segment=segment,
            segment_names=segment_names,
            split=split,
            split_names=split_names,
            history_step_s=history_step_s,
            future_step_s=future_step_s,
            **optional,
        )
        if self.pre_transform is not None:
            data = self.pre_transform(data)
        return data

    def __len__(self) -> int:
        return self.data.num_samples

    def __getitem__(self, idx: int) -> Any:
        """Sample ``idx`` as one ``torch_geometric.data.Data`` (for inspection, not training)."""
        from torch_geometric.data import Data

        batch = collate_star_graphs(
            self.data.hist[idx : idx + 1],
            self.data.hist_mask[idx : idx + 1],
            self.data.fut[idx : idx + 1],
        )
        # clone: a view would carry (and torch.save would write) the whole build's storage
        return Data(x=batch.x, edge_index=batch.edge_index, y=batch.y[0].clone())

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}({len(self)})"


def _check_columns(path: Path, schema: Any, pa: Any) -> None:
    """A ModelError naming the file and column where a docs/selection.md §5 column is missing."""
    for name in _REQUIRED:
        if name not in schema.names:
            raise ModelError(f"{path}: column {name} is missing (docs/selection.md §5)")
    for name in ("slot_ids", "hist", "hist_mask", "fut", "origin", "slot_lane", "slot_size"):
        if name in schema.names and not pa.types.is_fixed_size_list(schema.field(name).type):
            raise ModelError(
                f"{path}, column {name}: expected a fixed-size list, got {schema.field(name).type}"
            )
    slots = schema.field("slot_ids").type.list_size
    widths = {"hist_mask": slots, "slot_lane": slots, "slot_size": 2 * slots, "origin": 2}
    for name, width in widths.items():
        if name in schema.names and schema.field(name).type.list_size != width:
            raise ModelError(
                f"{path}, column {name}: {schema.field(name).type.list_size} values per row, "
                f"expected {width}"
            )


class StarGraphLoader(RowLoader):
    r"""Batches of star graphs over some samples of a build, one vectorised gather each.

    Args:
        data (ShardTensors): The samples.
        index (Tensor): Row numbers of ``data`` to draw from (e.g. ``data.split_index("train")``).
        batch_size (int): Samples per batch.
        shuffle (bool, optional): Draw a fresh permutation each pass. (default: :obj:`False`)
        generator (torch.Generator, optional): The permutation's generator, for
            reproducible shuffling. (default: :obj:`None`)
        drop_last (bool, optional): Skip the last, smaller batch. (default: :obj:`False`)
    """

    def __init__(
        self,
        data: ShardTensors,
        index: Tensor,
        batch_size: int,
        shuffle: bool = False,
        generator: torch.Generator | None = None,
        drop_last: bool = False,
    ) -> None:
        super().__init__(index, batch_size, shuffle, generator, drop_last)
        self.data = data

    def collate(self, rows: Tensor) -> StarBatch:
        """The star graphs of the samples at ``rows``."""
        return collate_star_graphs(
            self.data.hist[rows], self.data.hist_mask[rows], self.data.fut[rows], rows
        )
