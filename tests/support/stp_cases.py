"""Hand-made boundary cases for docs/selection.md §2-§3, expectations worked out by hand.

Each case is a tiny canonical ``tracks`` table (every docs/selection.md §1 column) plus what
the rules say must come out of it, with the arithmetic in comments. Both the reference
(``tests/support/reference/stp_reference.py``) and the SQL build are checked against them.

Conventions used throughout (paper preset):
- a frame is 0.1 s; the "standard" track runs frames 1000..1200 (201 rows) at
  ``local_y = 100 + 5 * (frame - 1000)``, i.e. 100.0 .. 1100.0 ft (exact in float64), so
  T3's range is exactly 1000.0;
- a lane change at ``lc`` means lane ``a`` for frames <= lc and lane ``b`` after;
  ``local_x`` steps at the same moment (18.0 -> 6.0 for lanes 2 -> 1: a 12 ft move);
- T5's window is [lc - 60, lc + 60); candidates are [lc - 130, lc + 130) intersected with
  [first, last); a sample needs frames t - 30 .. t + 50 of the target, so on the standard
  track samples are t = 1030 .. 1150 (t - 30 >= 1000, t + 50 <= 1200).

Keys of the ``expected_*`` dicts are vehicle ids of ``Case.segment``, or ``(segment, id)``
pairs (the two-segment case); ``Case.pair(key)`` turns either into a pair.
Rows of every table are shuffled (fixed seed): implementations must order by frame themselves.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import polars as pl

DEFAULT_SEGMENT = "us-101/0750am-0805am"
OTHER_SEGMENT = "us-101/0805am-0820am"

# start = global_time - 100 * frame_id, constant per recording (selection §1); US-101's first
# recording has frame 12 at 1118846979700.
_START_MS = {DEFAULT_SEGMENT: 1118846978500, OTHER_SEGMENT: 1118847878500}

VehicleKey = int | tuple[str, int]
Column = float | int | Sequence[Any] | Callable[[int], Any]

SCHEMA = {
    "segment": pl.Utf8,
    "location": pl.Utf8,
    "vehicle_id": pl.Int32,
    "frame_id": pl.Int32,
    "total_frames": pl.Int32,
    "global_time": pl.Int64,
    "local_x": pl.Float64,
    "local_y": pl.Float64,
    "global_x": pl.Float64,
    "global_y": pl.Float64,
    "v_length": pl.Float64,
    "v_width": pl.Float64,
    "v_class": pl.Int32,
    "v_vel": pl.Float64,
    "v_acc": pl.Float64,
    "lane_id": pl.Int32,
    "preceding": pl.Int32,
    "following": pl.Int32,
    "space_headway": pl.Float64,
    "time_headway": pl.Float64,
}


def _column(value: Column, frames: Sequence[int]) -> list[Any]:
    """A scalar, a per-row sequence or a function of the frame, as one value per row."""
    if callable(value):
        return [value(f) for f in frames]
    if isinstance(value, (int, float)):
        return [value] * len(frames)
    values = list(value)
    assert len(values) == len(frames), "one value per frame"
    return values


def track(
    vehicle_id: int,
    frames: Sequence[int],
    local_x: Column,
    local_y: Column,
    lane_id: Column,
    preceding: Column = 0,
    following: Column = 0,
    segment: str = DEFAULT_SEGMENT,
    v_length: float = 15.0,
    v_width: float = 6.0,
    v_class: int = 2,
) -> pl.DataFrame:
    """One vehicle's rows with every canonical column of docs/selection.md §1 filled in."""
    frames = [int(f) for f in frames]
    xs = [float(v) for v in _column(local_x, frames)]
    ys = [float(v) for v in _column(local_y, frames)]
    start = _START_MS[segment]
    data = {
        "segment": [segment] * len(frames),
        "location": [segment.split("/")[0]] * len(frames),
        "vehicle_id": [vehicle_id] * len(frames),
        "frame_id": frames,
        "total_frames": [len(frames)] * len(frames),
        "global_time": [start + 100 * f for f in frames],
        "local_x": xs,
        "local_y": ys,
        "global_x": [6451000.0 + x for x in xs],
        "global_y": [1873000.0 + y for y in ys],
        "v_length": [v_length] * len(frames),
        "v_width": [v_width] * len(frames),
        "v_class": [v_class] * len(frames),
        "v_vel": [50.0] * len(frames),
        "v_acc": [0.0] * len(frames),
        "lane_id": _column(lane_id, frames),
        "preceding": _column(preceding, frames),
        "following": _column(following, frames),
        "space_headway": [0.0] * len(frames),
        "time_headway": [0.0] * len(frames),
    }
    return pl.DataFrame(data, schema=SCHEMA)


