"""Small hand-made NGSIM files in every shape, for the ingest tests.

Rows are plain dicts of the canonical columns; every float has at most 3 decimals, so the
value written and the value read back are the same double.
"""

from __future__ import annotations

import gzip
import random
from collections.abc import Sequence
from pathlib import Path

COLUMNS = (
    "vehicle_id", "frame_id", "total_frames", "global_time", "local_x", "local_y",
    "global_x", "global_y", "v_length", "v_width", "v_class", "v_vel", "v_acc",
    "lane_id", "preceding", "following", "space_headway", "time_headway",
)  # fmt: skip
OLD_HEADER = (
    "Vehicle_ID,Frame_ID,Total_Frames,Global_Time,Local_X,Local_Y,Global_X,Global_Y,"
    "v_Length,v_Width,v_Class,v_Vel,v_Acc,Lane_ID,Preceeding,Following,Space_Hdwy,Time_Hdwy"
)
NEW_HEADER = (
    "VEHICLE_ID,frame_id,Total_Frames,Global_Time,Local_X,Local_Y,Global_X,Global_Y,"
    "v_length,v_Width,v_Class,v_Vel,v_Acc,Lane_ID,Preceding,Following,Space_Headway,Time_Headway"
)
COMBINED_HEADER = (
    "Vehicle_ID,Frame_ID,Total_Frames,Global_Time,Local_X,Local_Y,Global_X,Global_Y,v_length,"
    "v_Width,v_Class,v_Vel,v_Acc,Lane_ID,O_Zone,D_Zone,Int_ID,Section_ID,Direction,Movement,"
    "Preceding,Following,Space_Headway,Time_Headway,Location"
)
US101_T0 = 1118846978500  # 07:49:38.5 PDT on 15 June 2005: us-101/0750am-0805am
I80_T0 = 1113433134900  # 15:58:54.9 PDT on 13 April 2005: i-80/0400pm-0415pm


def make_rows(
    n_vehicles: int = 3,
    n_frames: int = 4,
    *,
    t0: int = US101_T0,
    first_vehicle: int = 1,
    first_frame: int = 10,
    total_frames: int | None = None,
) -> list[dict]:
    """A few vehicles, each on consecutive frames; values vary per row."""
    rows = []
    for v in range(n_vehicles):
        vid = first_vehicle + v
        for k in range(n_frames):
            frame = first_frame + v * 2 + k
            rows.append(
                {
                    "vehicle_id": vid,
                    "frame_id": frame,
                    "total_frames": total_frames if total_frames is not None else n_frames,
                    "global_time": t0 + 100 * frame,
                    "local_x": round(6.0 + 12 * (v % 5) + 0.125 * k, 3),
                    "local_y": round(100.5 + 4.25 * k + 30 * v, 3),
                    "global_x": round(6451000.125 + 3.5 * k + v, 3),
                    "global_y": round(1872000.25 - 2.5 * k - v, 3),
                    "v_length": 15.4 + v,
                    "v_width": 5.9,
                    "v_class": 2 if v % 3 else 3,
                    "v_vel": round(40.25 + k * 0.5, 2),
                    "v_acc": -1.25 if k % 2 else 0.0,
                    "lane_id": 1 + v % 5,
                    "preceding": vid - 1 if v else 0,
                    "following": vid + 1 if v < n_vehicles - 1 else 0,
                    "space_headway": 52.75 if v else 0.0,
                    "time_headway": 9999.99 if k == 0 else 1.25,
                }
            )
    return rows


def _write(path: Path, text: str, *, gz: bool = False, newline: str = "\n") -> Path:
    data = text.replace("\n", newline).encode("utf-8")
    if gz:
        with path.open("wb") as raw, gzip.GzipFile(fileobj=raw, mode="wb", mtime=0) as fh:
            fh.write(data)
    else:
        path.write_bytes(data)
    return path


def txt_line(row: dict) -> str:
    """One line as NGSIM's text files write it: space-padded, with a trailing space."""
    r = row
    return (
        f"{r['vehicle_id']:5d} {r['frame_id']:5d} {r['total_frames']:5d} {r['global_time']:14d}"
        f" {r['local_x']:9.3f} {r['local_y']:9.3f} {r['global_x']:12.3f} {r['global_y']:12.3f}"
        f" {r['v_length']:5.1f} {r['v_width']:4.1f} {r['v_class']:3d} {r['v_vel']:6.2f}"
        f" {r['v_acc']:6.2f} {r['lane_id']:4d} {r['preceding']:5d} {r['following']:5d}"
        f" {r['space_headway']:7.2f} {r['time_headway']:8.2f} "
    )


def write_txt(path: Path, rows: Sequence[dict], *, gz: bool = False, newline: str = "\n") -> Path:
    """The headerless 18-column text shape."""
    return _write(path, "".join(txt_line(r) + "\n" for r in rows), gz=gz, newline=newline)


def _plain(value: object) -> str:
    return f"{value:.3f}".rstrip("0").rstrip(".") if isinstance(value, float) else str(value)


def csv_line(row: dict) -> str:
    """One per-segment CSV line."""
    return ",".join(_plain(row[c]) for c in COLUMNS)


def write_csv(
    path: Path, rows: Sequence[dict], *, header: str = OLD_HEADER, gz: bool = False
) -> Path:
    """The per-segment CSV with a header (old spelling by default)."""
    return _write(path, header + "\n" + "".join(csv_line(r) + "\n" for r in rows), gz=gz)


def _thousands(value: object) -> str:
    """As the open-data portal exports some numbers: quoted, with thousands separators."""
    text = f"{value:,.3f}".rstrip("0").rstrip(".") if isinstance(value, float) else f"{value:,}"
    return f'"{text}"' if "," in text else text


def combined_line(row: dict) -> str:
    """One line of the combined 25-column CSV (``row`` has a ``location``)."""
    r = row
    head = [_plain(r[c]) for c in COLUMNS[:2]] + [_thousands(r["total_frames"])]
    head += [_plain(r[c]) for c in COLUMNS[3:14]]
    tail = [_thousands(r[c]) for c in ("preceding", "following", "space_headway", "time_headway")]
    return ",".join([*head, "", "", "", "", "", "", *tail, r["location"]])


def write_combined(
    path: Path, rows: Sequence[dict], *, gz: bool = False, shuffle_seed: int | None = 7
) -> Path:
    """The combined CSV: byte-order mark, CRLF, quoted thousands, rows in shuffled order."""
    rows = list(rows)
    if shuffle_seed is not None:
        random.Random(shuffle_seed).shuffle(rows)
    text = "\ufeff" + COMBINED_HEADER + "\n" + "".join(combined_line(r) + "\n" for r in rows)
    return _write(path, text, gz=gz, newline="\r\n")


def with_location(rows: Sequence[dict], location: str) -> list[dict]:
    """Copies of ``rows`` carrying a ``location``."""
    return [{**r, "location": location} for r in rows]
