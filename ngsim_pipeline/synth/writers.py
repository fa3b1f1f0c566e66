"""Write recordings in NGSIM's three file shapes, optionally with the portal export's quirks."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import polars as pl

from ngsim_pipeline.atomic import atomic_writer
from ngsim_pipeline.columns import COLUMNS
from ngsim_pipeline.errors import NgsimError, NoSpaceError, is_no_space, no_space_message
from ngsim_pipeline.synth.columns import Recording

# Decimals NGSIM prints: positions 3, vehicle size 1, speed/accel/headways 2; the rest integers.
DECIMALS: dict[str, int] = {
    "local_x": 3,
    "local_y": 3,
    "global_x": 3,
    "global_y": 3,
    "v_length": 1,
    "v_width": 1,
    "v_vel": 2,
    "v_acc": 2,
    "space_headway": 2,
    "time_headway": 2,
}
# Field widths of the original text files (each field is right-aligned, then one space).
TXT_WIDTHS: dict[str, int] = {
    "vehicle_id": 5,
    "frame_id": 6,
    "total_frames": 6,
    "global_time": 15,
    "local_x": 10,
    "local_y": 10,
    "global_x": 13,
    "global_y": 13,
    "v_length": 6,
    "v_width": 5,
    "v_class": 4,
    "v_vel": 7,
    "v_acc": 7,
    "lane_id": 4,
    "preceding": 6,
    "following": 6,
    "space_headway": 7,
    "time_headway": 10,
}
# Header of the per-segment CSV twins, with NGSIM's historical spellings.
CSV_HEADER: tuple[str, ...] = (
    "Vehicle_ID",
    "Frame_ID",
    "Total_Frames",
    "Global_Time",
    "Local_X",
    "Local_Y",
    "Global_X",
    "Global_Y",
    "v_Length",
    "v_Width",
    "v_Class",
    "v_Vel",
    "v_Acc",
    "Lane_ID",
    "Preceeding",
    "Following",
    "Space_Hdwy",
    "Time_Hdwy",
)
COMBINED_HEADER: tuple[str, ...] = (
    "Vehicle_ID",
    "Frame_ID",
    "Total_Frames",
    "Global_Time",
    "Local_X",
    "Local_Y",
    "Global_X",
    "Global_Y",
    "v_length",
    "v_Width",
    "v_Class",
    "v_Vel",
    "v_Acc",
    "Lane_ID",
    "O_Zone",
    "D_Zone",
    "Int_ID",
    "Section_ID",
    "Direction",
    "Movement",
    "Preceding",
    "Following",
    "Space_Headway",
    "Time_Headway",
    "Location",
)
ARTERIAL_COLUMNS = ("O_Zone", "D_Zone", "Int_ID", "Section_ID", "Direction", "Movement")
# Columns the portal prints with thousands separators (quoted), e.g. "1,156" and "9,999.99".
THOUSANDS_COLUMNS = ("total_frames", "preceding", "following", "space_headway", "time_headway")
WRITE_FORMATS = ("txt", "csv", "combined")


def _fixed(col: str) -> pl.Expr:
    """A column as text with NGSIM's fixed number of decimals."""
    d = DECIMALS.get(col)
    if d is None:
        return pl.col(col).cast(pl.Utf8)
    return pl.col(col).cast(pl.Decimal(22, d)).cast(pl.Utf8)


def _trimmed(expr: pl.Expr) -> pl.Expr:
    """Drop trailing zeros and a bare decimal point, as the portal's export does ("15", "6.5")."""
    return (
        pl.when(expr.str.contains(".", literal=True))
        .then(expr.str.strip_chars_end("0").str.strip_chars_end("."))
        .otherwise(expr)
    )


def _with_thousands(expr: pl.Expr) -> pl.Expr:
    """Quote values >= 1000 with a thousands separator ("1,156"); values stay below 10^6."""
    head = expr.str.split_exact(".", 1)
    ip = head.struct.field("field_0")
    frac = head.struct.field("field_1")
    n = ip.str.len_chars()
    grouped = pl.concat_str([ip.str.slice(0, n - 3), pl.lit(","), ip.str.slice(-3)])
    whole = (
        pl.when(frac.is_null()).then(grouped).otherwise(pl.concat_str([grouped, pl.lit("."), frac]))
    )
    return pl.when(n > 3).then(pl.concat_str([pl.lit('"'), whole, pl.lit('"')])).otherwise(expr)


