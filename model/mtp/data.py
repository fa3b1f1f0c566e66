r"""Loading ``ngsim build --task mtp`` shards (docs/mtp.md, "Arrays") straight into tensors.

As :mod:`model.stp.data` does for STP: each fixed-size list column goes pyarrow -> numpy ->
torch as one array, with no Python object per sample; :class:`MtpLoader` cuts the
whole-build tensors into batches of graphs (:func:`model.mtp.graph.collate_mtp`).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from model.arrow import check_splits, column_codes, column_tensor, read_table
from model.errors import ModelError
from model.mtp.graph import MtpBatch, collate_mtp
from model.shards import (
    check_points,
    check_task,
    manifest_task,
    read_manifest,
    shard_files,
    step_seconds,
)
from model.typing import StrPath

#: Target positions 1-8 (the ego's slots) and the rows of ``node_slots`` (the ego, then them).
NUM_TARGETS = 8
NUM_CENTRES = 1 + NUM_TARGETS
NUM_SLOTS = 8
#: ``node_role`` codes.
ROLE_EGO, ROLE_TARGET, ROLE_SURROUNDING, ROLE_EMPTY = 0, 1, 2, -1

_REQUIRED = (
    "segment",
    "ego_id",
    "frame",
    "split",
    "node_ids",
    "hist",
    "hist_mask",
    "fut",
    "fut_mask",
    "node_slots",
)
_OPTIONAL = ("node_role", "origin", "node_lane", "node_size")


@dataclass(frozen=True)
class MtpTensors:
    r"""All MTP samples of a build as tensors, in shard order.

    Shapes (``B`` samples, ``N`` nodes, ``T_h`` history and ``T_f`` future points):
        - ``hist`` :math:`(B, N, T_h, 2)` float32, ft, relative to the ego at ``t``
        - ``hist_mask`` :math:`(B, N)` bool; ``node_ids`` :math:`(B, N)` int32
        - ``fut`` :math:`(B, 8, T_f, 2)` float32, ft; ``fut_mask`` :math:`(B, 8)` bool
        - ``node_slots`` :math:`(B, 9, 8)` int8, node index or -1
        - ``origin`` :math:`(B, 2)` float64; ``node_lane`` :math:`(B, N)`;
          ``node_size`` :math:`(B, N, 2)`; ``node_role`` :math:`(B, N)`
        - ``ego_id``, ``frame`` :math:`(B,)`; ``segment``, ``split`` :math:`(B,)` int64 codes
    """

    hist: Tensor
    hist_mask: Tensor
    fut: Tensor
    fut_mask: Tensor
    node_slots: Tensor
    node_ids: Tensor
    ego_id: Tensor
    frame: Tensor
    segment: Tensor
    segment_names: tuple[str, ...]
    split: Tensor
    split_names: tuple[str, ...]
    history_step_s: float
    future_step_s: float
    node_role: Tensor | None = None
    origin: Tensor | None = None
    node_lane: Tensor | None = None
    node_size: Tensor | None = None

    @property
    def num_samples(self) -> int:
        """Number of samples ``B``."""
        return int(self.hist.shape[0])

    @property
    def num_nodes(self) -> int:
        """Node positions per sample ``N`` (33 by default)."""
        return int(self.hist.shape[1])

    @property
    def history_points(self) -> int:
        """Number of history points ``T_h``."""
        return int(self.hist.shape[2])

    @property
    def future_points(self) -> int:
        """Number of future points ``T_f``."""
        return int(self.fut.shape[2])

    def split_index(self, name: str) -> Tensor:
        """Row numbers (int64) of the samples whose ``split`` is ``name``, in shard order."""
        if name not in self.split_names:
            return torch.empty(0, dtype=torch.long)
        return torch.nonzero(self.split == self.split_names.index(name)).flatten()

    def num_targets(self, index: Tensor) -> int:
        """Present targets over the samples at ``index``."""
        return int(self.fut_mask[index].sum())

    def select(self, index: Tensor) -> MtpTensors:
        """The samples at ``index`` (a 1-d int64 tensor), every per-sample tensor gathered."""
        changes: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, Tensor):
                changes[f.name] = value[index]
        return replace(self, **changes)


def is_mtp_build(data_dir: StrPath) -> bool:
    """True when ``data_dir/manifest.json`` says ``"task": "mtp"`` (False if unreadable)."""
    try:
        return manifest_task(read_manifest(data_dir)) == "mtp"
    except ModelError:
        return False


def read_mtp_manifest(root: StrPath) -> dict[str, Any]:
    """The parsed ``manifest.json`` of an MTP build folder (ModelError otherwise)."""
    manifest = read_manifest(root)
    check_task(root, manifest, "mtp", "a build made with `ngsim build --task mtp`")
    return manifest


def _check_columns(path: Path, schema: Any, pa: Any) -> tuple[int, int, int]:
    """(N, T_h, T_f) from the schema; a ModelError naming file and column when it is off."""
    for name in _REQUIRED:
        if name not in schema.names:
            raise ModelError(f"{path}: column {name} is missing (docs/mtp.md, Arrays)")
    for name in (*_REQUIRED[4:], *_OPTIONAL):
        if name in schema.names and not pa.types.is_fixed_size_list(schema.field(name).type):
            raise ModelError(
                f"{path}, column {name}: expected a fixed-size list, got {schema.field(name).type}"
            )
    n = schema.field("node_ids").type.list_size
    hist_width = schema.field("hist").type.list_size
    fut_width = schema.field("fut").type.list_size
    if hist_width % (2 * n) or fut_width % (2 * NUM_TARGETS):
        raise ModelError(
            f"{path}, column hist/fut: {hist_width}/{fut_width} values is not nodes ({n}) x "
            f"points x 2 / {NUM_TARGETS} targets x points x 2"
        )
    widths = {
        "hist_mask": n,
        "fut_mask": NUM_TARGETS,
        "node_slots": NUM_CENTRES * NUM_SLOTS,
        "node_role": n,
        "node_lane": n,
        "node_size": 2 * n,
        "origin": 2,
    }
    for name, width in widths.items():
        if name in schema.names and schema.field(name).type.list_size != width:
            raise ModelError(
                f"{path}, column {name}: {schema.field(name).type.list_size} values per row, "
                f"expected {width}"
            )
    return n, hist_width // (2 * n), fut_width // (2 * NUM_TARGETS)


def _check_values(root: Path, data: MtpTensors) -> None:
    """The invariants the graph and the loss rely on, row numbers named when broken."""

    def fail(column: str, bad: Tensor, what: str) -> None:
        rows = torch.nonzero(bad).flatten()
        if rows.numel():
            raise ModelError(f"{root}, column {column}: row {int(rows[0])} {what}")

    if data.num_samples == 0:
        return
    fail("hist_mask", ~data.hist_mask[:, 0], "has no ego (node 0)")
    fail(
        "fut_mask",
        (data.fut_mask != data.hist_mask[:, 1:NUM_CENTRES]).any(1),
        "differs from hist_mask of nodes 1-8 (a target needs its history)",
    )
    fail("fut_mask", ~data.fut_mask.any(1), "has no target")
    slots = data.node_slots.long()
    fail("node_slots", ((slots < -1) | (slots >= data.num_nodes)).flatten(1).any(1), "out of range")
    points_at = torch.gather(data.hist_mask, 1, slots.clamp(min=0).flatten(1)).view_as(slots)
    fail("node_slots", ((slots >= 0) & ~points_at).flatten(1).any(1), "names an empty node")


class MtpShards:
    r"""The MTP samples of one ``ngsim build --task mtp`` folder, as whole tensors.

    Args:
        root (str or Path): The build folder (``manifest.json``, ``part-NNNNN.parquet``).
    """

    def __init__(self, root: StrPath) -> None:
        self.root = Path(root)
        self.manifest = read_mtp_manifest(self.root)
        self.data = self.process()

    @property
    def raw_paths(self) -> list[Path]:
        """The shard files, in order (:func:`model.shards.shard_files`)."""
        return shard_files(self.root)

    def process(self) -> MtpTensors:
        """Read every shard into one :class:`MtpTensors`."""
        import numpy as np
        import pyarrow as pa

        tables, shape = [], None
        for path in self.raw_paths:
            table = read_table(path, (*_REQUIRED, *_OPTIONAL))
            this = _check_columns(path, table.schema, pa)
            if shape is not None and this != shape:
                raise ModelError(f"{path}: (nodes, history, future) {this}, earlier {shape}")
            shape = this
            tables.append(table)
        try:
            table = pa.concat_tables(tables)
        except pa.ArrowInvalid as exc:
            raise ModelError(f"{self.root}: shards disagree on their schema ({exc})") from None
        assert shape is not None
        nodes, t_h, t_f = shape
        check_points(self.root, self.manifest, t_h, t_f)
        history_step_s, future_step_s = step_seconds(self.manifest)

        def tensor(name: str, dtype: Any, *shape: int) -> Tensor:
            return column_tensor(table, name, dtype, *shape)

        segment, segment_names = column_codes(table, "segment")
        split, split_names = column_codes(table, "split")
        check_splits(self.root, split_names)
        names = table.schema.names
        optional: dict[str, Tensor] = {}
        if "node_role" in names:
            optional["node_role"] = tensor("node_role", np.int8, nodes)
        if "origin" in names:
            optional["origin"] = tensor("origin", np.float64, 2)
        if "node_lane" in names:
            optional["node_lane"] = tensor("node_lane", np.int8, nodes)
        if "node_size" in names:
            optional["node_size"] = tensor("node_size", np.float32, nodes, 2)
        data = MtpTensors(
            hist=tensor("hist", np.float32, nodes, t_h, 2),
            hist_mask=tensor("hist_mask", np.bool_, nodes),
            fut=tensor("fut", np.float32, NUM_TARGETS, t_f, 2),
            fut_mask=tensor("fut_mask", np.bool_, NUM_TARGETS),
            node_slots=tensor("node_slots", np.int8, NUM_CENTRES, NUM_SLOTS),
            node_ids=tensor("node_ids", np.int32, nodes),
            ego_id=tensor("ego_id", np.int32),
            frame=tensor("frame", np.int32),
            segment=segment,
            segment_names=segment_names,
            split=split,
            split_names=split_names,
            history_step_s=history_step_s,
            future_step_s=future_step_s,
            **optional,
        )
        _check_values(self.root, data)
        return data

    def __len__(self) -> int:
        return self.data.num_samples

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}({len(self)})"


class MtpLoader:
    r"""Batches of MTP graphs over some samples of a build, one vectorised gather each.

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
        if batch_size < 1:
            raise ModelError(f"batch size must be at least 1, got {batch_size}")
        self.data = data
        self.index = index.to(torch.long)
        self.batch_size = batch_size
        self.shuffle = shuffle
        self.generator = generator

    @property
    def num_samples(self) -> int:
        """Samples per pass."""
        return int(self.index.numel())

    def __len__(self) -> int:
        return -(-int(self.index.numel()) // self.batch_size)

    def __iter__(self) -> Iterator[MtpBatch]:
        order = self.index
        if self.shuffle:
            order = order[torch.randperm(order.numel(), generator=self.generator)]
        d = self.data
        for k in range(len(self)):
            rows = order[k * self.batch_size : (k + 1) * self.batch_size]
            yield collate_mtp(
                d.hist[rows],
                d.hist_mask[rows],
                d.node_slots[rows],
                d.fut[rows],
                d.fut_mask[rows],
                rows,
            )

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}({self.index.numel()}, batch_size={self.batch_size})"
