"""A run's predictions of every scored sample as one Parquet file.

The columns are documented in ``docs/output.md`` ("The predictions file").

One row per target, in the evaluation's order: the sample's key (the task's
:meth:`~model.task.Task.sample_keys`), its future and which steps of it exist, and the
prediction: ``M`` modes of means, and for a distribution their inverse sigmas,
correlations and probabilities, plus the mode RMSE scores. Written to a temporary file
and renamed, so a failed write leaves nothing half-written.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from model.errors import ModelError
from model.results import Evaluation, ModelResult
from model.task import Task, TaskData
from model.typing import StrPath

#: The columns, in file order.
COLUMNS = (
    "ds_id",
    "vehicle_id",
    "frame",
    "future_ft",
    "present",
    "mean_ft",
    "inv_sigma_per_ft",
    "rho",
    "mode_prob",
    "scored_mode",
)


def _fixed(values: np.ndarray, valid: bool = True) -> pa.Array:
    """Rows of ``values`` (n, k) as a fixed-size list column (all null when not ``valid``)."""
    n, k = values.shape
    flat = pa.array(values.reshape(-1))
    if not valid:
        return pa.nulls(n, pa.list_(flat.type, k))
    return pa.FixedSizeListArray.from_arrays(flat, k)


def prediction_table(result: ModelResult, task: Task, data: TaskData) -> pa.Table:
    """The predictions of one row of an evaluation, one table row per target."""
    p = result.predictions
    n, steps = p.pred.shape[0], p.pred.shape[1]
    keys = task.sample_keys(data, p.rows)
    present = np.ones((n, steps), dtype=bool) if p.mask is None else p.mask.numpy()
    future = np.where(present[..., None], p.fut.numpy(), 0).astype(np.float32)
    mix = p.mixture
    if mix is None:
        modes = 1
        mean = p.pred.numpy().astype(np.float32)[:, None]
        inv_sigma = np.zeros((n, 1, steps, 2), dtype=np.float32)
        rho = np.zeros((n, 1, steps), dtype=np.float32)
        scored = np.zeros(n, dtype=np.int32)
    else:
        modes = mix.num_modes
        mean = mix.mean.numpy().astype(np.float32)
        inv_sigma = mix.inv_sigma.numpy().astype(np.float32)
        rho = mix.rho.numpy().astype(np.float32)
        scored = mix.scored_mode.numpy().astype(np.int32)
    prob = np.ones((n, modes), dtype=np.float32)
    if mix is not None and modes > 1:
        prob = mix.log_weights.double().exp().numpy().astype(np.float32)
    columns = {
        "ds_id": pa.array(np.asarray(keys["ds_id"], dtype=np.int8)),  # as in the shards
        "vehicle_id": pa.array(np.asarray(keys["vehicle_id"], dtype=np.int32)),
        "frame": pa.array(np.asarray(keys["frame"], dtype=np.int32)),
        "future_ft": _fixed(future.reshape(n, steps * 2)),
        "present": _fixed(present),
        "mean_ft": _fixed(mean.reshape(n, modes * steps * 2)),
        "inv_sigma_per_ft": _fixed(inv_sigma.reshape(n, modes * steps * 2), mix is not None),
        "rho": _fixed(rho.reshape(n, modes * steps), mix is not None),
        "mode_prob": _fixed(prob, modes > 1),
        "scored_mode": pa.array(scored),
    }
    return pa.table({name: columns[name] for name in COLUMNS})


def write_predictions(
    evaluation: Evaluation, task: Task, data: TaskData, path: StrPath
) -> tuple[Path, int]:
    """Write the predictions of the evaluation's one run to ``path``; (path, rows written)."""
    path = Path(path)
    runs = [r for r in evaluation.results if r.run is not None]
    if len(runs) != 1:
        raise ModelError(f"--predictions writes one run's predictions; {len(runs)} runs were given")
    if not path.parent.is_dir():
        raise ModelError(f"{path}: the folder {path.parent} does not exist")
    table = prediction_table(runs[0], task, data)
    meta = {
        b"run": runs[0].run.encode(),
        b"model": runs[0].model.encode(),
        b"split": evaluation.split.encode(),
        b"data": evaluation.data.encode(),
        b"build_digest": json.dumps(evaluation.build_digest, sort_keys=True).encode(),
    }
    table = table.replace_schema_metadata(meta)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        pq.write_table(table, tmp, compression="zstd")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path, table.num_rows
