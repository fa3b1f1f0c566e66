"""`ngsim export --format cslstm-mat`: a CS-LSTM build as the released script's `.mat` files.

Protocol §7: `TrainSet.mat`, `ValSet.mat`, `TestSet.mat`, each with `traj` (float32 N x 47:
ds_id, vehicle_id, frame, x, y, lane, lat, lon, grid[39]) and `tracks` (a cell array of shape
(largest ds_id, largest vehicle_id) of the split; cell {ds, veh} a 3 x T float32 track, or
0 x 0 where the vehicle is not in the split). MATLAB's default format (v5), so that
`scipy.io.loadmat` and CS-LSTM's own `ngsimDataset` read them.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from ngsim_pipeline.atomic import (
    discard,
    file_sha256,
    fsync_tree,
    partial_dir,
    publish_dir,
    write_json_atomic,
)
from ngsim_pipeline.errors import NgsimError, output_space
from ngsim_pipeline.guards import check_paths, check_target
from ngsim_pipeline.manifest import MANIFEST_NAME, read_manifest
from ngsim_pipeline.shards import build_files

# scipy writes the date into the 116-byte text header; a fixed text keeps exports byte-identical.
MAT_HEADER = b"MATLAB 5.0 MAT-file, Platform: ngsim-pipeline, CS-LSTM protocol export".ljust(116)
MAT_FILES = {"train": "TrainSet.mat", "val": "ValSet.mat", "test": "TestSet.mat"}
TRAJ_LEADING = ("ds_id", "vehicle_id", "frame", "local_x", "local_y", "lane_id")
TRAJ_LABELS = ("lat_maneuver", "lon_maneuver")
#: Written with the files: marks the folder as an export, the only kind --force replaces.
EXPORT_RECORD = "export.json"


def _read(paths: list[Path], columns: list[str], split: str) -> pa.Table:
    tables = []
    for path in paths:
        table = pq.read_table(path, columns=columns)
        tables.append(table.filter(pc.equal(table["split"], split)))
    return pa.concat_tables(tables)


def traj_matrix(samples: pa.Table) -> np.ndarray:
    """The `traj` variable: one float32 row of 47 per kept row, in the shards' order."""
    cells = samples.schema.field("grid").type.list_size
    out = np.empty((samples.num_rows, len(TRAJ_LEADING) + len(TRAJ_LABELS) + cells), np.float32)
    for k, name in enumerate(TRAJ_LEADING + TRAJ_LABELS):
        out[:, k] = samples[name].to_numpy()
    grid = pc.list_flatten(samples["grid"]).to_numpy().reshape(-1, cells)
    out[:, len(TRAJ_LEADING) + len(TRAJ_LABELS) :] = grid
    return out


def tracks_cells(tracks: pa.Table) -> np.ndarray:
    """The `tracks` cell array: (largest ds_id, largest vehicle_id), 3 x T float32 per cell."""
    if tracks.num_rows == 0:
        return np.empty((0, 0), dtype=object)
    ds_ids = tracks["ds_id"].to_numpy()
    vehicle_ids = tracks["vehicle_id"].to_numpy()
    cells = np.empty((int(ds_ids.max()), int(vehicle_ids.max())), dtype=object)
    for index in np.ndindex(cells.shape):
        cells[index] = np.zeros((0, 0))  # MATLAB's [] where the vehicle is not in the split
    offsets = tracks["frames"].combine_chunks().offsets.to_numpy()
    rows = np.stack(
        [
            pc.list_flatten(tracks[name]).to_numpy().astype(np.float32)
            for name in ("frames", "x", "y")
        ]
    )
    for row, (ds, vehicle) in enumerate(zip(ds_ids, vehicle_ids, strict=True)):
        cells[ds - 1, vehicle - 1] = rows[:, offsets[row] : offsets[row + 1]].copy()
    return cells


def export_cslstm_mat(
    build_dir: str | Path,
    out_dir: str | Path,
    *,
    force: bool = False,
    on_split: Callable[[str, int], None] | None = None,
) -> list[Path]:
    """Write the three `.mat` files of a CS-LSTM build into `out_dir`, atomically."""
    import scipy.io  # noqa: F401  (the `mat` extra: missing, the command says how to get it)

    build_dir, out_dir = Path(build_dir), Path(out_dir)
    check_paths(out_dir, [build_dir], "--out")
    check_target(out_dir, force, EXPORT_RECORD, "an export")
    if not (build_dir / MANIFEST_NAME).is_file():
        raise NgsimError(f"{build_dir}: not an ngsim build (no {MANIFEST_NAME})")
    manifest = read_manifest(build_dir)
    if manifest.get("task") != "cslstm":
        raise NgsimError(
            f"{build_dir}: a {manifest.get('task')!r} build; the cslstm-mat export needs a"
            " build made with --preset cslstm"
        )
    shard_paths = build_files(build_dir, manifest, "shards")
    track_paths = build_files(build_dir, manifest, "tracks")
    # A link to an export: replace the folder it points to, and keep the link (as build does).
    target = out_dir.resolve() if out_dir.is_symlink() else out_dir
    try:
        staged = partial_dir(target)
    except OSError as exc:
        raise NgsimError(
            f"--out {out_dir}: cannot write in {target.parent} ({exc.strerror or exc})"
        ) from None
    try:
        with output_space(out_dir):
            _write(staged, target, shard_paths, track_paths, force, on_split)
    except BaseException:  # also a Ctrl-C before _write's own clean-up is in place
        discard(staged)
        raise
    return [out_dir / name for name in MAT_FILES.values()]


def _write(
    staged: Path,
    target: Path,
    shard_paths: list[Path],
    track_paths: list[Path],
    force: bool,
    on_split: Callable[[str, int], None] | None,
) -> None:
    """Write the files into `staged` and publish it as `target`; `staged` is gone either way."""
    from scipy.io import savemat

    sample_columns = [*TRAJ_LEADING, *TRAJ_LABELS, "grid", "split"]
    try:
        for split, name in MAT_FILES.items():
            traj = traj_matrix(_read(shard_paths, sample_columns, split))
            cells = tracks_cells(
                _read(track_paths, ["ds_id", "vehicle_id", "frames", "x", "y", "split"], split)
            )
            with (staged / name).open("wb") as handle:
                savemat(handle, {"traj": traj, "tracks": cells}, do_compression=False)
                handle.seek(0)
                handle.write(MAT_HEADER)
            if on_split is not None:
                on_split(split, traj.shape[0])
        files = {n: file_sha256(staged / n) for n in MAT_FILES.values()}
        write_json_atomic(staged / EXPORT_RECORD, {"format": "cslstm-mat", "files": files})
        fsync_tree(staged)
        publish_dir(staged, target, replace=force)
    except BaseException:
        discard(staged)
        raise
