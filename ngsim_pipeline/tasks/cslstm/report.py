"""What `ngsim build` says of a CS-LSTM build: kept rows per recording and split."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ngsim_pipeline.report import Block, Column, Table, line, samples_line

_COLUMNS = ("ds", "segment", "split", "vehicles", "rows", "samples", "lat L/R", "brake")


def recordings_table(manifest: dict[str, Any]) -> Table:
    """Per recording and split: rows, samples, labels, grid occupancy."""
    by_ds = {s["segment"]: s["ds_id"] for s in manifest["segments"]}
    rows = []
    for segment, splits in manifest["counts"]["by_recording"].items():
        for split in ("train", "val", "test"):
            c = splits.get(split)
            if c is None:
                continue
            per_sample = c["occupied_cells"] / c["n_samples"] if c["n_samples"] else 0.0
            rows.append(
                (
                    str(by_ds[segment]),
                    segment,
                    split,
                    f"{c['n_vehicles']:,}",
                    f"{c['n_rows']:,}",
                    f"{c['n_samples']:,}",
                    f"{c['lat_left']:,}/{c['lat_right']:,}",
                    f"{c['lon_braking']:,}",
                    f"{per_sample:.2f}",
                )
            )
    columns = [
        Column(name, justify="left" if name in ("segment", "split") else "right")
        for name in _COLUMNS
    ]
    return Table(
        title="CS-LSTM protocol: kept rows (samples) per recording and split",
        columns=(*columns, Column("cells / sample", justify="right")),
        rows=tuple(rows),
    )


def cslstm_report(manifest: dict[str, Any], out_dir: Path, notes: list[Block]) -> list[Block]:
    """The recordings table, the segments skipped, samples, notes, files."""
    skipped = [
        line(f"skipped {s['segment']}: {s['skip_reason']}")
        for s in manifest["segments"]
        if not s["is_built"]
    ]
    return [
        recordings_table(manifest),
        *skipped,
        samples_line(manifest["counts"]),
        *notes,
        line(
            f"wrote {len(manifest['shards'])} shard(s), {len(manifest['tracks'])} tracks file(s)"
            f" and manifest.json to {out_dir}"
        ),
    ]
