"""Plain numpy/Python reference of docs/selection.md §2 (target vehicles) and §3 (STP samples).

Written from docs/selection.md alone, independently of ``sql/``, so that the tests can check the
DuckDB build against it. One small function per rule, per-vehicle loops, no cleverness:
clarity over speed (a 3-minute, ~400-vehicle recording takes a few seconds).

Input: a polars DataFrame with the canonical ``tracks`` columns of docs/selection.md §1, unique on
``(segment, vehicle_id, frame_id)``, rows in any order. Parameters: ``BuildParams``.

Choices the rules leave open are marked ``# RULE-AMBIGUITY:``; the literal reading is taken.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field

import numpy as np
import polars as pl

from ngsim_pipeline.params import BuildParams

N_SLOTS = 9
CRITERIA = ("T1", "T2", "T3", "T4", "T5")

# Why a candidate is not a sample: the first of these that applies, in this order.
REASONS = (
    "target_no_row",  # the target has no row at t (t falls in a gap of its track)
    "target_history",  # the target lacks a frame in t - 30 .. t - 1
    "target_future",  # the target lacks a frame in t + 1 .. t + 50
    "neighbour_no_row",  # a non-empty slot's id has no row at t (the NGSIM data fault)
    "neighbour_history",  # a non-empty slot lacks a frame in t - 30 .. t - 1
)


# ---------------------------------------------------------------------------------------------
# one vehicle's track
# ---------------------------------------------------------------------------------------------


@dataclass
class Vehicle:
    """One (segment, vehicle_id) track, rows ordered by frame_id."""

    segment: str
    vehicle_id: int
    frames: np.ndarray  # int64, strictly increasing
    lane: np.ndarray  # int64
    local_x: np.ndarray  # float64
    local_y: np.ndarray  # float64
    preceding: np.ndarray  # int64
    following: np.ndarray  # int64
    v_length: np.ndarray  # float64
    v_width: np.ndarray  # float64
    row_of: dict[int, int] = field(default_factory=dict)  # frame -> row index

    def has_frames(self, first: int, last: int) -> bool:
        """True when the track has a row at every frame first .. last (inclusive)."""
        return all(f in self.row_of for f in range(first, last + 1))


def load_vehicles(tracks: pl.DataFrame) -> dict[tuple[str, int], Vehicle]:
    """Split tracks into vehicles keyed by (segment, vehicle_id), each sorted by frame."""
    keys = ["segment", "vehicle_id", "frame_id"]
    if tracks.select(keys).is_duplicated().any():
        raise ValueError("tracks must be unique on (segment, vehicle_id, frame_id)")
    df = tracks.sort(keys)
    seg = df["segment"].to_list()
    vid = df["vehicle_id"].to_numpy().astype(np.int64)
    cols = {
        "frames": df["frame_id"].to_numpy().astype(np.int64),
        "lane": df["lane_id"].to_numpy().astype(np.int64),
        "local_x": df["local_x"].to_numpy().astype(np.float64),
        "local_y": df["local_y"].to_numpy().astype(np.float64),
        "preceding": df["preceding"].to_numpy().astype(np.int64),
        "following": df["following"].to_numpy().astype(np.int64),
        "v_length": df["v_length"].to_numpy().astype(np.float64),
        "v_width": df["v_width"].to_numpy().astype(np.float64),
    }
    vehicles: dict[tuple[str, int], Vehicle] = {}
    start = 0
    n = len(vid)
    for i in range(1, n + 1):
        if i == n or seg[i] != seg[start] or vid[i] != vid[start]:
            parts = {name: arr[start:i].copy() for name, arr in cols.items()}
            v = Vehicle(segment=seg[start], vehicle_id=int(vid[start]), **parts)
            v.row_of = {int(f): r for r, f in enumerate(v.frames)}
            vehicles[(v.segment, v.vehicle_id)] = v
            start = i
    return vehicles


# ---------------------------------------------------------------------------------------------
# docs/selection.md §2: one function per criterion
# ---------------------------------------------------------------------------------------------


def t1_never_on_ramp(v: Vehicle, params: BuildParams) -> bool:
    """T1: every row has lane_id <= max_lane_id."""
    return bool(np.all(v.lane <= params.max_lane_id))


def lane_change_rows(v: Vehicle) -> list[int]:
    """T2: indices i of the rows whose lane_id differs from row i - 1 (whatever the frame gap)."""
    return [i for i in range(1, len(v.lane)) if v.lane[i] != v.lane[i - 1]]


def t2_lane_changes_ok(n_changes: int, params: BuildParams) -> bool:
    """T2: exactly required_lane_changes lane changes."""
    return n_changes == params.required_lane_changes


def lane_change_frame(v: Vehicle, change_row: int) -> tuple[int, str]:
    """lc = the last frame in the origin lane (row before the first row in the new lane)."""
    old_lane = v.lane[change_row - 1]
    new_lane = v.lane[change_row]
    direction = "left" if new_lane < old_lane else "right"  # lane 1 is the leftmost
    return int(v.frames[change_row - 1]), direction


def track_length_ft(v: Vehicle) -> float:
    """max(local_y) - min(local_y) over the whole track, in float64."""
    return float(v.local_y.max() - v.local_y.min())


def t3_long_enough(v: Vehicle, params: BuildParams) -> bool:
    """T3: max(local_y) - min(local_y) >= min_track_length_ft."""
    return track_length_ft(v) >= params.min_track_length_ft


def local_y_at(v: Vehicle, frame: int) -> float:
    """local_y of the row at this frame."""
    return float(v.local_y[v.row_of[frame]])


def t4_inside_study_area(v: Vehicle, lc: int, params: BuildParams) -> bool:
    """T4: local_y at the lane-change frame within [lc_local_y_min_ft, lc_local_y_max_ft]."""
    y = local_y_at(v, lc)
    return params.lc_local_y_min_ft <= y <= params.lc_local_y_max_ft


def lateral_move_ft(v: Vehicle, lc: int, params: BuildParams) -> float:
    """max(local_x) - min(local_x) over the rows present in frames [lc - w, lc + w)."""
    w = params.lateral_window_frames
    inside = (v.frames >= lc - w) & (v.frames < lc + w)
    x = v.local_x[inside]  # never empty: the lc row itself is inside
    return float(x.max() - x.min())


def t5_obvious_lane_change(v: Vehicle, lc: int, params: BuildParams) -> bool:
    """T5: the lateral move over the window is strictly more than min_lateral_move_ft."""
    return lateral_move_ft(v, lc, params) > params.min_lateral_move_ft


def first_failed_criterion(v: Vehicle, params: BuildParams) -> str | None:
    """The first of T1..T5 that rejects the vehicle, None for a target."""
    if not t1_never_on_ramp(v, params):
        return "T1"
    changes = lane_change_rows(v)
    if not t2_lane_changes_ok(len(changes), params):
        return "T2"
    if not t3_long_enough(v, params):
        return "T3"
    if not changes:
        # RULE-AMBIGUITY: with required_lane_changes = 0 (not the paper's) there is no lc, so
        # T4/T5 cannot be evaluated; such a vehicle is rejected at T4.
        return "T4"
    # RULE-AMBIGUITY: with required_lane_changes > 1 the rules define no single lc; the first
    # lane change is used. The paper's value is 1, where "the" lane change is unique.
    lc, _ = lane_change_frame(v, changes[0])
    if not t4_inside_study_area(v, lc, params):
        return "T4"
    if not t5_obvious_lane_change(v, lc, params):
        return "T5"
    return None


def select_targets(tracks: pl.DataFrame, params: BuildParams) -> pl.DataFrame:
    """One row per (segment, vehicle_id): lane changes, lc, first failed criterion, is_target.

    ``lc_frame`` / ``lc_direction`` describe the vehicle's FIRST lane change and are set for
    every vehicle with at least one change (null with none), targets or not; ``lc_local_y_ft``
    and ``lateral_move_ft`` likewise. ``first_failed`` is null exactly for targets.
    """
    rows = []
    for (segment, vehicle_id), v in sorted(load_vehicles(tracks).items()):
        changes = lane_change_rows(v)
        lc, direction, y_lc, move = None, None, None, None
        if changes:
            lc, direction = lane_change_frame(v, changes[0])
            y_lc = local_y_at(v, lc)
            move = lateral_move_ft(v, lc, params)
        failed = first_failed_criterion(v, params)
        rows.append(
            {
                "segment": segment,
                "vehicle_id": vehicle_id,
                "n_rows": len(v.frames),
                "n_lane_changes": len(changes),
                "lc_frame": lc,
                "lc_direction": direction,
                "track_length_ft": track_length_ft(v),
                "lc_local_y_ft": y_lc,
                "lateral_move_ft": move,
                "first_failed": failed,
                "is_target": failed is None,
            }
        )
    schema = {
        "segment": pl.Utf8,
        "vehicle_id": pl.Int32,
        "n_rows": pl.Int64,
        "n_lane_changes": pl.Int64,
        "lc_frame": pl.Int32,
        "lc_direction": pl.Utf8,
        "track_length_ft": pl.Float64,
        "lc_local_y_ft": pl.Float64,
        "lateral_move_ft": pl.Float64,
        "first_failed": pl.Utf8,
        "is_target": pl.Boolean,
    }
    return pl.DataFrame(rows, schema=schema, orient="row") if rows else pl.DataFrame(schema=schema)


def funnel(targets: pl.DataFrame) -> dict[str, dict[str, int]]:
    """segment -> {"vehicles", "T1".."T5"}: vehicles still selected after each criterion."""
    out: dict[str, dict[str, int]] = {}
    for segment in sorted(set(targets["segment"].to_list())):
        failed = targets.filter(pl.col("segment") == segment)["first_failed"].to_list()
        remaining = len(failed)
        counts = {"vehicles": remaining}
        for criterion in CRITERIA:
            remaining -= sum(1 for f in failed if f == criterion)
            counts[criterion] = remaining
        out[segment] = counts
    return out


# ---------------------------------------------------------------------------------------------
# docs/selection.md §3: candidates, neighbour slots, samples
# ---------------------------------------------------------------------------------------------


def candidate_frames(v: Vehicle, lc: int, params: BuildParams) -> range:
    """t in [lc - w, lc + w) intersected with [first_frame, last_frame), both half-open."""
    w = params.candidate_half_window_frames
    first, last = int(v.frames[0]), int(v.frames[-1])
    # RULE-AMBIGUITY: every integer frame of the window is a candidate, also frames inside a
    # gap of the target's track (they fail with reason "target_no_row").
    return range(max(lc - w, first), min(lc + w, last))


def lane_index(vehicles: dict[tuple[str, int], Vehicle], segment: str) -> dict:
    """(frame, lane) -> [(vehicle_id, local_y), ...] of every vehicle of one segment."""
    index: dict[tuple[int, int], list[tuple[int, float]]] = {}
    for (seg, vid), v in vehicles.items():
        if seg != segment:
            continue
        for f, lane, y in zip(v.frames.tolist(), v.lane.tolist(), v.local_y.tolist(), strict=True):
            index.setdefault((f, lane), []).append((vid, y))
    return index


def nearest_in_lane(index: dict, frame: int, lane: int, y: float) -> int:
    """Vehicle in `lane` at `frame` with the smallest abs(local_y - y), ties: smaller id; 0 if none.

    No distance limit. Lanes are taken literally: lane 0 has nobody, lane 7 is next to 6.
    """
    best: tuple[float, int] | None = None
    for vid, yv in index.get((frame, lane), []):
        key = (abs(yv - y), vid)  # float64 difference; exact float ties go to the smaller id
        if best is None or key < best:
            best = key
    return 0 if best is None else best[1]


def own_columns(vehicles: dict, segment: str, vid: int, frame: int) -> tuple[int, int]:
    """(preceding, following) of a vehicle at a frame; (0, 0) for an empty slot."""
    if vid == 0:
        return 0, 0
    v = vehicles[(segment, vid)]
    r = v.row_of[frame]  # slots 3 and 4 are found among rows at this very frame
    return int(v.preceding[r]), int(v.following[r])


def neighbour_slots(vehicles: dict, index: dict, target: Vehicle, t: int) -> list[int]:
    """The 9 slot ids at frame t (slot 0 the target); slots filled independently, 0 = empty."""
    seg = target.segment
    r = target.row_of[t]
    lane = int(target.lane[r])
    y = float(target.local_y[r])
    s1 = int(target.preceding[r])  # kept as given, even without a row at t
    s2 = int(target.following[r])
    s3 = nearest_in_lane(index, t, lane - 1, y)
    s4 = nearest_in_lane(index, t, lane + 1, y)
    s5, s6 = own_columns(vehicles, seg, s3, t)
    s7, s8 = own_columns(vehicles, seg, s4, t)
    return [target.vehicle_id, s1, s2, s3, s4, s5, s6, s7, s8]


def has_row(vehicles: dict, segment: str, vid: int, frame: int) -> bool:
    """True when vehicle vid of this segment has a row at this frame."""
    v = vehicles.get((segment, vid))
    return v is not None and frame in v.row_of


def has_frames(vehicles: dict, segment: str, vid: int, first: int, last: int) -> bool:
    """True when vehicle vid of this segment has every frame first .. last."""
    v = vehicles.get((segment, vid))
    return v is not None and v.has_frames(first, last)


@dataclass
class Candidate:
    """One candidate (target, t) and what became of it."""

    segment: str
    target_id: int
    frame: int
    lc_frame: int
    lc_direction: str
    slots: list[int] | None  # None when the target has no row at t
    reason: str | None  # None for a sample
    n_missing_neighbours: int  # non-empty slot occurrences whose id has no row at t


def evaluate_candidate(
    vehicles: dict, index: dict, target: Vehicle, t: int, params: BuildParams
) -> tuple[list[int] | None, str | None, int]:
    """(slots, reason or None for a sample, missing-neighbour count) of one candidate."""
    h, f = params.history_frames, params.future_frames
    seg = target.segment
    if t not in target.row_of:
        return None, "target_no_row", 0
    slots = neighbour_slots(vehicles, index, target, t)
    neighbours = [s for s in slots[1:] if s != 0]  # duplicates kept and counted
    # RULE-AMBIGUITY: "the build counts how often that happened": counted here per candidate, as
    # slot occurrences, for every candidate whose target has a row at t, whatever else rejects it.
    missing = sum(1 for s in neighbours if not has_row(vehicles, seg, s, t))
    if not target.has_frames(t - h, t):
        return slots, "target_history", missing
    if not target.has_frames(t + 1, t + f):
        return slots, "target_future", missing
    if missing:
        return slots, "neighbour_no_row", missing
    if not all(has_frames(vehicles, seg, s, t - h, t) for s in neighbours):
        return slots, "neighbour_history", missing
    return slots, None, missing


def _candidates(tracks: pl.DataFrame, targets: pl.DataFrame, params: BuildParams):
    """Every candidate of every target, in (segment, target_id, frame) order, plus vehicles."""
    vehicles = load_vehicles(tracks)
    chosen = targets.filter(pl.col("is_target")).sort(["segment", "vehicle_id"])
    indexes: dict[str, dict] = {}
    out: list[Candidate] = []
    for row in chosen.iter_rows(named=True):
        seg, vid = row["segment"], int(row["vehicle_id"])
        lc, direction = int(row["lc_frame"]), row["lc_direction"]
        if seg not in indexes:
            indexes[seg] = lane_index(vehicles, seg)
        target = vehicles[(seg, vid)]
        for t in candidate_frames(target, lc, params):
            slots, reason, missing = evaluate_candidate(vehicles, indexes[seg], target, t, params)
            out.append(Candidate(seg, vid, t, lc, direction, slots, reason, missing))
    return out, vehicles


def candidate_outcomes(
    tracks: pl.DataFrame, targets: pl.DataFrame, params: BuildParams
) -> pl.DataFrame:
    """One row per candidate (segment, target_id, frame): is_sample, reason (see REASONS), counts.

    ``n_missing_neighbours`` counts the non-empty slots 1-8 (duplicates counted) whose id has no
    row at t, for every candidate whose target has a row at t (0 otherwise), whatever else
    rejects it; ``slot_ids`` is null when the target has no row at t.
    """
    cands, _ = _candidates(tracks, targets, params)
    schema = {
        "segment": pl.Utf8,
        "target_id": pl.Int32,
        "frame": pl.Int32,
        "lc_frame": pl.Int32,
        "is_sample": pl.Boolean,
        "reason": pl.Utf8,
        "n_neighbours": pl.Int64,
        "n_missing_neighbours": pl.Int64,
        "slot_ids": pl.List(pl.Int32),
    }
    rows = [
        {
            "segment": c.segment,
            "target_id": c.target_id,
            "frame": c.frame,
            "lc_frame": c.lc_frame,
            "is_sample": c.reason is None,
            "reason": c.reason,
            "n_neighbours": None if c.slots is None else sum(1 for s in c.slots[1:] if s),
            "n_missing_neighbours": c.n_missing_neighbours,
            "slot_ids": c.slots,
        }
        for c in cands
    ]
    return pl.DataFrame(rows, schema=schema, orient="row") if rows else pl.DataFrame(schema=schema)


def history_frames_of(t: int, params: BuildParams) -> list[int]:
    """Down-sampled history frames t - 30, t - 28, ..., t."""
    return list(range(t - params.history_frames, t + 1, params.history_step_frames))


def future_frames_of(t: int, params: BuildParams) -> list[int]:
    """Down-sampled future frames t + 5, t + 10, ..., t + 50."""
    step = params.future_step_frames
    return list(range(t + step, t + params.future_frames + 1, step))


def build_samples(
    tracks: pl.DataFrame, targets: pl.DataFrame, params: BuildParams
) -> dict[str, np.ndarray]:
    """The STP samples as arrays, rows sorted by (segment, target_id, frame).

    Keys: segment, lc_direction (object arrays of str), target_id, frame, lc_frame (int32),
    slot_ids (N,9) int32, hist (N,9,P,2) float32 [slot, step, (x, y)], hist_mask (N,9) bool,
    fut (N,F,2) float32, origin (N,2) float64, slot_lane (N,9) int8, slot_size (N,9,2) float32
    (v_length, v_width at t); zeros where a slot is empty.
    """
    cands, vehicles = _candidates(tracks, targets, params)
    samples = [c for c in cands if c.reason is None]
    n, p, q = len(samples), params.history_points, params.future_points
    out = {
        "segment": np.array([c.segment for c in samples], dtype=object),
        "target_id": np.array([c.target_id for c in samples], dtype=np.int32),
        "frame": np.array([c.frame for c in samples], dtype=np.int32),
        "lc_frame": np.array([c.lc_frame for c in samples], dtype=np.int32),
        "lc_direction": np.array([c.lc_direction for c in samples], dtype=object),
        "slot_ids": np.zeros((n, N_SLOTS), dtype=np.int32),
        "hist": np.zeros((n, N_SLOTS, p, 2), dtype=np.float32),
        "hist_mask": np.zeros((n, N_SLOTS), dtype=bool),
        "fut": np.zeros((n, q, 2), dtype=np.float32),
        "origin": np.zeros((n, 2), dtype=np.float64),
        "slot_lane": np.zeros((n, N_SLOTS), dtype=np.int8),
        "slot_size": np.zeros((n, N_SLOTS, 2), dtype=np.float32),
    }
    for i, c in enumerate(samples):
        t = c.frame
        target = vehicles[(c.segment, c.target_id)]
        r0 = target.row_of[t]
        ox, oy = float(target.local_x[r0]), float(target.local_y[r0])
        out["origin"][i] = (ox, oy)
        hist_frames = history_frames_of(t, params)
        assert len(hist_frames) == p
        for k, vid in enumerate(c.slots):
            out["slot_ids"][i, k] = vid
            if vid == 0:
                continue  # empty slot: zeros, mask False
            v = vehicles[(c.segment, vid)]
            out["hist_mask"][i, k] = True
            r = v.row_of[t]
            # RULE-AMBIGUITY: slot_lane and slot_size are read from the slot's row at t (NGSIM's
            # v_length / v_width are constant per vehicle anyway).
            out["slot_lane"][i, k] = v.lane[r]
            out["slot_size"][i, k] = (v.v_length[r], v.v_width[r])
            for j, fr in enumerate(hist_frames):
                rr = v.row_of[fr]
                # subtract in float64, cast to float32 once (on assignment)
                out["hist"][i, k, j, 0] = float(v.local_x[rr]) - ox
                out["hist"][i, k, j, 1] = float(v.local_y[rr]) - oy
        fut_frames = future_frames_of(t, params)
        assert len(fut_frames) == q
        for j, fr in enumerate(fut_frames):
            rr = target.row_of[fr]
            out["fut"][i, j, 0] = float(target.local_x[rr]) - ox
            out["fut"][i, j, 1] = float(target.local_y[rr]) - oy
    return out


# ---------------------------------------------------------------------------------------------
# docs/selection.md §3: split
# ---------------------------------------------------------------------------------------------


def round_half_up(x: float) -> int:
    """floor(x + 0.5) in float64: the rounding of every fraction-to-count in the split."""
    # RULE-AMBIGUITY: the rules name no rounding; half rounds up (not Python's half-to-even),
    # written so that SQL can say exactly the same: floor(x + 0.5) on a DOUBLE.
    return math.floor(x + 0.5)


def resolve_size(size: float, n_samples: int, fallback_fraction: float) -> int:
    """How many samples a --val-size / --test-size asks for, out of n_samples.

    size < 1 is a fraction: floor(size * n + 0.5). size >= 1 is a count; a count of half the
    samples or more (2 * count >= n) falls back to floor(n * fallback_fraction + 0.5).
    The result is capped at n.
    """
    if size < 1:
        # RULE-AMBIGUITY: the fallback is written for counts only, so a fraction >= 0.5 is used
        # as given.
        k = round_half_up(size * n_samples)
    else:
        count = int(size)  # RULE-AMBIGUITY: a non-integer count (e.g. 12.7) is truncated
        k = round_half_up(n_samples * fallback_fraction) if 2 * count >= n_samples else count
    return min(k, n_samples)


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def split_sizes(n_samples: int, params: BuildParams) -> tuple[int, int]:
    """(validation size, test size) requested, both resolved against all n_samples."""
    # RULE-AMBIGUITY: test_size is resolved like val_size (same fallback share, "half" of ALL
    # samples), and then taken after validation from what is left.
    n_val = resolve_size(params.val_size, n_samples, params.fallback_val_fraction)
    n_test = resolve_size(params.test_size, n_samples, params.fallback_val_fraction)
    return n_val, n_test


def assign_split(samples: dict[str, np.ndarray], params: BuildParams) -> np.ndarray:
    """'train' / 'val' / 'test' per sample (docs/selection.md §3, Split), no random generator."""
    segs = [str(s) for s in samples["segment"]]
    tids = [int(x) for x in samples["target_id"]]
    frames = [int(x) for x in samples["frame"]]
    n = len(segs)
    n_val, n_test = split_sizes(n, params)
    split = np.array(["train"] * n, dtype=object)
    seed = params.seed
    if params.split == "random":
        # the samples in ascending order of their hex digest (ties, never seen, by key)
        order = sorted(range(n), key=lambda i: (_sha(f"{seed}/{segs[i]}/{tids[i]}/{frames[i]}"), i))
        for i in order[:n_val]:
            split[i] = "val"
        for i in order[n_val : n_val + n_test]:
            split[i] = "test"
        return split
    # vehicle: whole targets in ascending order of their digest until >= N samples are in
    members: dict[tuple[str, int], list[int]] = {}
    for i in range(n):
        members.setdefault((segs[i], tids[i]), []).append(i)
    order_t = sorted(members, key=lambda k: (_sha(f"{seed}/{k[0]}/{k[1]}"), k))
    pos = 0
    for name, wanted in (("val", n_val), ("test", n_test)):
        taken = 0
        while taken < wanted and pos < len(order_t):
            for i in members[order_t[pos]]:
                split[i] = name
            taken += len(members[order_t[pos]])
            pos += 1
    return split


__all__ = [
    "CRITERIA",
    "N_SLOTS",
    "REASONS",
    "assign_split",
    "build_samples",
    "candidate_outcomes",
    "first_failed_criterion",
    "funnel",
    "resolve_size",
    "round_half_up",
    "select_targets",
    "split_sizes",
]