def y_std(frame: int) -> float:
    """The standard track's local_y: 100 ft at frame 1000, +5 ft per frame (exact)."""
    return 100.0 + 5.0 * (frame - 1000)


def span(first: int, last: int) -> list[int]:
    """Frames first .. last, inclusive."""
    return list(range(first, last + 1))


def lane_changer(
    vehicle_id: int,
    frames: Sequence[int] | None = None,
    lc: int = 1100,
    lanes: tuple[int, int] = (2, 1),
    xs: tuple[float, float] = (18.0, 6.0),
    local_y: Column = y_std,
    **columns: Any,
) -> pl.DataFrame:
    """A vehicle in lanes[0] / at xs[0] up to frame lc, in lanes[1] / at xs[1] after."""
    frames = span(1000, 1200) if frames is None else list(frames)
    return track(
        vehicle_id,
        frames,
        local_x=lambda f: xs[0] if f <= lc else xs[1],
        local_y=local_y,
        lane_id=lambda f: lanes[0] if f <= lc else lanes[1],
        **columns,
    )


def tracks_of(*parts: pl.DataFrame) -> pl.DataFrame:
    """All parts in one table, rows shuffled with a fixed seed (order must not matter)."""
    df = pl.concat(parts)
    return df[np.random.default_rng(0).permutation(df.height).tolist()]


def frames_range(first: int, stop: int) -> tuple[int, ...]:
    """Frames first .. stop - 1 (half-open, like the rules' windows)."""
    return tuple(range(first, stop))


@dataclass(frozen=True)
class Case:
    """A tiny tracks table and its outcome, worked out by hand from docs/selection.md."""

    name: str
    tracks: pl.DataFrame
    # every vehicle of the table -> first failed criterion, None for a target
    expected_first_failed: dict[VehicleKey, str | None]
    # target -> (lc_frame, direction)
    expected_lc: dict[VehicleKey, tuple[int, str]] = field(default_factory=dict)
    # every target -> its sorted sample frames, when the case pins them
    expected_sample_frames: dict[VehicleKey, tuple[int, ...]] | None = None
    # (target, frame) -> the 9 slot ids at that candidate (sample or not)
    expected_slots: dict[tuple[VehicleKey, int], tuple[int, ...]] = field(default_factory=dict)
    # (target, frame) -> {(array, *index): value}, e.g. ("hist", 3, 15): (x, y), of a sample
    expected_values: dict[tuple[VehicleKey, int], dict[tuple, Any]] = field(default_factory=dict)
    # target -> (first, stop): its candidate frames are first .. stop - 1
    expected_candidates: dict[VehicleKey, tuple[int, int]] = field(default_factory=dict)
    # target -> how many candidates have a non-empty slot whose id has no row at t
    expected_missing_neighbour_candidates: dict[VehicleKey, int] = field(default_factory=dict)
    # (target, frame) -> non-empty slot occurrences (duplicates counted) with no row at t
    expected_missing_neighbours: dict[tuple[VehicleKey, int], int] = field(default_factory=dict)
    # (target, frame) -> why rejected, in the reference's vocabulary (None = sample)
    expected_reasons: dict[tuple[VehicleKey, int], str | None] = field(default_factory=dict)
    segment: str = DEFAULT_SEGMENT

    def pair(self, key: VehicleKey) -> tuple[str, int]:
        """(segment, vehicle_id) of a key written as an id or as a pair."""
        return key if isinstance(key, tuple) else (self.segment, key)


STANDARD_SAMPLES = frames_range(1030, 1151)  # t - 30 >= 1000 and t + 50 <= 1200
EMPTY = (0, 0, 0, 0, 0, 0, 0, 0)  # slots 1-8 of a sample without neighbours

