"""Plain-Python reference of the CS-LSTM protocol (docs/cslstm.md §1-§6).

Written from the contract alone, rule by rule, independently of ``sql/``: no DuckDB, every
number a numpy float32 scalar where the contract says single precision. Slow on purpose
(loops over rows); meant for recordings of a few minutes.

Input: a polars DataFrame with the canonical ``tracks`` columns (docs/selection.md §1), unique on
``(segment, vehicle_id, frame_id)``, rows in any order.
Output: :class:`CslstmReference`: the kept rows of every split in the `.mat` order
(``ds_id``, ``vehicle_id``, ``frame``) and the split's tracks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import polars as pl

# §1: ds_id of each segment; any other segment is skipped.
DS_IDS = {
    "us-101/0750am-0805am": 1,
    "us-101/0805am-0820am": 2,
    "us-101/0820am-0835am": 3,
    "i-80/0400pm-0415pm": 4,
    "i-80/0500pm-0515pm": 5,
    "i-80/0515pm-0530pm": 6,
}
CAPPED_DS = (1, 2, 3)  # §2: US-101's lanes 6, 7, 8 become lane 6
LANE_CAP = 6
SPLITS = ("train", "val", "test")
F32 = np.float32


def matlab_round(value: np.float32) -> int:
    """MATLAB's round: half away from zero (of the exact float32 value)."""
    exact = float(value)
    return int(math.floor(abs(exact) + 0.5)) * (1 if exact >= 0 else -1)


@dataclass
class Track:
    """One vehicle's rows in order: frames, float32 x, y and the capped lane."""

    frames: list[int]
    x: list[np.float32]
    y: list[np.float32]
    lane: list[int]


@dataclass
class CslstmReference:
    """Kept rows (one list per column, `.mat` order) and the split's tracks."""

    rows: dict[str, list]
    tracks: dict[tuple[str, int, int], Track]
    skipped_segments: list[str]


def lateral(lanes: list[int], i: int) -> int:
    """§3 lateral label of row i: 3 right, 2 left, 1 keep (rows lb, i, ub only)."""
    n = len(lanes)
    ub = min(n - 1, i + 40)
    lb = max(0, i - 40)
    if lanes[ub] > lanes[i] or lanes[i] > lanes[lb]:
        return 3
    if lanes[ub] < lanes[i] or lanes[i] < lanes[lb]:
        return 2
    return 1


def longitudinal(y: list[np.float32], i: int) -> int:
    """§3 longitudinal label of row i: 2 braking when v_fut / v_hist < 0.8 in float32."""
    n = len(y)
    ub = min(n - 1, i + 50)
    lb = max(0, i - 30)
    if ub == i or lb == i:
        return 1
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        v_hist = F32(y[i] - y[lb]) / F32(i - lb)
        v_fut = F32(y[ub] - y[i]) / F32(ub - i)
        ratio = F32(v_fut / v_hist)
    assert isinstance(ratio, np.float32)
    return 2 if ratio < 0.8 else 1


def grid_cells(lane: int, y0: np.float32, at_frame: list[tuple[int, int, np.float32]]) -> list[int]:
    """§4: the 39 cells of a row in lane `lane` at `y0`, from (vehicle, lane, y) at its frame."""
    grid = [0] * 39
    # rows in the rows' order (vehicle id ascending): the last one written into a cell wins
    for vehicle_id, other_lane, y in sorted(at_frame):
        if other_lane == lane - 1:
            base = 1
        elif other_lane == lane:
            base = 14
        elif other_lane == lane + 1:
            base = 27
        else:
            continue
        dy = F32(y - y0)
        if not abs(dy) < 90:
            continue
        if base == 14 and dy == 0:
            continue
        cell = base + matlab_round(F32(F32(dy + F32(90)) / F32(15)))
        grid[cell - 1] = vehicle_id
    return grid


def split_bounds(top: int) -> tuple[int, int]:
    """§5: ul1 = round(0.7 * top), ul2 = round(0.8 * top) in float32, half away."""
    return matlab_round(F32(F32(0.7) * F32(top))), matlab_round(F32(F32(0.8) * F32(top)))


def split_of(vehicle_id: int, ul1: int, ul2: int) -> str:
    """§5: train up to ul1, val up to ul2, test above."""
    if vehicle_id <= ul1:
        return "train"
    if vehicle_id <= ul2:
        return "val"
    return "test"


def is_kept(track: Track, i: int) -> bool:
    """§6: at least 31 rows, frame of row 30 <= t, last frame > t + 1."""
    t = track.frames[i]
    return len(track.frames) >= 31 and track.frames[30] <= t and track.frames[-1] > t + 1


def build_reference(tracks: pl.DataFrame) -> CslstmReference:
    """The protocol's kept rows and split tracks computed row by row."""
    skipped = sorted(set(tracks["segment"].to_list()) - set(DS_IDS))
    per_ds: dict[int, dict[int, Track]] = {}
    for row in tracks.sort("segment", "vehicle_id", "frame_id").iter_rows(named=True):
        ds = DS_IDS.get(row["segment"])
        if ds is None:
            continue
        lane = min(row["lane_id"], LANE_CAP) if ds in CAPPED_DS else row["lane_id"]
        t = per_ds.setdefault(ds, {}).setdefault(row["vehicle_id"], Track([], [], [], []))
        t.frames.append(row["frame_id"])
        t.x.append(F32(row["local_x"]))
        t.y.append(F32(row["local_y"]))
        t.lane.append(lane)

    out: dict[str, list] = {
        k: []
        for k in ("split", "ds_id", "vehicle_id", "frame", "x", "y", "lane", "lat", "lon", "grid")
    }
    split_tracks: dict[tuple[str, int, int], Track] = {}
    for split in SPLITS:
        for ds in sorted(per_ds):
            vehicles = per_ds[ds]
            ul1, ul2 = split_bounds(max(vehicles))
            by_frame: dict[int, list[tuple[int, int, np.float32]]] = {}
            for vid, t in vehicles.items():
                for f, lane, y in zip(t.frames, t.lane, t.y, strict=True):
                    by_frame.setdefault(f, []).append((vid, lane, y))
            for vid in sorted(vehicles):
                if split_of(vid, ul1, ul2) != split:
                    continue
                t = vehicles[vid]
                split_tracks[(split, ds, vid)] = t
                for i, frame in enumerate(t.frames):
                    if not is_kept(t, i):
                        continue
                    out["split"].append(split)
                    out["ds_id"].append(ds)
                    out["vehicle_id"].append(vid)
                    out["frame"].append(frame)
                    out["x"].append(t.x[i])
                    out["y"].append(t.y[i])
                    out["lane"].append(t.lane[i])
                    out["lat"].append(lateral(t.lane, i))
                    out["lon"].append(longitudinal(t.y, i))
                    out["grid"].append(grid_cells(t.lane[i], t.y[i], by_frame[frame]))
    return CslstmReference(out, split_tracks, skipped)
