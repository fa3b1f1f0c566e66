"""Small fake `ngsim build` folders with the exact docs/selection.md §5 schema, for the model tests.

Each fake target drives at a steady speed in lane L, changes lane (minimum-jerk, 12 ft over
4 s) at its lane-change frame, and is surrounded by up to eight vehicles in lanes L-1..L+1
at their own steady speeds. Samples are windows of these tracks, so histories, futures and
neighbours move as vehicles do; the values are random, the layout is the contract's.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

LANE_WIDTH_FT = 12.0
SLOTS = 9
HISTORY_POINTS = 16
FUTURE_POINTS = 10
HISTORY_STEP = 2
FUTURE_STEP = 5
HISTORY_FRAMES = HISTORY_STEP * (HISTORY_POINTS - 1)  # 30
FUTURE_FRAMES = FUTURE_STEP * FUTURE_POINTS  # 50
# lane offset of slots 1..8 relative to the target's lane, and the sign of their gap ahead
SLOT_LANE_OFFSET = (0, 0, -1, 1, -1, -1, 1, 1)
SLOT_GAP_SIGN = (1, -1, 0, 0, 1, -1, 1, -1)


def schema() -> pa.Schema:
    """The docs/selection.md §5 STP schema, fixed-size lists and all."""
    return pa.schema(
        [
            ("segment", pa.string()),
            ("target_id", pa.int32()),
            ("frame", pa.int32()),
            ("lc_frame", pa.int32()),
            ("lc_direction", pa.string()),
            ("split", pa.string()),
            ("slot_ids", pa.list_(pa.int32(), SLOTS)),
            ("hist", pa.list_(pa.float32(), SLOTS * HISTORY_POINTS * 2)),
            ("hist_mask", pa.list_(pa.bool_(), SLOTS)),
            ("fut", pa.list_(pa.float32(), FUTURE_POINTS * 2)),
            ("origin", pa.list_(pa.float64(), 2)),
            ("slot_lane", pa.list_(pa.int8(), SLOTS)),
            ("slot_size", pa.list_(pa.float32(), SLOTS * 2)),
        ]
    )


def _lateral(frames: np.ndarray, lane: int, lc_frame: int, direction: int) -> np.ndarray:
    """Lane centre, then a minimum-jerk move of one lane over 40 frames centred at lc_frame."""
    tau = np.clip((frames - (lc_frame - 20)) / 40.0, 0.0, 1.0)
    shift = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    return (lane - 0.5 + direction * shift) * LANE_WIDTH_FT


def make_samples(
    num_targets: int = 6,
    samples_per_target: int = 20,
    seed: int = 0,
    val_fraction: float = 0.25,
    test_fraction: float = 0.0,
    empty_probability: float = 0.2,
    segments: tuple[str, ...] = ("us-101/0750am-0805am", "us-101/0805am-0820am"),
) -> pa.Table:
    """Fake samples in the docs/selection.md §5 layout, sorted by (segment, target_id, frame)."""
    rng = np.random.default_rng(seed)
    rows: dict[str, list] = {name: [] for name in schema().names}
    n_frames = HISTORY_FRAMES + FUTURE_FRAMES + samples_per_target * 3
    for target in range(num_targets):
        segment = segments[target % len(segments)]
        target_id = 10 + 7 * target
        lane = int(rng.integers(2, 6))
        direction = int(rng.choice([-1, 1]))
        first = int(rng.integers(100, 5000))
        frames = first + np.arange(n_frames)
        lc_frame = first + n_frames // 2
        speed = rng.uniform(25.0, 60.0)
        y0 = rng.uniform(100.0, 400.0)
        ty = y0 + speed * (frames - first) / 10 + rng.normal(0, 0.3, n_frames)
        tx = _lateral(frames, lane, lc_frame, direction) + rng.normal(0, 0.2, n_frames)
        # neighbours: (x, y) tracks over the same frames; some slots stay empty
        present = rng.random(SLOTS - 1) > empty_probability
        if target == 0:
            present[:] = False  # one target with no neighbour: its graph is the self-loop
        nbr_x, nbr_y, nbr_lane, nbr_size = [], [], [], []
        for s in range(SLOTS - 1):
            n_lane = lane + SLOT_LANE_OFFSET[s]
            gap = SLOT_GAP_SIGN[s] * rng.uniform(40.0, 120.0) + rng.normal(0, 15.0)
            n_speed = speed + rng.normal(0, 4.0)
            nbr_y.append(y0 + gap + n_speed * (frames - first) / 10)
            centre = (n_lane - 0.5) * LANE_WIDTH_FT + rng.normal(0, 0.5)
            nbr_x.append(centre + rng.normal(0, 0.2, n_frames))
            nbr_lane.append(n_lane)
            nbr_size.append((rng.uniform(13.8, 17.5), rng.uniform(5.9, 7.4)))
        size0 = (rng.uniform(13.8, 17.5), rng.uniform(5.9, 7.4))
        for k in range(samples_per_target):
            i = HISTORY_FRAMES + 3 * k  # index of t in the track
            t = int(frames[i])
            ox, oy = float(tx[i]), float(ty[i])
            hist = np.zeros((SLOTS, HISTORY_POINTS, 2), dtype=np.float64)
            hist_idx = np.arange(i - HISTORY_FRAMES, i + 1, HISTORY_STEP)
            hist[0, :, 0], hist[0, :, 1] = tx[hist_idx] - ox, ty[hist_idx] - oy
            mask = np.zeros(SLOTS, dtype=bool)
            mask[0] = True
            ids = np.zeros(SLOTS, dtype=np.int32)
            ids[0] = target_id
            lanes = np.zeros(SLOTS, dtype=np.int8)
            lanes[0] = int(np.floor(tx[i] / LANE_WIDTH_FT)) + 1
            sizes = np.zeros((SLOTS, 2), dtype=np.float32)
            sizes[0] = size0
            for s in range(SLOTS - 1):
                if present[s]:
                    mask[s + 1] = True
                    ids[s + 1] = 1000 + 10 * target_id + s
                    hist[s + 1, :, 0] = nbr_x[s][hist_idx] - ox
                    hist[s + 1, :, 1] = nbr_y[s][hist_idx] - oy
                    lanes[s + 1] = nbr_lane[s]
                    sizes[s + 1] = nbr_size[s]
            fut_idx = i + np.arange(FUTURE_STEP, FUTURE_FRAMES + 1, FUTURE_STEP)
            fut = np.stack([tx[fut_idx] - ox, ty[fut_idx] - oy], axis=1)
            u = rng.random()
            split = "val" if u < val_fraction else "train"
            if val_fraction <= u < val_fraction + test_fraction:
                split = "test"
            rows["segment"].append(segment)
            rows["target_id"].append(target_id)
            rows["frame"].append(t)
            rows["lc_frame"].append(int(lc_frame))
            rows["lc_direction"].append("left" if direction < 0 else "right")
            rows["split"].append(split)
            rows["slot_ids"].append(ids.tolist())
            rows["hist"].append(hist.astype(np.float32).ravel().tolist())
            rows["hist_mask"].append(mask.tolist())
            rows["fut"].append(fut.astype(np.float32).ravel().tolist())
            rows["origin"].append([ox, oy])
            rows["slot_lane"].append(lanes.tolist())
            rows["slot_size"].append(sizes.ravel().tolist())
    table = pa.table(rows, schema=schema())
    keys = [("segment", "ascending"), ("target_id", "ascending"), ("frame", "ascending")]
    return table.sort_by(keys)


def write_build(
    root: str | Path,
    num_targets: int = 6,
    samples_per_target: int = 20,
    seed: int = 0,
    rows_per_file: int = 64,
    **kwargs: object,
) -> Path:
    """Write a fake build folder (``manifest.json``, ``shards/part-*.parquet``) and return it."""
    root = Path(root)
    (root / "shards").mkdir(parents=True, exist_ok=True)
    table = make_samples(num_targets, samples_per_target, seed, **kwargs)  # type: ignore[arg-type]
    for part, start in enumerate(range(0, table.num_rows, rows_per_file)):
        part_path = root / "shards" / f"part-{part:05d}.parquet"
        pq.write_table(table.slice(start, rows_per_file), part_path)
    splits = table.column("split").to_pylist()
    manifest = {
        "counts": {"samples": table.num_rows, **{s: splits.count(s) for s in sorted(set(splits))}},
        "funnel": {},
        "inputs": [],
        "params": {
            "future_frames": FUTURE_FRAMES,
            "future_points": FUTURE_POINTS,
            "future_step_frames": FUTURE_STEP,
            "history_frames": HISTORY_FRAMES,
            "history_points": HISTORY_POINTS,
            "history_step_frames": HISTORY_STEP,
            "seed": seed,
        },
        "schema_version": 1,
        "task": "stp",
        "version": "fake",
    }
    (root / "manifest.json").write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    return root
