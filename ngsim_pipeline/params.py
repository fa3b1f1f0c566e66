"""Every rule of docs/selection.md as one named parameter; the defaults are the paper's preset.

The field names are the ``$names`` bound into ``sql/``: a test checks that every
``$name`` a SQL file uses is a field here, so no threshold lives anywhere else. (Over 300
lines on purpose: every rule of every task is one commented field in this one place.)
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from ngsim_pipeline.sources.segments import LOCATIONS
from ngsim_pipeline.tasks import TASKS as _TASK_FOLDERS
from ngsim_pipeline.tasks import all_presets, preset_params

# Every task the pipeline builds (the table in ngsim_pipeline/tasks names them).
TASKS = tuple(_TASK_FOLDERS)
SPLITS = ("random", "vehicle")
_INT32_MAX = 2**31 - 1
_COUNT_MAX = 2**53  # a sample count, exact in the DOUBLE that holds val_size
# docs/cslstm.md §1, in ds_id order.
CSLSTM_SEGMENTS = (
    "us-101/0750am-0805am",
    "us-101/0805am-0820am",
    "us-101/0820am-0835am",
    "i-80/0400pm-0415pm",
    "i-80/0500pm-0515pm",
    "i-80/0515pm-0530pm",
)
# The shard mart counts a grid's occupied cells in a 64-bit mask (bits 1..62).
CSLSTM_MAX_GRID_CELLS = 62
_TUPLE_FIELDS = ("combined_locations", "cslstm_segments", "cslstm_lane_cap_locations")


@dataclass(frozen=True)
class BuildParams:
    """The selection and sample rules of docs/selection.md §2-§3 (paper preset by default)."""

    # ---------- which dataset: "stp" (docs/selection.md §2-§3), "mtp" (docs/selection.md §4,
    # docs/mtp.md) or "cslstm" (docs/cslstm.md)
    task: str = "stp"

    # ---------- which recordings (docs/selection.md §2, last paragraph)
    # Locations built from a combined CSV; per-segment files are built whatever their site.
    combined_locations: tuple[str, ...] = ("us-101",)

    # ---------- target criteria (docs/selection.md §2)
    max_lane_id: int = 6  # T1: every row has lane_id <= this (7 on-ramp, 8 off-ramp)
    required_lane_changes: int = 1  # T2: exactly this many lane changes
    min_track_length_ft: float = 1000.0  # T3: max(local_y) - min(local_y) >= this
    lc_local_y_min_ft: float = 300.0  # T4: local_y at the lane-change frame >= this
    lc_local_y_max_ft: float = 1900.0  # T4: ... and <= this
    lateral_window_frames: int = 60  # T5: window [lc - w, lc + w)
    min_lateral_move_ft: float = 10.0  # T5: max(local_x) - min(local_x) > this

    # ---------- samples (docs/selection.md §3)
    candidate_half_window_frames: int = 130  # candidates t in [lc - w, lc + w)
    history_frames: int = 30  # history t - 30 .. t (31 frames)
    future_frames: int = 50  # future t + 1 .. t + 50
    history_step_frames: int = 2  # 16 history points
    future_step_frames: int = 5  # 10 future points

    # ---------- multi-trajectory samples (docs/selection.md §4; the open choices in docs/mtp.md)
    mtp_frame_step: int = 1  # ego frames t with t % step = 0 (1: every frame)
    mtp_min_targets: int = 1  # a sample needs at least this many targets
    mtp_max_surrounding: int = 24  # surrounding vehicles kept per sample (the rest counted)

    # ---------- the CS-LSTM protocol (docs/cslstm.md; task "cslstm")
    # §1: ds_id = position in this tuple (1-based); any other segment is skipped.
    cslstm_segments: tuple[str, ...] = CSLSTM_SEGMENTS
    cslstm_lane_cap_locations: tuple[str, ...] = ("us-101",)  # §2: lane = min(lane, cap) here
    cslstm_lane_cap: int = 6  # §2: US-101's auxiliary lane, on- and off-ramp become lane 6
    cslstm_lat_window_rows: int = 40  # §3 lateral: rows i - 40 and i + 40 (clipped)
    cslstm_lon_history_rows: int = 30  # §3 longitudinal: v_hist over rows i - 30 .. i
    cslstm_lon_future_rows: int = 50  # §3 longitudinal: v_fut over rows i .. i + 50
    cslstm_braking_ratio: float = 0.8  # §3: braking when v_fut / v_hist < this (float32)
    cslstm_grid_reach_ft: float = 90.0  # §4: |dy| < this
    cslstm_grid_cell_ft: float = 15.0  # §4: cell = round((dy + reach) / this)
    cslstm_train_upto: float = 0.7  # §5: train ids <= round(this * top)
    cslstm_val_upto: float = 0.8  # §5: val ids <= round(this * top)
    cslstm_history_rows: int = 30  # §6: kept when the frame of row 30 (0-based) <= t
    cslstm_last_frame_margin: int = 1  # §6: ... and the track's last frame > t + this

    # ---------- split (docs/selection.md §3, Split)
    split: str = "random"  # "random" (paper) or "vehicle"
    val_size: float = 10000.0  # a count (>= 1) or a fraction (< 1)
    test_size: float = 0.0  # optional held-out test split, taken after validation
    seed: int = 0
    # A requested count of half the samples or more falls back to the paper's share.
    fallback_val_fraction: float = 10000.0 / 63176.0

    # ---------- traps of the shipped files, found at ingest (docs/data.md §1e; README)
    spreadsheet_row_limit: int = 1_048_575  # a file of exactly this many data rows was cut
    reused_id_max_gap_frames: int = 10  # an id absent longer than this (1 s) starts a new run
    split_reused_ids: bool = False  # each run of a reused id becomes a track of its own

    # ---------- positions and their plausibility report (docs/quality.md)
    smoothing: str = "none"  # "sema": symmetric EMA of local_x, local_y before every task
    smoothing_window_s: float = 0.5  # the EMA's T (s)
    quality_max_accel_mps2: float = 3.0  # hard acceleration: |a| above this
    quality_max_speed_gap_fps: float = 5.0  # speed disagreement: |v_Vel - v| above this
    quality_flicker_frames: int = 10  # lane flicker: back in the lane within this

    @property
    def history_points(self) -> int:
        """Number of down-sampled history points (16 for the paper)."""
        return self.history_frames // self.history_step_frames + 1

    @property
    def cslstm_grid_cells_per_lane(self) -> int:
        """Cells per lane of the CS-LSTM grid: 13 for a 90 ft reach in 15 ft cells."""
        return round(2 * self.cslstm_grid_reach_ft / self.cslstm_grid_cell_ft) + 1

    @property
    def future_points(self) -> int:
        """Number of down-sampled future points (10 for the paper)."""
        return self.future_frames // self.future_step_frames

    def replace(self, **changes: Any) -> BuildParams:
        """A copy with some fields changed, checked like the constructor."""
        return dataclasses.replace(self, **changes)

    def __post_init__(self) -> None:
        check_params(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> BuildParams:
        """Parameters from a manifest's `params` (derived and unknown keys ignored)."""
        names = {f.name for f in dataclasses.fields(cls)}
        kept = {k: v for k, v in values.items() if k in names}
        for name in _TUPLE_FIELDS:
            if name in kept:
                kept[name] = tuple(kept[name])
        return cls(**kept)

    def with_overrides(self, overrides: dict[str, str]) -> BuildParams:
        """A copy with fields set from text (`--set name=value`), converted by field type."""
        return self.replace(**self.parse_overrides(overrides))

    def parse_overrides(self, overrides: dict[str, str]) -> dict[str, Any]:
        """Field values from text, converted by the type of the field's current value."""
        from ngsim_pipeline.errors import NgsimError

        fields = {f.name: f for f in dataclasses.fields(self)}
        changes: dict[str, Any] = {}
        for name, text in overrides.items():
            if name not in fields:
                known = ", ".join(sorted(fields))
                raise NgsimError(f"unknown parameter {name!r}; known parameters: {known}")
            current = getattr(self, name)
            try:
                if isinstance(current, bool):
                    changes[name] = text.lower() in ("1", "true", "yes")
                elif isinstance(current, int):
                    changes[name] = int(text)
                elif isinstance(current, float):
                    changes[name] = float(text)
                elif isinstance(current, tuple):
                    changes[name] = tuple(part.strip() for part in text.split(",") if part.strip())
                else:
                    changes[name] = text
            except ValueError:
                kind = type(current).__name__
                raise NgsimError(f"parameter {name} expects {kind}, got {text!r}") from None
        return changes

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (tuples as lists), keys sorted."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for name in _TUPLE_FIELDS:
            out[name] = list(out[name])
        return dict(sorted(out.items()))


