"""What `ngsim build` says of an STP build: the target funnel and its samples."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ngsim_pipeline.notes import finding_lines, wrote_line
from ngsim_pipeline.report import Block, Column, Table, line, samples_line

_FUNNEL = ("vehicles", "T1", "T2", "T3", "T4", "T5")


def funnel_caption(p: dict[str, Any]) -> str:
    """The five criteria with the thresholds this build used (from its manifest)."""
    return (
        f"T1 lane <= {p['max_lane_id']}, T2 {p['required_lane_changes']} lane change,"
        f" T3 track >= {p['min_track_length_ft']:,.12g} ft, T4 lane change in"
        f" [{p['lc_local_y_min_ft']:,.12g}, {p['lc_local_y_max_ft']:,.12g}] ft,"
        f" T5 lateral move > {p['min_lateral_move_ft']:,.12g} ft"
    )


def read_from(manifest: dict[str, Any]) -> dict[str, str]:
    """segment -> which twin it was read from: `.txt` / `.csv`, or `combined CSV`."""
    names = {"txt": ".txt", "csv": ".csv", "combined": "combined CSV"}
    return {
        s["segment"]: names.get(s["source_shape"], s["source_shape"]) for s in manifest["segments"]
    }


def target_funnel(manifest: dict[str, Any]) -> Table:
    """The vehicles still selected after each criterion, per segment."""
    source = read_from(manifest)
    return Table(
        title="Target funnel: vehicles still selected after each criterion",
        caption=funnel_caption(manifest["params"]),
        columns=(
            Column("segment", no_wrap=True),
            Column("read from"),
            *(Column(name, justify="right") for name in _FUNNEL),
        ),
        rows=tuple(
            (seg, source.get(seg, ""), *(f"{counts[k]:,}" for k in _FUNNEL))
            for seg, counts in manifest["funnel"].items()
        ),
    )


def stp_report(manifest: dict[str, Any], out_dir: Path, notes: list[Block]) -> list[Block]:
    """Ingest's findings, the funnel, the targets per segment, samples, notes, files."""
    source = read_from(manifest)
    targets = [
        line(
            f"{seg}: {counts['T5']:,} of {counts['vehicles']:,} vehicles are targets"
            f" (read from the {source.get(seg, '?')} file)"
        )
        for seg, counts in manifest["funnel"].items()
    ]
    return [
        *finding_lines(manifest),
        target_funnel(manifest),
        *targets,
        samples_line(manifest["counts"]),
        *notes,
        wrote_line(manifest, out_dir),
    ]
