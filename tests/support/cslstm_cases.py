"""Hand-made cases at every edge of the CS-LSTM protocol, worked out by hand from
docs/cslstm.md; both the reference and the SQL build are checked against them.

Conventions: a vehicle's rows are frames 100 .. 199 (100 rows) unless said otherwise, so its
kept rows are frames 130 .. 197 (row 30 is frame 130; the last frame 199 must be > t + 1).
Positions are whole or half feet (exact in float32). Grid cells are 1-based as in §4:
lane L - 1 cells 1-13, lane L 14-26, lane L + 1 27-39; cell = base + round((dy + 90) / 15).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import polars as pl

from ngsim_pipeline.columns import TRACKS_TYPES

US = "us-101/0750am-0805am"  # ds_id 1
I80 = "i-80/0400pm-0415pm"  # ds_id 4
OTHER = "lankershim/0828am-0845am"  # not a recording of the protocol: skipped
FRAMES = tuple(range(100, 200))

Key = tuple[str, int]  # (segment, vehicle_id)
Value = float | Sequence[float] | Callable[[int], float]


def _per_row(value: Value, n: int) -> list:
    if callable(value):
        return [value(i) for i in range(n)]
    if isinstance(value, (int, float)):
        return [value] * n
    assert len(value) == n
    return list(value)


def rows(
    segment: str,
    vehicle_id: int,
    y: Value,
    lane: Value,
    frames: Sequence[int] = FRAMES,
    x: Value = 12.0,
) -> pl.DataFrame:
    """One vehicle's rows with every canonical column; y and lane per row index i."""
    n = len(frames)
    data = {name: [0] * n for name in TRACKS_TYPES}
    data |= {
        "segment": [segment] * n,
        "location": [segment.split("/")[0]] * n,
        "vehicle_id": [vehicle_id] * n,
        "frame_id": list(frames),
        "total_frames": [n] * n,
        "global_time": [1_000_000 + 100 * f for f in frames],
        "local_x": [float(v) for v in _per_row(x, n)],
        "local_y": [float(v) for v in _per_row(y, n)],
        "v_length": [15.0] * n,
        "v_width": [6.0] * n,
        "lane_id": [int(v) for v in _per_row(lane, n)],
    }
    schema = {
        name: pl.Utf8 if kind == "VARCHAR" else pl.Float64 for name, kind in TRACKS_TYPES.items()
    }
    schema |= {k: pl.Int64 for k, kind in TRACKS_TYPES.items() if kind in ("INTEGER", "BIGINT")}
    return pl.DataFrame(data, schema=schema)


def table(*parts: pl.DataFrame) -> pl.DataFrame:
    """All parts in one table, rows shuffled with a fixed seed (order must not matter)."""
    df = pl.concat(parts)
    return df[np.random.default_rng(0).permutation(df.height).tolist()]


@dataclass(frozen=True)
class Case:
    """A tiny tracks table and what the protocol makes of it."""

    name: str
    tracks: pl.DataFrame
    # (segment, vehicle, frame) -> {cell (1-based): vehicle id}; every other cell 0
    grid: dict[tuple[str, int, int], dict[int, int]] = field(default_factory=dict)
    lat: dict[tuple[str, int, int], int] = field(default_factory=dict)  # any row
    lon: dict[tuple[str, int, int], int] = field(default_factory=dict)  # any row
    kept_frames: dict[Key, tuple[int, ...]] = field(default_factory=dict)
    split: dict[Key, str] = field(default_factory=dict)
    lane: dict[Key, int] = field(default_factory=dict)  # the capped lane of every row
    skipped: tuple[str, ...] = ()


KEPT = tuple(range(130, 198))
CASES: list[Case] = []