# Allowed range (lowest, highest; None: unbounded) of every numeric field. Numbers must be
# finite; integers stay within INTEGER, since the SQL does frame arithmetic on them.
RANGES: dict[str, tuple[float | None, float | None]] = {
    "max_lane_id": (1, _INT32_MAX),
    "required_lane_changes": (1, _INT32_MAX),
    "min_track_length_ft": (0.0, None),
    "lc_local_y_min_ft": (None, None),
    "lc_local_y_max_ft": (None, None),
    "lateral_window_frames": (1, _INT32_MAX),
    "min_lateral_move_ft": (0.0, None),
    "candidate_half_window_frames": (1, _INT32_MAX),
    "history_frames": (1, _INT32_MAX),
    "future_frames": (1, _INT32_MAX),
    "history_step_frames": (1, _INT32_MAX),
    "future_step_frames": (1, _INT32_MAX),
    "mtp_frame_step": (1, _INT32_MAX),
    "mtp_min_targets": (1, _INT32_MAX),
    "mtp_max_surrounding": (0, _INT32_MAX),
    "val_size": (0.0, _COUNT_MAX),
    "test_size": (0.0, _COUNT_MAX),
    "seed": (0, _INT32_MAX),
    "fallback_val_fraction": (0.0, 1.0),
    "spreadsheet_row_limit": (1, _INT32_MAX),
    "reused_id_max_gap_frames": (1, _INT32_MAX),
    "cslstm_lane_cap": (1, _INT32_MAX),
    "cslstm_lat_window_rows": (1, _INT32_MAX),
    "cslstm_lon_history_rows": (1, _INT32_MAX),
    "cslstm_lon_future_rows": (1, _INT32_MAX),
    "cslstm_braking_ratio": (0.0, None),
    "cslstm_grid_reach_ft": (0.0, None),
    "cslstm_grid_cell_ft": (0.0, None),
    "cslstm_train_upto": (0.0, 1.0),
    "cslstm_val_upto": (0.0, 1.0),
    "cslstm_history_rows": (0, _INT32_MAX),
    "cslstm_last_frame_margin": (0, _INT32_MAX),
    "smoothing_window_s": (0.01, 60.0),
    "quality_max_accel_mps2": (0.0, None),
    "quality_max_speed_gap_fps": (0.0, None),
    "quality_flicker_frames": (1, _INT32_MAX),
}
# Text fields with a fixed set of values.
CHOICES: dict[str, tuple[str, ...]] = {
    "task": TASKS,
    "split": SPLITS,
    "smoothing": ("none", "sema"),
}


