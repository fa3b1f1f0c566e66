"""The STP writer's layout step (ngsim_pipeline.tasks.stp.arrays) on hand-made slot rows."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.tasks.stp.arrays import N_SLOTS, sample_blocks, sample_table
from ngsim_pipeline.tasks.stp.shards import stp_schema


def _slots(n_samples: int, drop_last_slot: bool = False) -> pa.Table:
    """Slot rows of n samples of target 1 at frames 100, 101, ...: slot 0 filled, the rest empty."""
    rows = []
    for sample in range(n_samples):
        for slot in range(N_SLOTS - 1 if drop_last_slot else N_SLOTS):
            filled = slot == 0
            rows.append(
                {
                    "segment": "us-101/x",
                    "target_id": 1,
                    "frame": 100 + sample,
                    "lc_frame": 150,
                    "lc_direction": "left",
                    "split": "train",
                    "n_neighbours": 0,
                    "slot": slot,
                    "vehicle_id": 1 if filled else 0,
                    "track_row": 30 + sample if filled else None,
                    "lane_id": 2 if filled else 0,
                    "v_length": 15.0 if filled else 0.0,
                    "v_width": 6.0 if filled else 0.0,
                }
            )
    return pa.Table.from_pylist(rows)


def test_blocks_hold_whole_samples() -> None:
    blocks = list(sample_blocks(_slots(5), samples_per_block=2))
    assert [b.num_rows for b in blocks] == [2 * N_SLOTS, 2 * N_SLOTS, N_SLOTS]
    assert [b["frame"][0].as_py() for b in blocks] == [100, 102, 104]


def test_layout_of_a_sample_with_only_its_target() -> None:
    params = BuildParams()
    rows = np.arange(100, dtype=np.float64)
    xy = np.stack([rows * 0.5, rows], axis=1)  # row r at x = r / 2, y = r
    table = sample_table(_slots(2), xy, params, stp_schema(params))
    row = table.to_pylist()[1]  # target at t is row 31
    assert row["origin"] == [15.5, 31.0]
    assert row["slot_ids"] == [1] + [0] * (N_SLOTS - 1)
    assert row["hist_mask"] == [True] + [False] * (N_SLOTS - 1)
    hist = np.asarray(row["hist"]).reshape(N_SLOTS, params.history_points, 2)
    # history rows 1, 3, ..., 31 minus row 31; empty slots zeros
    assert hist[0, :, 1].tolist() == [float(r - 31) for r in range(1, 32, 2)]
    assert hist[0, :, 0].tolist() == [(r - 31) * 0.5 for r in range(1, 32, 2)]
    assert not hist[1:].any()
    fut = np.asarray(row["fut"]).reshape(params.future_points, 2)
    assert fut[:, 1].tolist() == [float(k) for k in range(5, 51, 5)]
    assert row["slot_lane"] == [2] + [0] * (N_SLOTS - 1)
    assert row["slot_size"] == [15.0, 6.0] + [0.0] * (2 * N_SLOTS - 2)


def test_a_sample_without_all_its_slots_is_refused() -> None:
    params = BuildParams()
    xy = np.zeros((100, 2))
    with pytest.raises(NgsimError, match="every sample must have 9 slots"):
        sample_table(_slots(2, drop_last_slot=True), xy, params, stp_schema(params))