CASES: list[Case] = []

# --- T3 at its boundary ---------------------------------------------------------------------
# 10: local_y 100.0 .. 1100.0: 1100.0 - 100.0 = 1000.0 >= 1000 -> passes T3 (the rule says ">=").
#     lc = 1100, local_y(1100) = 600 in [300, 1900]; T5 window [1040, 1160): x 18 and 6,
#     move 12 > 10. Target, lc (1100, left: lane 1 < lane 2).
# 11: the same but the last row at 1099.99: 1099.99 - 100.0 = 999.99 < 1000 -> T3.
CASES.append(
    Case(
        name="t3_exactly_1000ft_and_999.99",
        tracks=tracks_of(
            lane_changer(10),
            lane_changer(11, local_y=lambda f: 1099.99 if f == 1200 else y_std(f)),
        ),
        expected_first_failed={10: None, 11: "T3"},
        expected_lc={10: (1100, "left")},
    )
)

# --- T4 at its boundaries -------------------------------------------------------------------
# 20: lc 1040, local_y(1040) = 100 + 5 * 40 = 300.0 -> in [300, 1900]; T3 range 1000.0;
#     T5 window [980, 1100): rows 1000..1099, x 18 (<= 1040) and 6 -> 12 > 10. Target.
# 21: local_y = 1000 + 5 * (f - 1000) (1000 .. 2000, range 1000.0), lc 1180:
#     local_y(1180) = 1000 + 900 = 1900.0 -> in range; T5 window [1120, 1240): 18 / 6. Target.
# 22: local_y = 99.99 + 5 * (f - 1000) over 1000..1220 (range ~1100, far from T3's edge),
#     lc 1040: local_y = 99.99 + 200 = 299.99 < 300 -> T4.
# 23: local_y = 1000.01 + 5 * (f - 1000) over 1000..1220, lc 1180: 1900.01 > 1900 -> T4.
# Lanes 2 -> 1 for all; they share lanes and so may be each other's neighbours (not pinned).
CASES.append(
    Case(
        name="t4_local_y_300_1900_inclusive",
        tracks=tracks_of(
            lane_changer(20, lc=1040),
            lane_changer(21, lc=1180, local_y=lambda f: 1000.0 + 5.0 * (f - 1000)),
            lane_changer(22, span(1000, 1220), lc=1040, local_y=lambda f: 99.99 + 5.0 * (f - 1000)),
            lane_changer(
                23, span(1000, 1220), lc=1180, local_y=lambda f: 1000.01 + 5.0 * (f - 1000)
            ),
        ),
        expected_first_failed={20: None, 21: None, 22: "T4", 23: "T4"},
        expected_lc={20: (1040, "left"), 21: (1180, "left")},
    )
)

# --- T5 at its boundary and the edges of its window -----------------------------------------
# All on the standard track, lanes 2 -> 1 at lc 1100, window [1040, 1160).
# 30: x 15.0 then 5.0: 15.0 - 5.0 = 10.0, not > 10 -> T5.
# 31: x 15.01 then 5.0: 10.01 > 10 -> target.
# 32: x 10.0 everywhere except 30.0 at frames 1039 and 1160 (both outside the half-open
#     window) -> move 0 -> T5.
# 33: x 10.0 except 30.0 at frame 1040 (first frame inside) -> move 20 -> target.
# 34: x 10.0 except 30.0 at frame 1159 (last frame inside) -> move 20 -> target.
CASES.append(
    Case(
        name="t5_lateral_move_strict_and_window_half_open",
        tracks=tracks_of(
            lane_changer(30, xs=(15.0, 5.0)),
            lane_changer(31, xs=(15.01, 5.0)),
            track(
                32,
                span(1000, 1200),
                local_x=lambda f: 30.0 if f in (1039, 1160) else 10.0,
                local_y=y_std,
                lane_id=lambda f: 2 if f <= 1100 else 1,
            ),
            track(
                33,
                span(1000, 1200),
                local_x=lambda f: 30.0 if f == 1040 else 10.0,
                local_y=y_std,
                lane_id=lambda f: 2 if f <= 1100 else 1,
            ),
            track(
                34,
                span(1000, 1200),
                local_x=lambda f: 30.0 if f == 1159 else 10.0,
                local_y=y_std,
                lane_id=lambda f: 2 if f <= 1100 else 1,
            ),
        ),
        expected_first_failed={30: "T5", 31: None, 32: "T5", 33: None, 34: None},
        expected_lc={31: (1100, "left"), 33: (1100, "left"), 34: (1100, "left")},
    )
)

