"""The STP shard arrays equal, bit for bit, a plain numpy computation from `tracks`.

The arrays are gathered by row index (sql/50_marts/01_shard_samples.sql, stp_arrays.py);
here each value is recomputed the way docs/selection.md §5 says, from the build's own `tracks` and
the shard's slot ids: the slot vehicle's position at t - 30 + 2k (or the target's at
t + 5k) minus the target's at t, subtracted in float64 and rounded to float32 once.
Exact equality, not a tolerance: a speed change must not move a single bit.
"""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

from ngsim_pipeline.build import build
from ngsim_pipeline.inspect import open_build
from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.synth import SynthConfig, simulate, write_recording
from ngsim_pipeline.tasks.stp.arrays import N_SLOTS


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    folder = tmp_path_factory.mktemp("raw")
    path = folder / "trajectories-0750am-0805am.csv"
    write_recording(simulate(SynthConfig(minutes=2.5, seed=11)), path, fmt="csv")
    out = tmp_path_factory.mktemp("build") / "b"
    params = BuildParams(val_size=0.2)
    build([path], out, params=params, progress=False)
    with open_build(out) as opened:
        tracks = opened.sql(
            "select segment, vehicle_id, frame_id, lane_id, local_x, local_y, v_length,"
            " v_width from tracks"
        )
    shards = pq.read_table(sorted(out.rglob("part-*.parquet")))
    return params, tracks, shards


def _rows(shards, name: str, width: int) -> np.ndarray:
    flat = shards[name].combine_chunks().values.to_numpy(zero_copy_only=False)
    return flat.reshape(shards.num_rows, width)


def test_arrays_are_bit_equal_to_numpy(built) -> None:
    params, tracks, shards = built
    assert shards.num_rows > 100
    rows = {
        (seg, v, f): (lane, x, y, length, width)
        for seg, v, f, lane, x, y, length, width in tracks.iter_rows()
    }
    points, future = params.history_points, params.future_points
    hist = _rows(shards, "hist", N_SLOTS * points * 2).reshape(-1, N_SLOTS, points, 2)
    fut = _rows(shards, "fut", future * 2).reshape(-1, future, 2)
    slot_ids = _rows(shards, "slot_ids", N_SLOTS)
    slot_lane = _rows(shards, "slot_lane", N_SLOTS)
    slot_size = _rows(shards, "slot_size", N_SLOTS * 2).reshape(-1, N_SLOTS, 2)
    origin = _rows(shards, "origin", 2)
    segments = shards["segment"].to_pylist()
    frames = shards["frame"].to_numpy()
    history_offsets = range(-params.history_frames, 1, params.history_step_frames)
    future_offsets = range(
        params.future_step_frames, params.future_frames + 1, params.future_step_frames
    )
    for i, (seg, t) in enumerate(zip(segments, frames.tolist(), strict=True)):
        ox, oy = rows[(seg, int(slot_ids[i, 0]), t)][1:3]
        assert origin[i].tolist() == [ox, oy]
        want_fut = [
            [
                rows[(seg, int(slot_ids[i, 0]), t + k)][1] - ox,
                rows[(seg, int(slot_ids[i, 0]), t + k)][2] - oy,
            ]
            for k in future_offsets
        ]
        np.testing.assert_array_equal(fut[i], np.asarray(want_fut).astype(np.float32))
        for slot in range(N_SLOTS):
            vehicle = int(slot_ids[i, slot])
            if vehicle == 0:
                assert not hist[i, slot].any() and slot_lane[i, slot] == 0
                assert not slot_size[i, slot].any()
                continue
            lane, _, _, length, width = rows[(seg, vehicle, t)]
            want = [
                [rows[(seg, vehicle, t + k)][1] - ox, rows[(seg, vehicle, t + k)][2] - oy]
                for k in history_offsets
            ]
            np.testing.assert_array_equal(hist[i, slot], np.asarray(want).astype(np.float32))
            assert slot_lane[i, slot] == lane
            np.testing.assert_array_equal(
                slot_size[i, slot], np.asarray([length, width]).astype(np.float32)
            )
