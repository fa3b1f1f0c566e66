"""The canonical NGSIM columns of docs/selection.md §1: their names, file order and types."""

from __future__ import annotations

# The 18 columns of every NGSIM trajectory file, in the original text file's order,
# under docs/selection.md §1's snake_case names.
COLUMNS: tuple[str, ...] = (
    "vehicle_id",
    "frame_id",
    "total_frames",
    "global_time",
    "local_x",
    "local_y",
    "global_x",
    "global_y",
    "v_length",
    "v_width",
    "v_class",
    "v_vel",
    "v_acc",
    "lane_id",
    "preceding",
    "following",
    "space_headway",
    "time_headway",
)

# The whole-number columns and their DuckDB types; every other column is DOUBLE.
INTEGER_COLUMNS: dict[str, str] = {
    "vehicle_id": "INTEGER",
    "frame_id": "INTEGER",
    "total_frames": "INTEGER",
    "global_time": "BIGINT",
    "v_class": "INTEGER",
    "lane_id": "INTEGER",
    "preceding": "INTEGER",
    "following": "INTEGER",
}

# The `tracks` table: the recording's keys, then the 18 columns.
TRACKS_TYPES: dict[str, str] = {
    "segment": "VARCHAR",
    "location": "VARCHAR",
    **{name: INTEGER_COLUMNS.get(name, "DOUBLE") for name in COLUMNS},
}