def _frame(recordings: Sequence[Recording], combined: bool) -> pl.DataFrame:
    parts = []
    for rec in recordings:
        data = {c: rec.columns[c] for c in COLUMNS}
        df = pl.DataFrame(data)
        if combined:
            df = df.with_columns(pl.lit(rec.location).alias("location"))
        parts.append(df)
    return pl.concat(parts, how="vertical") if len(parts) > 1 else parts[0]


def _inject_rows(
    df: pl.DataFrame, *, shuffle: bool, duplicate_rows: int, seed: int
) -> pl.DataFrame:
    """Duplicate some rows (next to their originals) and shuffle, reproducibly from ``seed``."""
    n = df.height
    rng = np.random.default_rng(np.random.SeedSequence([seed, 7193]))
    idx = np.arange(n)
    if duplicate_rows:
        dup = np.sort(rng.choice(n, size=min(duplicate_rows, n), replace=duplicate_rows > n))
        idx = np.sort(np.concatenate([idx, dup]), kind="stable")
    if shuffle:
        idx = idx[rng.permutation(idx.size)]
    if duplicate_rows or shuffle:
        df = df[idx]
    return df


def write_recording(
    recordings: Recording | Sequence[Recording],
    path: Path,
    fmt: str = "txt",
    *,
    bom: bool = False,
    crlf: bool = False,
    thousands: bool = False,
    shuffle: bool = False,
    duplicate_rows: int = 0,
    seed: int = 0,
) -> Path:
    """Write one recording (or several, combined only) as ``fmt``; atomic; returns the path."""
    recs = [recordings] if isinstance(recordings, Recording) else list(recordings)
    if fmt not in WRITE_FORMATS:
        raise NgsimError(f"unknown format {fmt!r}: expected one of {', '.join(WRITE_FORMATS)}")
    if not recs:
        raise NgsimError("no recording to write")
    if len(recs) > 1 and fmt != "combined":
        raise NgsimError(f"{len(recs)} recordings fit in one file only with format 'combined'")
    if thousands and fmt == "txt":
        raise NgsimError("thousands separators exist only in the CSV shapes, not in 'txt'")
    if duplicate_rows < 0:
        raise NgsimError(f"duplicate_rows must be >= 0, got {duplicate_rows}")
    path = Path(path)
    combined = fmt == "combined"
    df = _inject_rows(
        _frame(recs, combined), shuffle=shuffle, duplicate_rows=duplicate_rows, seed=seed
    )

    fields: list[pl.Expr] = []
    for col in COLUMNS:
        e = _fixed(col)
        if combined:
            e = _trimmed(e)
        if fmt == "txt":
            e = e.str.pad_start(TXT_WIDTHS[col] - 1)
        if thousands and col in THOUSANDS_COLUMNS:
            e = _with_thousands(e)
        fields.append(e)
    if combined:
        arterial = [pl.lit("")] * len(ARTERIAL_COLUMNS)
        fields = fields[:14] + arterial + fields[14:] + [pl.col("location")]
    sep = " " if fmt == "txt" else ","
    line = pl.concat_str(fields, separator=sep)
    if fmt == "txt":
        # The original files start every line with spaces and end it with one.
        line = pl.concat_str([pl.lit(" "), line, pl.lit(" ")])
    lines = df.select(line.alias("line"))
    eol = "\r\n" if crlf else "\n"

    try:
        with atomic_writer(path) as fh:
            if bom:
                fh.write("\ufeff".encode())
            if fmt != "txt":
                header = CSV_HEADER if fmt == "csv" else COMBINED_HEADER
                fh.write((",".join(header) + eol).encode())
            lines.write_csv(fh, include_header=False, quote_style="never", line_terminator=eol)
    except OSError as exc:
        if is_no_space(exc):
            raise NoSpaceError(no_space_message(path)) from None
        raise NgsimError(f"{path}: cannot write ({exc.strerror or exc})") from None
    return path