# --- T1: ramps ------------------------------------------------------------------------------
# 40: standard lane changer, but lane 7 (on-ramp) at its first frame only -> T1 (its two lane
#     changes do not matter: T1 comes first).
# 41: lanes 5 -> 6 (lane 6 is allowed: <= 6), x 42 -> 54: target, direction right (6 > 5).
# 42: standard lane changer, but lane 8 (off-ramp) at its last frame -> T1.
CASES.append(
    Case(
        name="t1_ramp_lanes",
        tracks=tracks_of(
            track(
                40,
                span(1000, 1200),
                local_x=lambda f: 18.0 if f <= 1100 else 6.0,
                local_y=y_std,
                lane_id=lambda f: 7 if f == 1000 else (2 if f <= 1100 else 1),
            ),
            lane_changer(41, lanes=(5, 6), xs=(42.0, 54.0)),
            track(
                42,
                span(1000, 1200),
                local_x=lambda f: 18.0 if f <= 1100 else 6.0,
                local_y=y_std,
                lane_id=lambda f: 8 if f == 1200 else (2 if f <= 1100 else 1),
            ),
        ),
        expected_first_failed={40: "T1", 41: None, 42: "T1"},
        expected_lc={41: (1100, "right")},
    )
)

# --- T2: number of lane changes, and the order of the criteria ------------------------------
# 50: lane 2 throughout (0 changes) -> T2.
# 51: lane 3 up to 1060, 2 up to 1100, 1 after (2 changes) -> T2.
# 52: lane 2, lane 1 at frame 1101 only, lane 2 again (flicker: 2 changes) -> T2.
# 53: lane 2 throughout and only 11 frames long: fails T2 and T3, first failed T2.
# 54: one lane change but frames 1000..1100 only (range 500 < 1000), lc 1040 at y 300:
#     fails T3 first -> T3.
# 55: range 1000, lc 1020 at local_y 200 < 300 (T4) and x constant (T5): first failed T4.
# All in lanes >= 1 far from each other's use; no samples are pinned here.
CASES.append(
    Case(
        name="t2_zero_two_and_flicker",
        tracks=tracks_of(
            track(50, span(1000, 1200), 18.0, y_std, 2),
            track(
                51,
                span(1000, 1200),
                18.0,
                y_std,
                lambda f: 3 if f <= 1060 else (2 if f <= 1100 else 1),
            ),
            track(52, span(1000, 1200), 18.0, y_std, lambda f: 1 if f == 1101 else 2),
            track(53, span(1000, 1010), 18.0, y_std, 2),
            lane_changer(54, span(1000, 1100), lc=1040),
            track(55, span(1000, 1200), 18.0, y_std, lambda f: 2 if f <= 1020 else 1),
        ),
        expected_first_failed={50: "T2", 51: "T2", 52: "T2", 53: "T2", 54: "T3", 55: "T4"},
    )
)

