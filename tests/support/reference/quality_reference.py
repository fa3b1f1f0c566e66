"""The plausibility checks and the symmetric EMA, as plain numpy loops over the definitions.

Independent of the SQL: rows are grouped into runs by walking each vehicle's frames, and
every count follows the wording of `docs/quality.md` line by line.
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

DT = 0.1  # s, the NGSIM frame interval
FT_TO_M = 0.3048


def runs_of(frames: np.ndarray) -> list[np.ndarray]:
    """Index arrays of the runs (consecutive frames) of one vehicle's rows, frames sorted."""
    order = np.argsort(frames, kind="stable")
    runs, current = [], [order[0]] if len(order) else []
    for prev, nxt in zip(order[:-1], order[1:], strict=True):
        if frames[nxt] == frames[prev] + 1:
            current.append(nxt)
        else:
            runs.append(np.array(current))
            current = [nxt]
    if current:
        runs.append(np.array(current))
    return runs


def sema(values: np.ndarray, window_s: float) -> np.ndarray:
    """The symmetric EMA of one run's values, straight from the formula."""
    delta = window_s / DT
    reach = math.floor(3 * window_s / DT + 0.5)  # halves away from zero, as SQL round()
    n = len(values)
    out = np.empty(n)
    for i in range(1, n + 1):
        d = min(reach, i - 1, n - i)
        ks = np.arange(i - d, i + d + 1)
        w = np.exp(-np.abs(i - ks) / delta)
        # x[i] + sum (x[k] - x[i]) w / sum w: the formula's value, and a standing vehicle's
        # position exactly (no rounding makes it move)
        out[i - 1] = values[i - 1] + np.sum((values[ks - 1] - values[i - 1]) * w) / np.sum(w)
    return out


def smooth_tracks(tracks: dict[str, np.ndarray], window_s: float) -> dict[str, np.ndarray]:
    """local_x and local_y of every row smoothed run by run (same row order as given)."""
    out_x = np.array(tracks["local_x"], dtype=float)
    out_y = np.array(tracks["local_y"], dtype=float)
    for rows in _vehicle_rows(tracks).values():
        for run in runs_of(tracks["frame_id"][rows]):
            idx = rows[run]
            out_x[idx] = sema(tracks["local_x"][idx].astype(float), window_s)
            out_y[idx] = sema(tracks["local_y"][idx].astype(float), window_s)
    return {"local_x": out_x, "local_y": out_y}


def _vehicle_rows(tracks: dict[str, np.ndarray]) -> dict[tuple, np.ndarray]:
    groups: dict[tuple, list[int]] = defaultdict(list)
    for i, key in enumerate(zip(tracks["segment"], tracks["vehicle_id"], strict=True)):
        groups[key].append(i)
    return {key: np.array(rows) for key, rows in groups.items()}


def checks(
    tracks: dict[str, np.ndarray],
    *,
    max_accel_mps2: float = 3.0,
    max_speed_gap_fps: float = 5.0,
    flicker_frames: int = 10,
) -> dict[str, dict[str, tuple[int, int]]]:
    """segment -> check -> (count, of), for the five checks."""
    out: dict[str, dict[str, list[int]]] = defaultdict(lambda: {k: [0, 0] for k in _CHECK_NAMES})
    y, v_vel, lane = tracks["local_y"], tracks["v_vel"], tracks["lane_id"]
    for (segment, _vid), rows in _vehicle_rows(tracks).items():
        result = out[segment]
        for run in runs_of(tracks["frame_id"][rows]):
            idx = rows[run]
            frames = tracks["frame_id"][idx]
            for j in range(1, len(idx) - 1):  # interior rows
                prev, here, nxt = y[idx[j - 1]], y[idx[j]], y[idx[j + 1]]
                v = (nxt - prev) / 0.2
                a = (nxt - 2.0 * here + prev) / 0.01
                for name in ("hard_acceleration", "backward_motion", "speed_disagreement"):
                    result[name][1] += 1
                result["hard_acceleration"][0] += abs(a) * FT_TO_M > max_accel_mps2
                result["backward_motion"][0] += v < 0
                result["speed_disagreement"][0] += abs(v_vel[idx[j]] - v) > max_speed_gap_fps
            for j in range(1, len(idx)):
                left, now = lane[idx[j - 1]], lane[idx[j]]
                if now == left:
                    continue
                result["lane_flicker"][1] += 1
                later = [
                    k
                    for k in range(j + 1, len(idx))
                    if frames[k] <= frames[j] + flicker_frames and lane[idx[k]] == left
                ]
                result["lane_flicker"][0] += bool(later)
    _overlaps(tracks, out)
    return {seg: {k: (int(c), int(o)) for k, (c, o) in r.items()} for seg, r in out.items()}


_CHECK_NAMES = (
    "hard_acceleration",
    "backward_motion",
    "speed_disagreement",
    "overlap",
    "lane_flicker",
)


def _overlaps(tracks: dict[str, np.ndarray], out: dict) -> None:
    """For each row, the row with the smallest local_y above it (ties: smallest id)."""
    places: dict[tuple, list[int]] = defaultdict(list)
    for i, key in enumerate(
        zip(tracks["segment"], tracks["frame_id"], tracks["lane_id"], strict=True)
    ):
        places[key].append(i)
    y, length, vid = tracks["local_y"], tracks["v_length"], tracks["vehicle_id"]
    for (segment, _frame, _lane), rows in places.items():
        for i in rows:
            out[segment]["overlap"][1] += 1
            above = [k for k in rows if y[k] > y[i]]
            if not above:
                continue
            ahead = min(above, key=lambda k: (y[k], vid[k]))
            out[segment]["overlap"][0] += y[ahead] - length[ahead] < y[i]
