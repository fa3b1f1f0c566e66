"""Hand-made cases written as NGSIM per-segment CSV files, with the historical header."""

from __future__ import annotations

from pathlib import Path

import polars as pl

from tests.support.stp_cases import CASES, DEFAULT_SEGMENT

CSV_HEADER = {
    "vehicle_id": "Vehicle_ID",
    "frame_id": "Frame_ID",
    "total_frames": "Total_Frames",
    "global_time": "Global_Time",
    "local_x": "Local_X",
    "local_y": "Local_Y",
    "global_x": "Global_X",
    "global_y": "Global_Y",
    "v_length": "v_Length",
    "v_width": "v_Width",
    "v_class": "v_Class",
    "v_vel": "v_Vel",
    "v_acc": "v_Acc",
    "lane_id": "Lane_ID",
    "preceding": "Preceeding",
    "following": "Following",
    "space_headway": "Space_Hdwy",
    "time_headway": "Time_Hdwy",
}


def write_segment_csv(tracks: pl.DataFrame, folder: Path, stem: str = "0750am-0805am") -> Path:
    """Per-segment CSV with NGSIM's historical header, rows by vehicle and frame."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"trajectories-{stem}.csv"
    rows = tracks.sort("vehicle_id", "frame_id").select(
        [pl.col(c).alias(h) for c, h in CSV_HEADER.items()]
    )
    rows.write_csv(path)
    return path


def case_tracks(name: str) -> pl.DataFrame:
    """The tracks of one hand-made case, in its default segment."""
    (case,) = [c for c in CASES if c.name == name]
    return case.tracks.filter(pl.col("segment") == DEFAULT_SEGMENT)