# --- a lone target: candidate window clipped by the track, no neighbours --------------------
# 10: standard track, lc 1100. Candidates [1100 - 130, 1100 + 130) = [970, 1230) intersected
#     with [first, last) = [1000, 1200): frames 1000..1199 (200; 1200 itself is not one).
#     Samples 1030..1150 (121): t - 30 >= 1000, t + 50 <= 1200. No preceding / following, no
#     one in lanes 1 / 3 (before lc) or 0 / 2 (after): every slot empty, graph = self-loop.
# Values at t = 1030: origin (18, y_std(1030) = 250); history frames 1000, 1002, .., 1030:
#   step 0 = (18 - 18, 100 - 250) = (0, -150), step 15 = (0, 0);
#   future frames 1035, .., 1080: step 0 = (0, 275 - 250 = 25), step 9 = (0, 500 - 250 = 250).
# At t = 1098: future 1103 (step 0) is after lc: x 6 - 18 = -12, y 5 * 5 = 25.
CASES.append(
    Case(
        name="lone_target_window_clipped_no_neighbours",
        tracks=tracks_of(lane_changer(10)),
        expected_first_failed={10: None},
        expected_lc={10: (1100, "left")},
        expected_sample_frames={10: STANDARD_SAMPLES},
        expected_slots={(10, 1030): (10, *EMPTY), (10, 1150): (10, *EMPTY)},
        expected_values={
            (10, 1030): {
                ("origin",): (18.0, 250.0),
                ("hist", 0, 0): (0.0, -150.0),
                ("hist", 0, 15): (0.0, 0.0),
                ("hist", 1, 15): (0.0, 0.0),
                ("fut", 0): (0.0, 25.0),
                ("fut", 9): (0.0, 250.0),
                ("hist_mask",): (True, False, False, False, False, False, False, False, False),
                ("slot_lane",): (2, 0, 0, 0, 0, 0, 0, 0, 0),
                ("slot_size", 0): (15.0, 6.0),
                ("slot_size", 1): (0.0, 0.0),
            },
            (10, 1098): {("fut", 0): (-12.0, 25.0), ("fut", 1): (-12.0, 50.0)},
        },
        expected_candidates={10: (1000, 1200)},
        expected_missing_neighbour_candidates={10: 0},
        expected_reasons={
            (10, 1000): "target_history",
            (10, 1029): "target_history",
            (10, 1030): None,
            (10, 1150): None,
            (10, 1151): "target_future",
            (10, 1199): "target_future",
        },
    )
)

# --- candidate window bounded by lc +- 130 (half-open) --------------------------------------
# 10: frames 800..1500, local_y = 2 * (f - 800) (range 1400), lc 1100 (local_y 600).
#     Candidates [970, 1230) lie inside the track with full history and future, so every one is
#     a sample: 970..1229 (260); 1230 = lc + 130 is not a candidate.
CASES.append(
    Case(
        name="candidate_window_lc_plus_minus_130",
        tracks=tracks_of(lane_changer(10, span(800, 1500), local_y=lambda f: 2.0 * (f - 800))),
        expected_first_failed={10: None},
        expected_lc={10: (1100, "left")},
        expected_sample_frames={10: frames_range(970, 1230)},
        expected_candidates={10: (970, 1230)},
    )
)