# --- the grid's rounding and reach ------------------------------------------------------------
# ego 10, lane 3, y 500 (all frames). Lane 2 = L - 1, lane 4 = L + 1.
# 11 lane 2, y 417.5: dy = -82.5, (dy + 90) / 15 = 0.5, half away -> 1: cell 1 + 1 = 2.
# 12 lane 2, y 582.5: dy = +82.5, 172.5 / 15 = 11.5 -> 12: cell 13.
# 13 lane 3, y 492.5: dy = -7.5, 82.5 / 15 = 5.5 -> 6: cell 14 + 6 = 20.
# 14 lane 4, y 589.99 (float32 589.98999...): dy = 89.98999 < 90, 179.99 / 15 = 11.9993
#    -> 12: cell 27 + 12 = 39.
# 15 lane 4, y 410: dy = -90 exactly: |dy| < 90 is false -> nowhere.
# 16 lane 2, y 590: dy = +90 -> nowhere.
# From 11's seat (lane 2, y 417.5): in lane L + 1 (3) the ego at dy = +82.5 -> cell 39 and 13
# at dy = +75: 165 / 15 = 11 -> cell 38; in its own lane 12 (dy 165) and 16 (172.5) are out.
CASES.append(
    Case(
        "rounding_and_reach",
        table(
            rows(US, 10, 500.0, 3),
            rows(US, 11, 417.5, 2),
            rows(US, 12, 582.5, 2),
            rows(US, 13, 492.5, 3),
            rows(US, 14, 589.99, 4),
            rows(US, 15, 410.0, 4),
            rows(US, 16, 590.0, 2),
        ),
        grid={(US, 10, 150): {2: 11, 13: 12, 20: 13, 39: 14}, (US, 11, 150): {39: 10, 38: 13}},
        kept_frames={(US, v): KEPT for v in range(10, 17)},
    )
)

# --- dy = 0 in the own lane, and two vehicles in one cell ---------------------------------------
# ego 20 lane 3 y 500; 21 lane 3 y 500: dy = 0 in lane L -> left out (and the ego leaves 21's
# grid too); 22 lane 2 y 500: dy = 0 in L - 1 is kept: 90 / 15 = 6 -> cell 7.
# 9 lane 4 y 502 (dy 2: 92 / 15 = 6.13 -> 6) and 31 lane 4 y 501 (91 / 15 = 6.07 -> 6):
# both in cell 27 + 6 = 33; the larger id, 31, wins (not the nearer, not the smaller).
CASES.append(
    Case(
        "same_y_and_shared_cell",
        table(
            rows(US, 20, 500.0, 3),
            rows(US, 21, 500.0, 3),
            rows(US, 22, 500.0, 2),
            rows(US, 9, 502.0, 4),
            rows(US, 31, 501.0, 4),
        ),
        grid={
            (US, 20, 150): {7: 22, 33: 31},
            (US, 21, 150): {7: 22, 33: 31},
            # 9 (lane 4): 31 in its lane at dy = -1: 89 / 15 = 5.93 -> 6: cell 20; 20 and 21
            # in lane 3 at dy = -2: 88 / 15 = 5.87 -> 6: cell 7, the larger id 21 wins.
            (US, 9, 150): {20: 31, 7: 21},
        },
        kept_frames={(US, v): KEPT for v in (9, 20, 21, 22, 31)},
    )
)

