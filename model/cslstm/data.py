"""The CS-LSTM protocol's loader (docs/cslstm.md §8), vectorised with numpy.

Reads only a build's files: ``manifest.json``, the shards (the kept rows) and the tracks
files (the splits' tracks). For rows ``idx`` of one split, :meth:`CslstmSplit.batch`
returns what the protocol's ``ngsimDataset`` and its collate make of them, as dense
arrays: every history, future and neighbour is gathered from the flat tracks with one
``searchsorted`` and fancy indexing, with no Python loop over rows.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from model.errors import ModelError
from model.shards import check_task, read_manifest, shard_files, track_files
from model.typing import StrPath

SPLITS = ("train", "val", "test")
_FRAME_BITS = 32  # key = track index << 32 | frame: sorted like the tracks


def _read_split(paths: list[Path], columns: list[str], split: str) -> pa.Table:
    tables = []
    for path in paths:
        table = pq.read_table(path, columns=[*columns, "split"])
        tables.append(table.filter(pc.equal(table["split"], split)).select(columns))
    if not tables:
        raise ModelError("the build lists no files")
    return pa.concat_tables(tables)


@dataclass(frozen=True)
class CslstmBatch:
    """What §8 makes of B rows, dense (N = 39 grid cells, T_h = 16, T_f = 25 points).

    - ``hist`` (B, T_h, 2) float32 ft, the target's history minus its position at t;
      ``hist_mask`` (B,) whether it is non-empty;
    - ``fut`` (B, T_f, 2) float32, zero-padded; ``op_mask`` (B, T_f) the present steps;
    - ``nbrs`` (B, N, T_h, 2) float32 neighbour histories minus the target's position;
      ``nbrs_mask`` (B, N) the non-empty ones (the social mask cell of grid index k is
      ``(k // 13, k % 13)``: :meth:`social_mask`);
    - ``lat_enc`` (B, 3), ``lon_enc`` (B, 2) float32 one-hot.
    """

    hist: np.ndarray
    hist_mask: np.ndarray
    fut: np.ndarray
    op_mask: np.ndarray
    nbrs: np.ndarray
    nbrs_mask: np.ndarray
    lat_enc: np.ndarray
    lon_enc: np.ndarray
    cells_per_lane: int

    def social_mask(self) -> np.ndarray:
        """(B, 3, cells_per_lane) bool: the grid cells holding a non-empty neighbour."""
        b, n = self.nbrs_mask.shape
        return self.nbrs_mask.reshape(b, n // self.cells_per_lane, self.cells_per_lane)


class CslstmSplit:
    """One split of a ``--preset cslstm`` build: its kept rows and its tracks, in memory."""

    def __init__(self, root: StrPath, split: str) -> None:
        self.root = Path(root)
        manifest = read_manifest(self.root)
        check_task(self.root, manifest, "cslstm", "a build made with `--preset cslstm`")
        if split not in SPLITS:
            raise ModelError(f"split must be one of {', '.join(SPLITS)}, got {split!r}")
        params = manifest["params"]
        self.split = split
        self.history_rows = int(params["history_frames"])  # t_h
        self.future_rows = int(params["future_frames"])  # t_f
        self.step_rows = int(params["history_step_frames"])  # d_s
        self.cells_per_lane = int(params["grid_cells"]) // 3
        self._load_rows(shard_files(self.root))
        self._load_tracks(track_files(self.root))

    def _load_rows(self, paths: list[Path]) -> None:
        columns = ["ds_id", "vehicle_id", "frame", "lat_maneuver", "lon_maneuver", "grid"]
        rows = _read_split(paths, columns, self.split)
        self.ds_id = rows["ds_id"].to_numpy().astype(np.int64)
        self.vehicle_id = rows["vehicle_id"].to_numpy().astype(np.int64)
        self.frame = rows["frame"].to_numpy().astype(np.int64)
        self.lat = rows["lat_maneuver"].to_numpy().astype(np.int64)
        self.lon = rows["lon_maneuver"].to_numpy().astype(np.int64)
        cells = rows.schema.field("grid").type.list_size
        self.grid = pc.list_flatten(rows["grid"]).to_numpy().astype(np.int64).reshape(-1, cells)

    def _load_tracks(self, paths: list[Path]) -> None:
        tracks = _read_split(paths, ["ds_id", "vehicle_id", "frames", "x", "y"], self.split)
        ds = tracks["ds_id"].to_numpy().astype(np.int64)
        vehicles = tracks["vehicle_id"].to_numpy().astype(np.int64)
        offsets = tracks["frames"].combine_chunks().offsets.to_numpy().astype(np.int64)
        self.track_start, self.track_end = offsets[:-1], offsets[1:]
        frames = pc.list_flatten(tracks["frames"]).to_numpy().astype(np.int64)
        x = pc.list_flatten(tracks["x"]).to_numpy()
        y = pc.list_flatten(tracks["y"]).to_numpy()
        self.xy = np.stack([x, y], axis=-1)  # (rows, 2) float32: one gather per point
        # the cell array {ds, veh} as a dense lookup: track index, or -1 for an empty cell
        shape = (int(ds.max(initial=0)) + 1, int(vehicles.max(initial=0)) + 1)
        self.track_of = np.full(shape, -1, dtype=np.int64)
        self.track_of[ds, vehicles] = np.arange(len(ds))
        owner = np.repeat(np.arange(len(ds)), self.track_end - self.track_start)
        self.row_in_track = np.arange(len(owner)) - self.track_start[owner]
        self.keys = (owner << _FRAME_BITS) | frames
        if np.any(np.diff(self.keys) <= 0):
            raise ModelError(
                f"{self.root}: tracks files are not in (ds_id, vehicle_id, frame) order"
            )

    def __len__(self) -> int:
        return len(self.frame)

    def _rows_at(self, ds: np.ndarray, vehicle: np.ndarray, frame: np.ndarray) -> np.ndarray:
        """Flat track position of each vehicle's row at `frame`; -1 where there is none.

        None for id 0, an id beyond the cell array, an empty cell or no row at `frame`.
        """
        out = np.full(vehicle.shape, -1, dtype=np.int64)
        asked = np.flatnonzero(
            (vehicle > 0) & (vehicle < self.track_of.shape[1]) & (ds < self.track_of.shape[0])
        )
        track = self.track_of[ds[asked], vehicle[asked]]
        asked, track = asked[track >= 0], track[track >= 0]
        key = (track << _FRAME_BITS) | frame[asked]
        pos = np.minimum(np.searchsorted(self.keys, key), len(self.keys) - 1)
        found = self.keys[pos] == key
        out[asked[found]] = pos[found]
        return out

    def _histories(self, pos: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(..., T_h, 2) histories at flat positions `pos` minus `ref`, and their validity.

        Only the non-empty ones are gathered (most grid cells are empty).
        """
        flat_pos, flat_ref = pos.reshape(-1), ref.reshape(-1, 2)
        asked = np.flatnonzero(flat_pos >= 0)
        asked = asked[self.row_in_track[flat_pos[asked]] >= self.history_rows]
        steps = np.arange(-self.history_rows, 1, self.step_rows)
        out = np.zeros((flat_pos.size, len(steps), 2), dtype=np.float32)
        out[asked] = self.xy[flat_pos[asked, None] + steps] - flat_ref[asked, None, :]
        valid = np.zeros(flat_pos.size, dtype=bool)
        valid[asked] = True
        return out.reshape(*pos.shape, len(steps), 2), valid.reshape(pos.shape)

    def batch(self, idx: np.ndarray) -> CslstmBatch:
        """§8 for rows `idx` of the split, all at once."""
        idx = np.asarray(idx, dtype=np.int64)
        ds, vehicle, frame = self.ds_id[idx], self.vehicle_id[idx], self.frame[idx]
        pos = self._rows_at(ds, vehicle, frame)
        if np.any(pos < 0):
            raise ModelError(f"{self.root}: a kept row has no row in its own track")
        ref = self.xy[pos]
        hist, hist_mask = self._histories(pos, ref)
        # future: rows i + d_s, i + 2 d_s, ... before min(T, i + t_f + 1)
        steps = np.arange(1, self.future_rows // self.step_rows + 1) * self.step_rows
        track = self.track_of[ds, vehicle]
        stop = np.minimum(self.track_end[track], pos + self.future_rows + 1)
        at = pos[:, None] + steps
        op_mask = at < stop[:, None]
        at = np.where(op_mask, at, pos[:, None])
        fut = self.xy[at] - ref[:, None, :]
        fut[~op_mask] = 0
        grid = self.grid[idx]
        n_cells = grid.shape[1]
        nbr_pos = self._rows_at(
            np.repeat(ds, n_cells), grid.reshape(-1), np.repeat(frame, n_cells)
        ).reshape(grid.shape)
        nbrs, nbrs_mask = self._histories(nbr_pos, np.repeat(ref[:, None, :], n_cells, axis=1))
        eye3, eye2 = np.eye(3, dtype=np.float32), np.eye(2, dtype=np.float32)
        return CslstmBatch(
            hist=hist,
            hist_mask=hist_mask,
            fut=fut.astype(np.float32),
            op_mask=op_mask,
            nbrs=nbrs,
            nbrs_mask=nbrs_mask,
            lat_enc=eye3[self.lat[idx] - 1],
            lon_enc=eye2[self.lon[idx] - 1],
            cells_per_lane=self.cells_per_lane,
        )
