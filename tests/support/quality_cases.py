"""Recordings with planted quality faults, as `tracks` tables, for the quality tests.

A backward step, an overlap, a one-second lane flicker and a speed spike, each where a
test can find it; the expected counts come from ``tests/support/reference/quality_reference``.
"""

from __future__ import annotations

import numpy as np
import polars as pl

from ngsim_pipeline.columns import TRACKS_TYPES

SEGMENT = "us-101/0750am-0805am"
OTHER = "us-101/0805am-0820am"


def tracks_frame(rows: dict[str, np.ndarray]) -> pl.DataFrame:
    """A `tracks` table from the columns given; the others are zeros."""
    n = len(rows["vehicle_id"])
    data = {}
    for name, kind in TRACKS_TYPES.items():
        if name in rows:
            data[name] = list(rows[name])
        elif name == "location":
            data[name] = ["us-101"] * n
        elif name == "global_time":  # whole milliseconds, 100 apart per frame, as NGSIM's
            data[name] = [1_118_846_978_500 + 100 * int(f) for f in rows["frame_id"]]
        else:
            data[name] = [0] * n if kind != "DOUBLE" else [0.0] * n
    data["total_frames"] = [1] * n
    return pl.DataFrame(data)


def vehicle_rows(segment, vid, frames, y0, speed, lane, rng, noise=0.02, length=15.0):  # noqa: ANN001, ANN201
    """One vehicle's rows at constant speed in one lane, with position noise."""
    frames = np.asarray(frames)
    t = (frames - frames[0]) * 0.1
    y = y0 + speed * t + rng.normal(0, noise, len(frames))
    return {
        "segment": np.array([segment] * len(frames), dtype=object),
        "vehicle_id": np.full(len(frames), vid),
        "frame_id": frames,
        "local_x": 12.0 * lane - 6.0 + rng.normal(0, 0.3, len(frames)),
        "local_y": np.round(y, 3),
        "lane_id": np.full(len(frames), lane),
        "v_vel": np.round(speed + rng.normal(0, 1.0, len(frames)), 2),
        "v_length": np.full(len(frames), length),
    }


def concat_rows(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """The parts' rows one after another, column by column."""
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def planted_recordings(seed: int = 3) -> dict[str, np.ndarray]:
    """Two recordings of noisy traffic, with one of each fault planted in the first."""
    rng = np.random.default_rng(seed)
    parts = []
    for segment in (SEGMENT, OTHER):
        for vid in range(1, 13):
            first = int(rng.integers(0, 40))
            lane = 1 + vid % 3
            frames = np.arange(first, first + int(rng.integers(60, 140)))
            parts.append(vehicle_rows(segment, vid, frames, 30.0 * vid, 40 + vid, lane, rng))
    # a backward step: vehicle 101 (6 ft per two frames) is put 10 ft back from frame 40
    back = vehicle_rows(SEGMENT, 101, np.arange(0, 80), 5.0, 30.0, 5, rng)
    back["local_y"][40:] -= 10.0
    # an overlap: 103's front (y = 612) is inside 102 (front 620, 15 ft long) in lane 6
    for vid, y0 in ((102, 620.0), (103, 612.0)):
        parts.append(vehicle_rows(SEGMENT, vid, np.arange(200, 230), y0, 20.0, 6, rng, 0.0))
    # a one-second lane flicker: 104 leaves lane 5 at frame 30 and is back at frame 40
    flick = vehicle_rows(SEGMENT, 104, np.arange(0, 90), 900.0, 45.0, 5, rng)
    flick["lane_id"][30:40] = 6
    # a lasting lane change (no flicker): 105 moves from 5 to 4 at frame 50
    change = vehicle_rows(SEGMENT, 105, np.arange(0, 90), 1500.0, 45.0, 5, rng)
    change["lane_id"][50:] = 4
    # a speed spike: 106 reports 90 ft/s for one frame while it drives 50
    spike = vehicle_rows(SEGMENT, 106, np.arange(0, 60), 1800.0, 50.0, 5, rng, 0.0)
    spike["v_vel"][:] = 50.0
    spike["v_vel"][30] = 90.0
    # a reused id with a frame gap: 107 in two runs, and ties in local_y at one frame
    reused = concat_rows(
        [
            vehicle_rows(SEGMENT, 107, np.arange(0, 25), 100.0, 30.0, 1, rng),
            vehicle_rows(SEGMENT, 107, np.arange(300, 340), 50.0, 30.0, 2, rng),
        ]
    )
    tie = vehicle_rows(SEGMENT, 108, np.arange(0, 3), 0.0, 0.0, 6, rng, 0.0)
    parts += [back, flick, change, spike, reused, tie]
    # ties in local_y, lane 7: 109 and 110 side by side inside 111; 114 behind 112 and 113
    # side by side, inside the one of the smaller id only if it is the longer (it is not)
    for vid, y0, length in (
        (109, 300.0, 15.0),
        (110, 300.0, 15.0),
        (111, 310.0, 15.0),
        (112, 400.0, 10.0),
        (113, 400.0, 20.0),
        (114, 385.0, 15.0),
    ):
        parts.append(vehicle_rows(SEGMENT, vid, np.arange(500, 506), y0, 0.0, 7, rng, 0.0, length))
    return concat_rows(parts)