# --- slots 3 and 4: ties, literal ids, duplicates -------------------------------------------
# Target 10: standard, lanes 2 -> 1 at 1100, x 18 -> 6; following column = 41 up to 1100
#   (a data quirk: it makes 41 appear in two slots).
# Lane 1 (x 6), frames 1000..1200:  31 at y_std + 20, 30 at y_std - 20, 29 at y_std + 50.
#   |+20| = |-20| = 20 (exact): tie, smaller id 30 wins slot 3 (29 is nearer by id, not by
#   distance). 30's own columns: preceding 31, following 0 -> slots 5, 6 = 31, 0.
# Lane 3 (x 30), frames 1000..1200:  40 at y_std + 30, 41 at y_std - 30: tie, 40 wins slot 4.
#   40's own columns: preceding 0, following 41 -> slots 7, 8 = 0, 41.
# Slots for t <= 1100 (target in lane 2): (10, 0, 41, 30, 40, 31, 0, 0, 41)  41 twice.
# For t > 1100 the target is in lane 1: lane 0 has nobody, lane 2 has nobody, its columns are
#   0 -> every slot empty.
# All neighbours have every frame 1000..1200 -> samples are the standard 1030..1150.
# Values at t = 1050: origin (18, 350).
#   slot 3 (30) at t: (6 - 18, 330 - 350) = (-12, -20)       -> hist[3, 15]
#   slot 4 (40) at 1020 (step 0): (30 - 18, 230 - 350) = (12, -120) -> hist[4, 0]
#   slot 5 (31) at t: (6 - 18, 370 - 350) = (-12, 20)          -> hist[5, 15]
#   slot 8 (41) at t: (30 - 18, 320 - 350) = (12, -30)         -> hist[8, 15], same as hist[2, 15]
#   target at 1020: (0, 200 - 350) = (0, -150) -> hist[0, 0]; fut[9] at 1100: (0, 250).
#   slot_lane (2, 0, 3, 1, 3, 1, 0, 0, 3).
# Values at t = 1090: future 1095, 1100 at x 18 (0), 1105.. at x 6 (-12): fut[1] = (0, 50),
#   fut[2] = (-12, 75), fut[9] = (-12, 250).
CASES.append(
    Case(
        name="slot_ties_smaller_id_and_duplicates",
        tracks=tracks_of(
            lane_changer(10, following=lambda f: 41 if f <= 1100 else 0),
            track(31, span(1000, 1200), 6.0, lambda f: y_std(f) + 20.0, 1),
            track(30, span(1000, 1200), 6.0, lambda f: y_std(f) - 20.0, 1, preceding=31),
            track(29, span(1000, 1200), 6.0, lambda f: y_std(f) + 50.0, 1),
            track(40, span(1000, 1200), 30.0, lambda f: y_std(f) + 30.0, 3, following=41),
            track(41, span(1000, 1200), 30.0, lambda f: y_std(f) - 30.0, 3),
        ),
        expected_first_failed={10: None, 29: "T2", 30: "T2", 31: "T2", 40: "T2", 41: "T2"},
        expected_lc={10: (1100, "left")},
        expected_sample_frames={10: STANDARD_SAMPLES},
        expected_slots={
            (10, 1030): (10, 0, 41, 30, 40, 31, 0, 0, 41),
            (10, 1100): (10, 0, 41, 30, 40, 31, 0, 0, 41),
            (10, 1101): (10, *EMPTY),
        },
        expected_values={
            (10, 1050): {
                ("origin",): (18.0, 350.0),
                ("hist", 0, 0): (0.0, -150.0),
                ("hist", 0, 15): (0.0, 0.0),
                ("hist", 3, 15): (-12.0, -20.0),
                ("hist", 4, 0): (12.0, -120.0),
                ("hist", 5, 15): (-12.0, 20.0),
                ("hist", 2, 15): (12.0, -30.0),
                ("hist", 8, 15): (12.0, -30.0),
                ("hist", 6, 15): (0.0, 0.0),
                ("fut", 9): (0.0, 250.0),
                ("slot_lane",): (2, 0, 3, 1, 3, 1, 0, 0, 3),
                ("hist_mask",): (True, False, True, True, True, True, False, False, True),
            },
            (10, 1090): {
                ("fut", 1): (0.0, 50.0),
                ("fut", 2): (-12.0, 75.0),
                ("fut", 9): (-12.0, 250.0),
            },
        },
    )
)

# --- a neighbour one frame short of 3 s history ---------------------------------------------
# Target 10: standard; its preceding column is 20 for frames 1031..1100, else 0.
# 20: lane 2, x 18, y_std + 40, frames 1031..1200 only (its first row is 1031).
#   t = 1030: preceding 0, nobody in lanes 1 / 3 -> no neighbours -> sample.
#   t = 1031 .. 1060: slot 1 = 20, which needs frames t - 30 .. t; at t = 1060 it has
#     1031..1060 (30 frames), one short of 1030..1060 -> rejected (neighbour_history).
#   t = 1061 .. 1100: 20 has 1031..1061.. -> samples, slots (10, 20, 0, ...).
#   t = 1101 .. 1150: the target is in lane 1; lane 2 (= 1 + 1) holds 20 -> slot 4 = 20, its
#     columns are 0 -> samples, slots (10, 0, 0, 0, 20, 0, 0, 0, 0).
CASES.append(
    Case(
        name="neighbour_one_frame_short_of_history",
        tracks=tracks_of(
            lane_changer(10, preceding=lambda f: 20 if 1031 <= f <= 1100 else 0),
            track(20, span(1031, 1200), 18.0, lambda f: y_std(f) + 40.0, 2),
        ),
        expected_first_failed={10: None, 20: "T2"},
        expected_lc={10: (1100, "left")},
        expected_sample_frames={10: (1030, *frames_range(1061, 1151))},
        expected_slots={
            (10, 1030): (10, *EMPTY),
            (10, 1060): (10, 20, 0, 0, 0, 0, 0, 0, 0),
            (10, 1061): (10, 20, 0, 0, 0, 0, 0, 0, 0),
            (10, 1101): (10, 0, 0, 0, 20, 0, 0, 0, 0),
        },
        expected_values={(10, 1061): {("hist", 1, 15): (0.0, 40.0), ("hist", 1, 0): (0.0, -110.0)}},
        expected_missing_neighbour_candidates={10: 0},
        expected_reasons={
            (10, 1030): None,
            (10, 1031): "neighbour_history",
            (10, 1060): "neighbour_history",
            (10, 1061): None,
        },
    )
)
# (hist[1, 0] at t = 1061 is vehicle 20 at frame 1031: y_std(1031) + 40 - y_std(1061) = -150 + 40.)

