"""Notes a finished build's numbers call for, worded for people (the CLI prints them)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ngsim_pipeline.report import Block, Line, labelled, line
from ngsim_pipeline.tasks import get_task

# A split that lands further than this from the asked share (relative) gets a note. It is
# a display threshold, not a selection rule, so it is not a build parameter.
SPLIT_NOTE_TOLERANCE = 0.10


def size_text(size: float) -> str:
    """A requested split size as the user wrote it: a whole count with separators or a fraction."""
    return f"{int(size):,}" if size >= 1 else f"{size:g}"


def split_landing_notes(manifest: dict[str, Any]) -> list[str]:
    """For a vehicle split: each split that lands far from the asked size, and why."""
    split, counts = manifest["split"], manifest["counts"]
    samples = counts["samples"]
    if split["method"] != "vehicle" or not samples:
        return []
    task = get_task(manifest["task"])
    anchors, unit = task.split_anchors(manifest), task.split_unit
    per_anchor = f" ({samples / anchors:,.0f} samples per {unit} on average)" if anchors else ""
    landed = []
    for name, asked in (("val", split["n_val"]), ("test", split["n_test"])):
        got = counts["samples_by_split"].get(name, 0)
        if asked and abs(got - asked) > SPLIT_NOTE_TOLERANCE * asked:
            landed.append(
                f"{name} {got:,} samples ({100 * got / samples:.0f} %) for {asked:,} asked"
                f" ({100 * asked / samples:.0f} %)"
            )
    if not landed:
        return []
    return [
        f"{'; '.join(landed)}: the vehicle split moves whole {unit}s, each with all its"
        f" samples{per_anchor}, and fills a split until it holds at least the asked samples"
    ]


def build_notes(manifest: dict[str, Any], *, val_size_given: bool) -> list[str]:
    """The notes after a build: validation fell back to the paper's share; a split landed far."""
    counts, split = manifest["counts"], manifest["split"]
    notes = []
    if counts["samples"] and split.get("val_fell_back_to_paper_share") and val_size_given:
        notes.append(
            f"--val-size {size_text(split['requested_val_size'])} is half the"
            f" samples or more; validation uses the paper's share: {split['n_val']:,}"
        )
    return notes + split_landing_notes(manifest)


def finding_lines(manifest: dict[str, Any]) -> list[Line]:
    """The traps ingest found in the built segments, each saying what it means."""
    from ngsim_pipeline.sources.integrity import integrity_warnings

    p = manifest["params"]
    built = [s for s in manifest["segments"] if s["is_built"]]
    return [
        labelled("warning:", "yellow", f" {text}", highlight=False)
        for text in integrity_warnings(
            built,
            row_limit=p["spreadsheet_row_limit"],
            max_gap_frames=p["reused_id_max_gap_frames"],
        )
    ]


def build_report(
    manifest: dict[str, Any], out_dir: Path, *, val_size_given: bool = False
) -> list[Block]:
    """What `ngsim build` says of a finished build, after the ingest report."""
    notes = [
        labelled("note:", "yellow", f" {note}")
        for note in build_notes(manifest, val_size_given=val_size_given)
    ]
    return get_task(manifest["task"]).report(manifest, out_dir, notes)


def wrote_line(manifest: dict[str, Any], out_dir: Path) -> Block:
    """`wrote N shard(s) and manifest.json to OUT`."""
    return line(f"wrote {len(manifest['shards'])} shard(s) and manifest.json to {out_dir}")
