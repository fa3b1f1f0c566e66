"""What `ngsim build` says of an MTP build: ego frames to samples."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ngsim_pipeline.notes import finding_lines, wrote_line
from ngsim_pipeline.report import Block, Column, Table, samples_line


def mtp_funnel(manifest: dict[str, Any]) -> Table:
    """Ego frames, their slots that became targets (or why not), surrounding vehicles."""
    counts, params = manifest["counts"], manifest["params"]
    rows = [
        (f"ego frames (every {params['mtp_frame_step']} frame(s))", f"{counts['ego_frames']:,}"),
        ("ego slots that are targets", f"{counts['targets']:,}"),
        *(
            (f"  not a target: {reason}", f"{n:,}")
            for reason, n in counts["ego_slots_not_targets"].items()
        ),
        ("surrounding vehicles kept", f"{counts['surrounding']:,}"),
        (
            f"  beyond the cap of {params['mtp_max_surrounding']}",
            f"{counts['surrounding_dropped']:,}",
        ),
        (f"samples (>= {params['mtp_min_targets']} target(s))", f"{counts['samples']:,}"),
    ]
    return Table(
        title="MTP funnel: ego frames to samples",
        columns=(Column("step"), Column("count", justify="right")),
        rows=tuple(rows),
    )


def mtp_report(manifest: dict[str, Any], out_dir: Path, notes: list[Block]) -> list[Block]:
    """Ingest's findings, the MTP funnel, samples, notes, files."""
    return [
        *finding_lines(manifest),
        mtp_funnel(manifest),
        samples_line(manifest["counts"]),
        *notes,
        wrote_line(manifest, out_dir),
    ]