# --- a Preceding id with no row at t ---------------------------------------------------------
# Target 10: standard; preceding column 99 for frames 1040..1060, else 0.
# 99: lane 5 (not next to lanes 1-3), frames 1000..1035 only, so it has no row at 1040..1060.
#   t = 1040 .. 1060 (21 candidates): slot 1 = 99 kept as given, no row at t -> rejected and
#   counted (21 candidates with a missing neighbour).
#   At t = 1050 the following column is 99 too: slots 1 and 2 both hold 99, two missing
#   occurrences (slots are independent, duplicates counted).
#   Samples: 1030..1039 and 1061..1150 (no neighbours otherwise).
CASES.append(
    Case(
        name="preceding_id_without_row",
        tracks=tracks_of(
            lane_changer(
                10,
                preceding=lambda f: 99 if 1040 <= f <= 1060 else 0,
                following=lambda f: 99 if f == 1050 else 0,
            ),
            track(99, span(1000, 1035), 54.0, y_std, 5),
        ),
        expected_first_failed={10: None, 99: "T2"},
        expected_lc={10: (1100, "left")},
        expected_sample_frames={10: (*frames_range(1030, 1040), *frames_range(1061, 1151))},
        expected_slots={
            (10, 1040): (10, 99, 0, 0, 0, 0, 0, 0, 0),
            (10, 1050): (10, 99, 99, 0, 0, 0, 0, 0, 0),
            (10, 1039): (10, *EMPTY),
        },
        expected_missing_neighbour_candidates={10: 21},
        expected_missing_neighbours={(10, 1039): 0, (10, 1040): 1, (10, 1050): 2},
        expected_reasons={
            (10, 1039): None,
            (10, 1040): "neighbour_no_row",
            (10, 1060): "neighbour_no_row",
            (10, 1061): None,
        },
    )
)

# --- a gap in the track ---------------------------------------------------------------------
# Target 10: frames 1000..1100 in lane 2 (x 18) and 1111..1210 in lane 1 (x 6), frames
#   1101..1110 missing; local_y = y_std (range 1050). T2 compares consecutive rows: one change,
#   between the rows 1100 and 1111 -> lc = 1100 (the last frame in the origin lane), left.
#   T4: y_std(1100) = 600. T5 over the rows present in [1040, 1160): x 18 and 6 -> 12.
#   Candidates [970, 1230) ^ [1000, 1210) = 1000..1209; 1101..1110 have no target row.
#   Samples need 1000 <= t - 30, t + 50 <= 1210 and no gap frame in t - 30 .. t + 50:
#   t + 50 <= 1100 (t <= 1050) or t - 30 >= 1111 (t >= 1141): 1030..1050 and 1141..1160.
# 11: lane 5 throughout with the same gap -> 0 changes -> T2.
# 12: lanes 4 -> 5, frames 1000..1100 (x 30) and 1200..1300 (x 42); local_y = y_std (range
#   1500); lc 1100 (y 600). T5's window [1040, 1160) holds only rows 1040..1100, all at x 30:
#   move 0 -> T5 (the row at 1200 is outside the window).
CASES.append(
    Case(
        name="frame_gap_in_track",
        tracks=tracks_of(
            lane_changer(10, [*span(1000, 1100), *span(1111, 1210)]),
            track(11, [*span(1000, 1100), *span(1111, 1210)], 54.0, y_std, 5),
            lane_changer(12, [*span(1000, 1100), *span(1200, 1300)], lanes=(4, 5), xs=(30, 42)),
        ),
        expected_first_failed={10: None, 11: "T2", 12: "T5"},
        expected_lc={10: (1100, "left")},
        expected_sample_frames={10: (*frames_range(1030, 1051), *frames_range(1141, 1161))},
        expected_candidates={10: (1000, 1210)},
        expected_reasons={
            (10, 1050): None,
            (10, 1051): "target_future",
            (10, 1105): "target_no_row",
            (10, 1140): "target_history",
            (10, 1141): None,
            (10, 1160): None,
            (10, 1161): "target_future",
        },
    )
)

