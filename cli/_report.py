"""What ingest read, skipped and dropped, printed alike by `ngsim ingest` and `ngsim build`."""

from __future__ import annotations

from collections.abc import Sequence

import polars as pl

from cli._console import console, err_console


def ingest_summary(report: pl.DataFrame) -> list[str]:
    """One line per segment: size, frame range, lanes and the faults dropped."""
    width = max((len(seg) for seg in report["segment"]), default=0)
    lines = []
    for row in report.iter_rows(named=True):
        lines.append(
            f"{row['segment']:<{width}}  {row['source_shape']:<8} {row['rows']:>11,} rows"
            f" {row['vehicles']:>7,} vehicles  frames {row['first_frame']}-{row['last_frame']}"
            f"  lanes {','.join(str(lane) for lane in row['lanes'])}"
            f"  duplicates {row['duplicate_rows_dropped']:,}"
            f"  conflicts {row['conflicting_rows']:,} ({row['conflicting_keys']:,} keys)"
        )
    return lines


def print_ingest(skipped: Sequence[str], report: pl.DataFrame) -> None:
    """Skipped files (with the reason) on stderr, then the per-segment report on stdout."""
    for name in skipped:
        err_console.print(f"skipped {name}", highlight=False, soft_wrap=True)
    console.print("ingest report (table ingest_report):", highlight=False)
    for line in ingest_summary(report):
        console.print("  " + line, highlight=False, soft_wrap=True)
