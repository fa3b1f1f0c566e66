"""The plausibility report of a build's positions and the record of its smoothing.

The checks themselves are SQL (`sql/60_quality/`, relation `int_quality_checks`); this
module reads them into the manifest's `quality` (and `quality_smoothed`) sections, into
rows for `ngsim quality`, and says in the shards' metadata and the manifest whether the
positions were smoothed.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from typing import Any

import duckdb

from ngsim_pipeline.params import BuildParams

CHECKS_RELATION = "int_quality_checks"
HISTOGRAM_RELATION = "int_quality_accelerations"
# Each check and the count it is a share of (a column of int_quality_checks).
CHECKS: dict[str, str] = {
    "hard_acceleration": "interior_rows",
    "backward_motion": "interior_rows",
    "speed_disagreement": "interior_rows",
    "overlap": "rows",
    "lane_flicker": "lane_changes",
}
SECTIONS = {"raw": "quality", "smoothed": "quality_smoothed"}
# Fields added with the report and the smoothing: at their defaults they leave the
# parameters' fingerprint (and so every default shard) as it was before them.
_NEWER_FIELDS = (
    "smoothing",
    "smoothing_window_s",
    "quality_max_accel_mps2",
    "quality_max_speed_gap_fps",
    "quality_flicker_frames",
)
_DEFAULTS = BuildParams()


def is_smoothed(params: BuildParams) -> bool:
    """Whether the build's task relations read smoothed positions."""
    return params.smoothing != "none"


def fingerprint_fields(params: BuildParams) -> dict[str, Any]:
    """The parameters a manifest lists and its fingerprint covers: all, less the newer
    fields left at their defaults (so a default build's manifest `params` and every shard's
    `ngsim.params_sha256` stay as they were; `quality_params` and `smoothing` say them)."""
    fields = params.as_dict()
    for name in _NEWER_FIELDS:
        if name.startswith("smoothing") and is_smoothed(params):
            continue  # a smoothed build lists its method and its T
        if getattr(params, name) == getattr(_DEFAULTS, name):
            del fields[name]
    return fields


def fingerprint_text(params: BuildParams) -> str:
    """Canonical JSON of :func:`fingerprint_fields` (what the fingerprint hashes)."""
    return json.dumps(fingerprint_fields(params), sort_keys=True, separators=(",", ":"))


def smoothing_record(params: BuildParams) -> dict[str, Any]:
    """The manifest's `smoothing`: the method and, when on, its window T in seconds."""
    if not is_smoothed(params):
        return {"method": "none"}
    return {"method": params.smoothing, "window_s": params.smoothing_window_s}


def shard_metadata(params: BuildParams) -> dict[str, str]:
    """Shard metadata saying the positions are smoothed (none for a default build)."""
    if not is_smoothed(params):
        return {}
    return {
        "ngsim.smoothing": params.smoothing,
        "ngsim.smoothing_window_s": repr(params.smoothing_window_s),
    }


def describe_positions(params: BuildParams) -> str:
    """One line for `ngsim explain`: which positions the build's relations read."""
    if not is_smoothed(params):
        return "positions: as ingested (no smoothing)"
    return (
        f"positions: smoothed ({params.smoothing}, T = {params.smoothing_window_s:g} s);"
        " lanes as ingested"
    )


def check_rows(con: duckdb.DuckDBPyConnection) -> list[dict[str, Any]]:
    """The rows of `int_quality_checks`, by segment then positions, as dicts."""
    cursor = con.execute(f"select * from {CHECKS_RELATION} order by segment, positions")
    names = [column[0] for column in cursor.description]
    return [dict(zip(names, row, strict=True)) for row in cursor.fetchall()]


def sections_from_rows(rows: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """`quality` (and `quality_smoothed`): recording -> check -> {"count", "of"}."""
    sections: dict[str, dict[str, Any]] = {}
    for row in rows:
        section = sections.setdefault(SECTIONS[row["positions"]], {})
        section[row["segment"]] = {
            check: {"count": int(row[check]), "of": int(row[of])} for check, of in CHECKS.items()
        }
    return sections


def manifest_sections(con: duckdb.DuckDBPyConnection, params: BuildParams) -> dict[str, Any]:
    """What a build adds to its manifest: `smoothing`, `quality` (with `quality_params`, its
    thresholds) and `quality_smoothed`."""
    sections = {"quality": {}} | sections_from_rows(check_rows(con))
    thresholds = {name: getattr(params, name) for name in _NEWER_FIELDS if "quality" in name}
    return {"smoothing": smoothing_record(params), "quality_params": thresholds} | sections


@dataclass(frozen=True)
class QualityRow:
    """One line of the `ngsim quality` table: a recording's checks on one kind of positions."""

    segment: str
    positions: str
    counts: dict[str, tuple[int, int]]  # check -> (count, of)

    def share(self, check: str) -> float | None:
        """The check's count as a share of what it is taken over (None when that is 0)."""
        count, of = self.counts[check]
        return count / of if of else None

    def as_dict(self) -> dict[str, Any]:
        """JSON-able: segment, positions and each check's count, of and share."""
        return dataclasses.asdict(self) | {
            "counts": {
                check: {"count": n, "of": of, "share": self.share(check)}
                for check, (n, of) in self.counts.items()
            }
        }


def rows_from_manifest(manifest: dict[str, Any]) -> list[QualityRow]:
    """The table's rows from a manifest's quality sections (raw first, then smoothed)."""
    rows = []
    for positions, section in SECTIONS.items():
        for segment, checks in sorted(manifest.get(section, {}).items()):
            counts = {name: (int(c["count"]), int(c["of"])) for name, c in checks.items()}
            rows.append(QualityRow(segment, positions, counts))
    return rows