# --- a crowded lane, and lanes two over ---------------------------------------------------------
# ego 111 lane 3 y 500; in lane 3, vehicle 111 + k at y = 500 + 7.5 k for k = -11 .. 11 (k != 0):
# (dy + 90) / 15 = 6 + k / 2, half away -> ceil((12 + k) / 2): k = -11 and -10 share offset 1,
# -9 and -8 offset 2, ... (the larger k, the larger id, wins), -1 alone offset 6, 1 and 2
# offset 7, ..., 9 and 10 offset 11, 11 alone offset 12; own-lane cells are 14 + offset.
# 130 lane 5 and 131 lane 1, both at y 500, are two lanes over: in no cell of the ego's.
CROWDED = {14 + (12 + k + 1) // 2: 111 + k for k in range(-11, 12) if k != 0}
CASES.append(
    Case(
        "crowded_lane_and_two_lanes_over",
        table(
            rows(US, 111, 500.0, 3),
            *(rows(US, 111 + k, 500.0 + 7.5 * k, 3) for k in range(-11, 12) if k != 0),
            rows(US, 130, 500.0, 5),
            rows(US, 131, 500.0, 1),
        ),
        grid={
            (US, 111, 150): {15: 101, 16: 103, 17: 105, 18: 107, 19: 109, 20: 110}
            | {21: 113, 22: 115, 23: 117, 24: 119, 25: 121, 26: 122},
        },
    )
)
assert CASES[-1].grid[(US, 111, 150)] == CROWDED  # the worked-out cells agree with the rule

# --- lateral labels: track ends, a change and a change back -----------------------------------
# 41: lane 3 for rows 0-4, lane 2 after. Row 30 (frame 130): ub = 70 (lane 2), lb = 0 (lane 3):
#     not 3 (2 > 2 no, 2 > 3 no); lane[i] 2 < lane[lb] 3 -> 2 (left). Row 45: lb = 5 -> 1.
#     Row 0: lb = 0, ub = 40 (lane 2 < 3) -> 2. Row 99: lb = 59, ub = 99 -> 1.
# 42: lane 2 for rows 0-94, lane 3 for 95-99. Row 70: ub = min(99, 110) = 99, lane 3 > 2 -> 3.
#     Row 54: ub = 94 -> 1. Row 99 (last): lb = 59 lane 2 < 3 -> 3. Row 0: ub 40 -> 1.
# 43: lane 2, but lane 3 for rows 60-69 (a change and a change back within 40 rows).
#     Row 40: ub = 80 (2), lb = 0 (2) -> 1, though it changes at row 60. Row 55: ub 95 -> 1.
#     Row 65: lane 3 > lane[lb = 25] = 2 -> 3. Row 75: lb = 35 (2), ub = 99 (2) -> 1.
# The three are 1,000 ft apart: no grid interplay.
CASES.append(
    Case(
        "lateral_labels",
        table(
            rows(US, 41, 100.0, lambda i: 3 if i < 5 else 2),
            rows(US, 42, 1100.0, lambda i: 2 if i < 95 else 3),
            rows(US, 43, 2100.0, lambda i: 3 if 60 <= i < 70 else 2),
        ),
        lat={
            (US, 41, 130): 2,
            (US, 41, 145): 1,
            (US, 41, 100): 2,
            (US, 41, 199): 1,
            (US, 42, 170): 3,
            (US, 42, 154): 1,
            (US, 42, 199): 3,
            (US, 42, 100): 1,
            (US, 43, 140): 1,
            (US, 43, 155): 1,
            (US, 43, 165): 3,
            (US, 43, 175): 1,
        },
        kept_frames={(US, v): KEPT for v in (41, 42, 43)},
    )
)

# --- longitudinal labels -----------------------------------------------------------------------
# Row 50 (frame 150): lb = 20, ub = min(99, 100) = 99.
# 60: y 300 for rows 0-59, then 300 + (i - 59): v_hist = 0 / 30 = 0, v_fut = 40 / 49 > 0:
#     +inf, not < 0.8 -> 1.
# 61: the same backwards (300 - (i - 59)): v_fut < 0: -inf < 0.8 -> 2.
# 62: y 300 always: 0 / 0 = NaN, NaN < 0.8 is false -> 1.
# 63: y 5 i up to row 50, then 250 + (i - 50): v_hist = 150 / 30 = 5, v_fut = 49 / 49 = 1:
#     0.2 < 0.8 -> 2.
# 64: y 5 i up to row 50, then 250 + 4 (i - 50): v_fut / v_hist = 4 / 5 = 0.8 (float32
#     0.800000011920929): not < 0.8 -> 1.
# First and last rows: ub == i or lb == i -> 1 whatever the speeds (61's last row too).
CASES.append(
    Case(
        "longitudinal_labels",
        table(
            rows(US, 60, lambda i: 300.0 if i < 60 else 300.0 + (i - 59), 1),
            rows(US, 61, lambda i: 1300.0 if i < 60 else 1300.0 - (i - 59), 1),
            rows(US, 62, 2300.0, 1),
            rows(US, 63, lambda i: 3300.0 + (5 * i if i <= 50 else 250 + (i - 50)), 1),
            rows(US, 64, lambda i: 4300.0 + (5 * i if i <= 50 else 250 + 4 * (i - 50)), 1),
        ),
        lon={
            (US, 60, 150): 1,
            (US, 61, 150): 2,
            (US, 62, 150): 1,
            (US, 63, 150): 2,
            (US, 64, 150): 1,
            (US, 61, 100): 1,
            (US, 61, 199): 1,
            (US, 63, 100): 1,
        },
        kept_frames={(US, v): KEPT for v in (60, 61, 62, 63, 64)},
    )
)

# --- the split: top 2,175 ---------------------------------------------------------------------
# ul1 = round(single(0.7) * 2175) = round(1522.5) = 1523 half away (Python's round: 1522);
# ul2 = round(0.8 * 2175 = 1740) = 1740. Short tracks far apart (no grid interplay).
_IDS = (1522, 1523, 1524, 1740, 1741, 2175)
CASES.append(
    Case(
        "split_top_2175",
        table(
            *(rows(US, v, 100.0 + 200 * k, 2, frames=range(100, 140)) for k, v in enumerate(_IDS))
        ),
        split={
            (US, 1522): "train",
            (US, 1523): "train",
            (US, 1524): "val",
            (US, 1740): "val",
            (US, 1741): "test",
            (US, 2175): "test",
        },
        # 40 rows, frames 100-139: kept t with 130 <= t and 139 > t + 1: 130 .. 137
        kept_frames={(US, v): tuple(range(130, 138)) for v in _IDS},
    )
)

# --- which rows are kept ------------------------------------------------------------------------
# 70: 30 rows (frames 100-129): no row 30 -> nothing kept.
# 71: 31 rows (100-130): row 30 is frame 130 but the last frame 130 is not > 131 -> nothing.
# 72: 33 rows (100-132): t = 130 only (t = 131 has its last frame at t + 1: dropped).
# 73: frames 100-129 then 140-160 (a gap): row 30 is frame 140 (rows, not frames):
#     kept t = 140 .. 158.
CASES.append(
    Case(
        "kept_rows",
        table(
            rows(US, 70, 100.0, 2, frames=range(100, 130)),
            rows(US, 71, 600.0, 2, frames=range(100, 131)),
            rows(US, 72, 1100.0, 2, frames=range(100, 133)),
            rows(US, 73, 1600.0, 2, frames=[*range(100, 130), *range(140, 161)]),
        ),
        kept_frames={
            (US, 70): (),
            (US, 71): (),
            (US, 72): (130,),
            (US, 73): tuple(range(140, 159)),
        },
    )
)


# --- lanes: US-101 caps 7 and 8 at 6, I-80 keeps lane 7 ------------------------------------------
# US-101: ego 82 lane 5 y 500; 80 lane 7 (-> 6) y 515: dy 15, 105 / 15 = 7 -> cell 27 + 7 = 34;
#   81 lane 8 (-> 6) y 470: dy -30, 60 / 15 = 4 -> cell 31 (31 < 34 ... both in lane L + 1).
#   From 80 (lane 6): 81 in its own lane at dy -45: 45 / 15 = 3 -> cell 17; 82 in lane 5 at
#   dy -15: 75 / 15 = 5 -> cell 6.
# I-80: the same three plus 83 lane 6 y 515. Lane 7 stays 7 (no cap), so from 82 (lane 5)
#   lane 6 holds only 83 (dy 15 -> cell 34); 81 keeps lane 8 (no lane 6 or 7 at its seat).
#   From 80 (lane 7): 83 in lane 6 at dy 0: kept in L - 1 -> cell 7; 81 (lane 8) at dy -45
#   in L + 1 -> cell 27 + 3 = 30.
def _lanes(segment: str) -> list[pl.DataFrame]:
    return [
        rows(segment, 82, 500.0, 5),
        rows(segment, 80, 515.0, 7),
        rows(segment, 81, 470.0, 8),
    ]


CASES.append(
    Case(
        "lane_cap",
        table(*_lanes(US), *_lanes(I80), rows(I80, 83, 515.0, 6)),
        grid={
            (US, 82, 150): {34: 80, 31: 81},
            (US, 80, 150): {17: 81, 6: 82},
            (I80, 82, 150): {34: 83},
            (I80, 80, 150): {7: 83, 30: 81},
        },
        lane={(US, 80): 6, (US, 81): 6, (US, 82): 5, (I80, 80): 7, (I80, 81): 8, (I80, 83): 6},
        kept_frames={(US, 80): KEPT, (I80, 83): KEPT},
    )
)

# --- a neighbour in another split; a segment outside the protocol -----------------------------
# top 10: ul1 = round(7) = 7, ul2 = round(8) = 8. 7 (train) and 8 (val) side by side: 8 in
# lane 3 y 530 is in 7's grid (lane 2 y 500: dy 30, 120 / 15 = 8 -> cell 27 + 8 = 35), but
# the train split's tracks have no vehicle 8 (the loader then drops it). 10 (test) far away.
# The Lankershim segment is listed as skipped.
CASES.append(
    Case(
        "neighbour_in_another_split",
        table(
            rows(US, 7, 500.0, 2),
            rows(US, 8, 530.0, 3),
            rows(US, 10, 3000.0, 2),
            rows(OTHER, 5, 500.0, 2),
        ),
        # 8's grid: 7 in lane 2 = L - 1 at dy -30: 60 / 15 = 4 -> cell 1 + 4 = 5.
        grid={(US, 7, 150): {35: 8}, (US, 8, 150): {5: 7}},
        split={(US, 7): "train", (US, 8): "val", (US, 10): "test"},
        skipped=(OTHER,),
    )
)
CASE_BY_NAME = {c.name: c for c in CASES}
