"""From noise-free simulated states to NGSIM's 18 columns, with NGSIM-like measurement noise."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ngsim_pipeline.synth.geometry import Site
from ngsim_pipeline.synth.traffic import Trace

STOPPED_TIME_HEADWAY = 9999.99  # NGSIM's Time_Headway when the subject is not moving
MAX_ABS_ACC = 11.2  # ft/s², NGSIM's v_Acc appears bounded near this


@dataclass(frozen=True, eq=False)
class Recording:
    """One synthetic NGSIM recording: one numpy array per raw column, rows by (vehicle, frame)."""

    location: str
    segment: str  # e.g. "0750am-0805am"
    t0_ms: int  # Global_Time of frame 0
    columns: dict[str, np.ndarray]
    stats: dict[str, Any] = field(default_factory=dict)

    def __getattr__(self, name: str) -> np.ndarray:
        cols = object.__getattribute__(self, "columns")
        if name in cols:
            return cols[name]
        raise AttributeError(name)

    @property
    def rows(self) -> int:
        """Number of rows."""
        return int(self.columns["vehicle_id"].size)

    @property
    def segment_key(self) -> str:
        """The segment key (docs/selection.md §1), e.g. ``us-101/0750am-0805am``."""
        name = self.segment
        if self.location == "i-80":  # I-80 recordings are afternoon ones
            a, b = name.split("-")
            name = f"{a}pm-{b}pm"
        return f"{self.location}/{name}"


def _smooth_noise(rng: np.random.Generator, n: int, sd: float, width: int = 8) -> np.ndarray:
    """Correlated noise: white noise through a moving average, rescaled to ``sd``."""
    if n == 0:
        return np.zeros(0)
    w = rng.standard_normal(n + width)
    c = np.cumsum(w)
    ma = (c[width:] - c[:-width]) / np.sqrt(width)
    return ma[:n] * sd


def build_columns(site: Site, trace: Trace, t0_ms: int, rng: np.random.Generator) -> dict:
    """NGSIM columns from a trace: ids by entry, noise, lanes, neighbours, headways, globals."""
    veh, frame = trace.veh, trace.frame
    n_rows = veh.size
    n_all = trace.length.size
    # Vehicle_ID ascending by entry into the recording (then by spawn order).
    first = np.full(n_all, np.iinfo(np.int64).max)
    np.minimum.at(first, veh, frame)
    seen = np.flatnonzero(first < np.iinfo(np.int64).max)
    order = np.lexsort((seen, trace.spawn_step[seen], first[seen]))
    vid_of = np.zeros(n_all, dtype=np.int64)
    vid_of[seen[order]] = np.arange(1, seen.size + 1)
    vid = vid_of[veh]
    srt = np.lexsort((frame, vid))
    vid, frame, veh = vid[srt], frame[srt], veh[srt]
    y, x, v, a = trace.y[srt], trace.x[srt], trace.v[srt], trace.a[srt]

    # Lane_ID from the true lateral position: measurement noise must not make lanes flicker.
    lane_id = site.label(x, y)
    # Measurement noise: Local_X jitter, small Local_Y jitter, correlated speed/accel errors.
    local_x = np.round(x + rng.normal(0.0, 0.3, n_rows), 3)
    local_y = np.round(y + np.clip(rng.normal(0.0, 0.2, n_rows), -0.5, 0.5), 3)
    moving = np.clip(v / 3.0, 0.0, 1.0)
    v_vel = np.round(np.maximum(v + _smooth_noise(rng, n_rows, 0.35) * moving, 0.0), 2)
    v_acc = a + _smooth_noise(rng, n_rows, 1.6) * moving
    v_acc = np.round(np.clip(v_acc, -MAX_ABS_ACC, MAX_ABS_ACC), 2)
    v_acc = np.where(v_vel == 0.0, 0.0, v_acc)

    # Preceding / Following: nearest vehicle ahead / behind in the same lane at the same frame.
    by_pos = np.lexsort((local_y, lane_id, frame))
    same = np.zeros(n_rows, dtype=bool)
    if n_rows > 1:
        same[:-1] = (frame[by_pos][1:] == frame[by_pos][:-1]) & (
            lane_id[by_pos][1:] == lane_id[by_pos][:-1]
        )
    preceding = np.zeros(n_rows, dtype=np.int64)
    following = np.zeros(n_rows, dtype=np.int64)
    ahead = by_pos[1:][same[:-1]]
    behind = by_pos[:-1][same[:-1]]
    preceding[behind] = vid[ahead]
    following[ahead] = vid[behind]
    space = np.zeros(n_rows)
    space[behind] = np.round(local_y[ahead] - local_y[behind], 2)
    has_p = preceding > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        th = np.where(v_vel > 0, np.round(space / v_vel, 2), STOPPED_TIME_HEADWAY)
    time_hw = np.where(has_p, np.minimum(th, STOPPED_TIME_HEADWAY), 0.0)

    counts = np.bincount(vid, minlength=seen.size + 1)
    gx, gy = site.local_to_global(local_x, local_y)
    return {
        "vehicle_id": vid,
        "frame_id": frame,
        "total_frames": counts[vid],
        "global_time": t0_ms + 100 * frame,
        "local_x": local_x,
        "local_y": local_y,
        "global_x": np.round(gx, 3),
        "global_y": np.round(gy, 3),
        "v_length": np.round(trace.length[veh], 1),
        "v_width": np.round(trace.width[veh], 1),
        "v_class": trace.v_class[veh],
        "v_vel": v_vel,
        "v_acc": v_acc,
        "lane_id": lane_id,
        "preceding": preceding,
        "following": following,
        "space_headway": space,
        "time_headway": time_hw,
    }


def recording_stats(cols: dict, trace: Trace, site: Site) -> dict[str, Any]:
    """Key figures: rows, vehicles, lane changes per vehicle, speeds, ramp users."""
    vid, lane = cols["vehicle_id"], cols["lane_id"]
    n_rows = vid.size
    n_veh = int(np.unique(vid).size) if n_rows else 0
    change = np.zeros(n_rows, dtype=bool)
    if n_rows > 1:
        change[1:] = (vid[1:] == vid[:-1]) & (lane[1:] != lane[:-1])
    per_veh = np.bincount(vid[change], minlength=int(vid.max(initial=0)) + 1)[1:]
    on_ramp = np.unique(vid[lane == 7]).size
    off_ramp = np.unique(vid[lane == 8]).size
    v = cols["v_vel"]
    return {
        "rows": int(n_rows),
        "vehicles": n_veh,
        "frames": int(cols["frame_id"].max(initial=-1) + 1),
        "lane_changes_per_vehicle": float(per_veh.sum() / max(n_veh, 1)),
        "vehicles_with_one_lane_change": int((per_veh == 1).sum()),
        "mean_speed_fps": float(v.mean()) if n_rows else 0.0,
        "p10_speed_fps": float(np.percentile(v, 10)) if n_rows else 0.0,
        "p90_speed_fps": float(np.percentile(v, 90)) if n_rows else 0.0,
        "stopped_share": float((v == 0).mean()) if n_rows else 0.0,
        "on_ramp_vehicles": int(on_ramp),
        "off_ramp_vehicles": int(off_ramp),
        "trucks": int(np.unique(vid[cols["v_class"] == 3]).size),
        "motorcycles": int(np.unique(vid[cols["v_class"] == 1]).size),
    }
