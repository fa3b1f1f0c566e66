r"""An MTP build read lazily (:class:`MtpBuild`: an index in memory, arrays read by row
group) or whole (:class:`MtpShards`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from model.arrow import check_splits, column_codes, column_tensor, recode
from model.errors import ModelError
from model.mtp.checks import OPTIONAL_COLUMNS, REQUIRED_COLUMNS, check_columns, check_values
from model.mtp.tensors import NUM_CENTRES, NUM_SLOTS, NUM_TARGETS, MtpTensors
from model.shards import (
    check_points,
    check_task,
    manifest_task,
    read_manifest,
    shard_files,
    step_seconds,
)
from model.tensors import split_rows
from model.typing import StrPath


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


#: The columns :class:`MtpBuild` keeps in memory for every sample (a few bytes each).
_INDEX_COLUMNS = ("segment", "ego_id", "frame", "split", "fut_mask")
#: What it reads at load time to check the invariants, then drops.
_CHECK_COLUMNS = ("hist_mask", "node_slots")


class MtpBuild:
    r"""An MTP build read lazily: a small index in memory, the arrays read by row group.

    Only ``segment``, ``ego_id``, ``frame``, ``split`` and ``fut_mask`` (about 30 bytes a
    sample) stay in memory; :meth:`read` gives the full :class:`MtpTensors` of any rows,
    reading only the row groups that hold them, and :class:`model.mtp.data.MtpChunkLoader`
    batches a split chunk by chunk. So the memory of training is that of a chunk, not of the build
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
            this = check_columns(path, schema, pa)
            if shape is not None and this != shape:
                raise ModelError(f"{path}: (nodes, history, future) {this}, earlier {shape}")
            shape = this
            self._files.append(parquet)
            self.columns = [c for c in (*REQUIRED_COLUMNS, *OPTIONAL_COLUMNS) if c in schema.names]
            for g in range(parquet.num_row_groups):
                table = self._read_group(f, g, (*_INDEX_COLUMNS, *_CHECK_COLUMNS))
                nodes = this[0]
                check_values(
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
            # take() right away, so that one whole row group at most is held at a time
            tables.append(
                self._read_group(*self._groups[g], self.columns).take(pa.array(wanted.numpy()))
            )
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
