"""Notes a finished build's numbers call for, worded for people (the CLI prints them)."""

from __future__ import annotations

from typing import Any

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
    anchors = sum(c["T5"] for c in manifest["funnel"].values()) if manifest["task"] == "stp" else 0
    unit = "target" if manifest["task"] == "stp" else "ego vehicle"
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