def _number_problem(name: str, value: Any) -> str | None:
    """Why a numeric field's value is out of its range, or None."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"{name} must be a number, got {value!r}"
    if not math.isfinite(value):
        return f"{name} must be a finite number, got {value}"
    low, high = RANGES.get(name, (None, None))
    if low is not None and value < low:
        return f"{name} must be >= {low:g}, got {value:g}"
    if high is not None and value > high:
        return f"{name} must be <= {high:g}, got {value:g}"
    return None


def params_problems(params: BuildParams) -> list[str]:
    """Every rule the parameters break, as messages (empty when they are valid)."""
    problems = []
    for field in dataclasses.fields(params):
        value = getattr(params, field.name)
        if field.name in CHOICES and value not in CHOICES[field.name]:
            known = ", ".join(CHOICES[field.name])
            problems.append(f"{field.name} must be one of {known}, got {value!r}")
        elif isinstance(field.default, (int, float)) and not isinstance(field.default, bool):
            problem = _number_problem(field.name, value)
            if problem is None and isinstance(field.default, int) and value != int(value):
                problem = f"{field.name} must be a whole number, got {value}"
            if problem:
                problems.append(problem)
    unknown = [loc for loc in params.combined_locations if loc not in LOCATIONS]
    if not params.combined_locations or unknown:
        problems.append(
            f"combined_locations must name sites among {', '.join(LOCATIONS)},"
            f" got {','.join(params.combined_locations) or 'none'}"
        )
    if problems:  # the rules below compare fields that are already numbers in range
        return problems
    p = params
    if p.history_step_frames > p.history_frames or p.history_frames % p.history_step_frames:
        problems.append("history_frames must be a multiple of history_step_frames")
    if p.future_step_frames > p.future_frames or p.future_frames % p.future_step_frames:
        problems.append("future_frames must be a multiple of future_step_frames")
    for name in ("val_size", "test_size"):
        size = getattr(p, name)
        if size >= 1 and size != int(size):
            problems.append(f"{name} must be a fraction below 1 or a whole count, got {size}")
    if 0 < p.val_size < 1 and 0 < p.test_size < 1 and p.val_size + p.test_size >= 1:
        problems.append(
            f"val_size + test_size must be below 1 as fractions, to leave training samples;"
            f" got {p.val_size:g} + {p.test_size:g}"
        )
    if p.lc_local_y_min_ft > p.lc_local_y_max_ft:
        problems.append("lc_local_y_min_ft must be <= lc_local_y_max_ft")
    if not 0 < p.cslstm_train_upto <= p.cslstm_val_upto <= 1:
        problems.append("need 0 < cslstm_train_upto <= cslstm_val_upto <= 1")
    if p.cslstm_grid_cell_ft <= 0 or p.cslstm_grid_reach_ft <= 0:
        problems.append("cslstm_grid_cell_ft and cslstm_grid_reach_ft must be > 0")
    elif 3 * p.cslstm_grid_cells_per_lane > CSLSTM_MAX_GRID_CELLS:
        problems.append(
            f"cslstm_grid_reach_ft / cslstm_grid_cell_ft give {3 * p.cslstm_grid_cells_per_lane}"
            f" grid cells; at most {CSLSTM_MAX_GRID_CELLS} are supported (the protocol's is 39)"
        )
    return problems


def check_params(params: BuildParams) -> None:
    """Raise NgsimError naming the first rule the parameters break (before any work)."""
    from ngsim_pipeline.errors import NgsimError

    problems = params_problems(params)
    if problems:
        raise NgsimError(f"invalid parameter: {problems[0]}")


PAPER_PRESET = BuildParams()  # the defaults: the paper's STP preset


def __getattr__(name: str) -> Any:
    """The presets, declared by their task folders, under the names they always had."""
    aliases = {"PAPER_MTP_PRESET": "paper-mtp", "CSLSTM_PRESET": "cslstm"}
    if name == "PRESETS":
        return all_presets()
    if name in aliases:
        return preset_params(aliases[name])
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "BuildParams",
    "PAPER_PRESET",
    "TASKS",
    "check_params",
]