# --- lanes taken literally: lane 7 is next to lane 6 ----------------------------------------
# 41: lanes 5 -> 6 at 1100 (right), x 42 -> 54, standard y. Target.
# 70: lane 7 (on-ramp) throughout, x 66, y_std - 10, preceding column 41 -> T1.
#   t <= 1100: target in lane 5; lanes 4 and 6 are empty -> no neighbours.
#   t > 1100: target in lane 6; lane 7 (= 6 + 1) holds 70 -> slot 4 = 70, and 70's preceding
#   (41, the target itself) fills slot 7: (41, 0, 0, 0, 70, 0, 0, 41, 0).
# 10: lanes 2 -> 1 at 1100; after lc its lane - 1 is lane 0 (nobody): no neighbours. Target.
# Samples of both: the standard 1030..1150 (70 has every frame).
CASES.append(
    Case(
        name="lanes_literal_ramp_neighbour",
        tracks=tracks_of(
            lane_changer(41, lanes=(5, 6), xs=(42.0, 54.0)),
            track(70, span(1000, 1200), 66.0, lambda f: y_std(f) - 10.0, 7, preceding=41),
            lane_changer(10),
        ),
        expected_first_failed={10: None, 41: None, 70: "T1"},
        expected_lc={10: (1100, "left"), 41: (1100, "right")},
        expected_sample_frames={10: STANDARD_SAMPLES, 41: STANDARD_SAMPLES},
        expected_slots={
            (41, 1100): (41, *EMPTY),
            (41, 1101): (41, 0, 0, 0, 70, 0, 0, 41, 0),
            (10, 1101): (10, *EMPTY),
        },
        expected_values={
            # t = 1120: origin (54, y_std(1120) = 100 + 5 * 120 = 700)
            (41, 1120): {
                ("origin",): (54.0, 700.0),
                ("hist", 4, 15): (12.0, -10.0),  # (66 - 54, -10)
                ("hist", 7, 15): (0.0, 0.0),  # the target itself in slot 7
                ("hist", 7, 0): (-12.0, -150.0),  # frame 1090, lane 5: (42 - 54, 550 - 700)
                ("slot_lane",): (6, 0, 0, 0, 7, 0, 0, 6, 0),
            }
        },
    )
)

# --- two segments with the same ids ---------------------------------------------------------
# Segment 0750: 10 is the standard target, alone.
# Segment 0805: a vehicle 10 in lane 1 throughout (T2) and a vehicle 30 in lane 1 right beside
#   segment 0750's target. Mixing segments would give 0750/10 extra lane changes and a slot-3
#   neighbour; kept apart, 0750/10 has the standard samples and no neighbours.
CASES.append(
    Case(
        name="segments_kept_apart",
        tracks=tracks_of(
            lane_changer(10),
            track(10, span(1000, 1200), 6.0, y_std, 1, segment=OTHER_SEGMENT),
            track(30, span(1000, 1200), 6.0, y_std, 1, segment=OTHER_SEGMENT),
        ),
        expected_first_failed={
            (DEFAULT_SEGMENT, 10): None,
            (OTHER_SEGMENT, 10): "T2",
            (OTHER_SEGMENT, 30): "T2",
        },
        expected_lc={(DEFAULT_SEGMENT, 10): (1100, "left")},
        expected_sample_frames={(DEFAULT_SEGMENT, 10): STANDARD_SAMPLES},
        expected_slots={((DEFAULT_SEGMENT, 10), 1050): (10, *EMPTY)},
    )
)

CASE_BY_NAME: dict[str, Case] = {c.name: c for c in CASES}

__all__ = [
    "CASES",
    "CASE_BY_NAME",
    "Case",
    "DEFAULT_SEGMENT",
    "OTHER_SEGMENT",
    "lane_changer",
    "span",
    "track",
    "tracks_of",
    "y_std",
]
