r"""Loading ``ngsim build --task mtp`` shards (docs/mtp.md, "Arrays") straight into tensors.

As :mod:`model.stp.data` does for STP: each fixed-size list column goes pyarrow -> numpy ->
torch as one array, with no Python object per sample; :class:`MtpLoader` cuts the
whole-build tensors into batches of graphs (:func:`model.mtp.graph.collate_mtp`).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from model.arrow import check_splits, column_codes, column_tensor, recode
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
from model.tensors import concat_rows, select_rows, split_rows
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
        return split_rows(self.split, self.split_names, name)

    def num_targets(self, index: Tensor) -> int:
        """Present targets over the samples at ``index``."""
        return int(self.fut_mask[index].sum())

    def select(self, index: Tensor) -> MtpTensors:
        """The samples at ``index`` (a 1-d int64 tensor), every per-sample tensor gathered."""
        return select_rows(self, index)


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


def _check_values(
    where: Path, hist_mask: Tensor, fut_mask: Tensor, node_slots: Tensor, first_row: int
) -> None:
    """The invariants the graph and the loss rely on, row numbers (from ``first_row``) named."""

    def fail(column: str, bad: Tensor, what: str) -> None:
        rows = torch.nonzero(bad).flatten()
        if rows.numel():
            raise ModelError(f"{where}, column {column}: row {first_row + int(rows[0])} {what}")

    if hist_mask.shape[0] == 0:
        return
    fail("hist_mask", ~hist_mask[:, 0], "has no ego (node 0)")
    fail(
        "fut_mask",
        (fut_mask != hist_mask[:, 1:NUM_CENTRES]).any(1),
        "differs from hist_mask of nodes 1-8 (a target needs its history)",
    )
    fail("fut_mask", ~fut_mask.any(1), "has no target")
    slots = node_slots.long()
    nodes = hist_mask.shape[1]
    fail("node_slots", ((slots < -1) | (slots >= nodes)).flatten(1).any(1), "out of range")
    points_at = torch.gather(hist_mask, 1, slots.clamp(min=0).flatten(1)).view_as(slots)
    fail("node_slots", ((slots >= 0) & ~points_at).flatten(1).any(1), "names an empty node")


#: The columns :class:`MtpBuild` keeps in memory for every sample (a few bytes each).
_INDEX_COLUMNS = ("segment", "ego_id", "frame", "split", "fut_mask")
#: What it reads at load time to check the invariants, then drops.
_CHECK_COLUMNS = ("hist_mask", "node_slots")


class MtpBuild:
    r"""An MTP build read lazily: a small index in memory, the arrays read by row group.

    Only ``segment``, ``ego_id``, ``frame``, ``split`` and ``fut_mask`` (about 30 bytes a
    sample) stay in memory; :meth:`read` gives the full :class:`MtpTensors` of any rows,
    reading only the row groups that hold them, and :class:`MtpChunkLoader` batches a
    split chunk by chunk. So the memory of training is that of a chunk, not of the build
    (the 981 k-sample 15-minute build holds 5.2 GB of arrays).

    Args:
        root (str or Path): The build folder (``manifest.json`` and the shards).
    """

    def __init__(self, root: StrPath) -> None:
        import numpy as np
        import pyarrow as pa
        import pyarrow.parquet as pq

        self.root = Path(root)
        self.manifest = read_mtp_manifest(self.root)
        self.paths = shard_files(self.root)
        self.history_step_s, self.future_step_s = step_seconds(self.manifest)
        self._files: list[Any] = []
        groups: list[tuple[int, int]] = []
        sizes: list[int] = []
        shape = None
        parts: dict[str, list[Tensor]] = {k: [] for k in ("ego_id", "frame", "fut_mask")}
        codes: dict[str, list[tuple[Tensor, tuple[str, ...]]]] = {"segment": [], "split": []}
        for f, path in enumerate(self.paths):
            try:
                parquet = pq.ParquetFile(path)
                schema = parquet.schema_arrow
            except (OSError, pa.ArrowException) as exc:
                raise ModelError(f"{path}: cannot read as Parquet ({exc})") from None
            this = _check_columns(path, schema, pa)
            if shape is not None and this != shape:
                raise ModelError(f"{path}: (nodes, history, future) {this}, earlier {shape}")
            shape = this
            self._files.append(parquet)
            self.columns = [c for c in (*_REQUIRED, *_OPTIONAL) if c in schema.names]
            for g in range(parquet.num_row_groups):
                table = self._read_group(f, g, (*_INDEX_COLUMNS, *_CHECK_COLUMNS))
                nodes = this[0]
                _check_values(
                    path,
                    column_tensor(table, "hist_mask", np.bool_, nodes),
                    column_tensor(table, "fut_mask", np.bool_, NUM_TARGETS),
                    column_tensor(table, "node_slots", np.int8, NUM_CENTRES, NUM_SLOTS),
                    sum(sizes),
                )
                parts["ego_id"].append(column_tensor(table, "ego_id", np.int32))
                parts["frame"].append(column_tensor(table, "frame", np.int32))
                parts["fut_mask"].append(column_tensor(table, "fut_mask", np.bool_, NUM_TARGETS))
                for name in codes:
                    codes[name].append(column_codes(table, name))
                groups.append((f, g))
                sizes.append(table.num_rows)
        if shape is None:
            raise ModelError(f"{self.root}: no shards")
        self.num_nodes, self.history_points, t_f = shape
        check_points(self.root, self.manifest, self.history_points, t_f)
        self._future_points = t_f
        self._groups = groups
        self._group_starts = torch.tensor([0, *np.cumsum(sizes).tolist()], dtype=torch.long)
        self.ego_id = torch.cat(parts["ego_id"]) if sizes else torch.empty(0, dtype=torch.int32)
        self.frame = torch.cat(parts["frame"]) if sizes else torch.empty(0, dtype=torch.int32)
        self.fut_mask = (
            torch.cat(parts["fut_mask"]) if sizes else torch.empty(0, NUM_TARGETS, dtype=torch.bool)
        )
        self.segment, self.segment_names = _merge_codes(codes["segment"])
        self.split, self.split_names = _merge_codes(codes["split"])
        check_splits(self.root, self.split_names)

    def _read_group(self, file: int, group: int, columns: Sequence[str]) -> Any:
        import pyarrow as pa

        parquet = self._files[file]
        names = parquet.schema_arrow.names
        try:
            return parquet.read_row_group(group, columns=[c for c in columns if c in names])
        except (OSError, pa.ArrowException) as exc:
            raise ModelError(f"{self.paths[file]}: cannot read row group {group} ({exc})") from None

    @property
    def num_samples(self) -> int:
        """Number of samples ``B``."""
        return int(self._group_starts[-1])

    @property
    def future_points(self) -> int:
        """Number of future points ``T_f``."""
        return self._future_points

    def split_index(self, name: str) -> Tensor:
        """Row numbers (int64) of the samples whose ``split`` is ``name``, in shard order."""
        return split_rows(self.split, self.split_names, name)

    def num_targets(self, index: Tensor) -> int:
        """Present targets over the samples at ``index``."""
        return int(self.fut_mask[index].sum())

    def row_groups_of(self, index: Tensor) -> Tensor:
        """The row group (0, 1, ... over the whole build) of each row number in ``index``."""
        return torch.searchsorted(self._group_starts, index, right=True) - 1

    def read(self, rows: Tensor) -> MtpTensors:
        """The samples at row numbers ``rows``, in that order, reading only their row groups."""
        import numpy as np
        import pyarrow as pa

        rows = rows.to(torch.long)
        group_of = self.row_groups_of(rows)
        order = torch.argsort(group_of, stable=True)
        tables = []
        for g in torch.unique(group_of).tolist():
            wanted = rows[order][group_of[order] == g] - self._group_starts[g]
            table = self._read_group(*self._groups[g], self.columns)
            tables.append(table.take(pa.array(wanted.numpy())))
        if tables:
            table = pa.concat_tables(tables)
        elif self._groups:
            table = self._read_group(*self._groups[0], self.columns).slice(0, 0)
        else:
            raise ModelError(f"{self.root}: no samples")
        nodes, t_h, t_f = self.num_nodes, self.history_points, self.future_points

        def tensor(name: str, dtype: Any, *shape: int) -> Tensor:
            return column_tensor(table, name, dtype, *shape)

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
        sorted_rows = rows[order]
        data = MtpTensors(
            hist=tensor("hist", np.float32, nodes, t_h, 2),
            hist_mask=tensor("hist_mask", np.bool_, nodes),
            fut=tensor("fut", np.float32, NUM_TARGETS, t_f, 2),
            fut_mask=tensor("fut_mask", np.bool_, NUM_TARGETS),
            node_slots=tensor("node_slots", np.int8, NUM_CENTRES, NUM_SLOTS),
            node_ids=tensor("node_ids", np.int32, nodes),
            ego_id=self.ego_id[sorted_rows],
            frame=self.frame[sorted_rows],
            segment=self.segment[sorted_rows],
            segment_names=self.segment_names,
            split=self.split[sorted_rows],
            split_names=self.split_names,
            history_step_s=self.history_step_s,
            future_step_s=self.future_step_s,
            **optional,
        )
        # back from row-group order to the order asked for
        return data.select(torch.argsort(order))

    def __len__(self) -> int:
        return self.num_samples

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}({self.num_samples}, row_groups={len(self._groups)})"


def _merge_codes(parts: list[tuple[Tensor, tuple[str, ...]]]) -> tuple[Tensor, tuple[str, ...]]:
    """Per-row-group dictionary codes as codes into one sorted list of names."""
    names = tuple(sorted({n for _, part in parts for n in part}))
    if not parts:
        return torch.empty(0, dtype=torch.long), names
    return torch.cat([recode(codes, part, names) for codes, part in parts]), names


class MtpShards:
    r"""The MTP samples of one ``ngsim build --task mtp`` folder, as whole tensors.

    For builds too big for memory, :class:`MtpBuild` reads row groups on demand.

    Args:
        root (str or Path): The build folder (``manifest.json`` and the shards).
    """

    def __init__(self, root: StrPath) -> None:
        self.build = MtpBuild(root)
        self.root = self.build.root
        self.manifest = self.build.manifest
        self.data = self.build.read(torch.arange(self.build.num_samples))

    @property
    def raw_paths(self) -> list[Path]:
        """The shard files, in order (:func:`model.shards.shard_files`)."""
        return self.build.paths

    def __len__(self) -> int:
        return self.data.num_samples

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}({len(self)})"


def _collate(d: MtpTensors, rows: Tensor, k: Tensor | slice | None = None) -> MtpBatch:
    """The batch of the samples ``k`` of ``d`` (all when :obj:`None`), labelled ``rows``."""
    k = slice(None) if k is None else k
    return collate_mtp(d.hist[k], d.hist_mask[k], d.node_slots[k], d.fut[k], d.fut_mask[k], rows)


class MtpLoader:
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
        for k in range(len(self)):
            rows = order[k * self.batch_size : (k + 1) * self.batch_size]
            yield _collate(self.data, rows, rows)

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}({self.index.numel()}, batch_size={self.batch_size})"


class MtpChunkLoader:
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
            (default: :obj:`32768`)
    """

    def __init__(
        self,
        build: MtpBuild,
        index: Tensor,
        batch_size: int,
        shuffle: bool = False,
        generator: torch.Generator | None = None,
        chunk_rows: int = 32_768,
    ) -> None:
        if batch_size < 1:
            raise ModelError(f"batch size must be at least 1, got {batch_size}")
        self.build = build
        self.index = torch.sort(index.to(torch.long)).values
        self.batch_size = batch_size
        self.shuffle = shuffle
        self.generator = generator
        self.chunk_rows = chunk_rows

    @property
    def num_samples(self) -> int:
        """Samples per pass."""
        return int(self.index.numel())

    def __len__(self) -> int:
        return -(-int(self.index.numel()) // self.batch_size)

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
                part = concat_rows(left, part)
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
