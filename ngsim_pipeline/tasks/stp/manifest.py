"""The STP manifest's sections: segments, the target funnel, counts and the split."""

from __future__ import annotations

from typing import Any

import duckdb

from ngsim_pipeline.manifest_sections import (
    funnel_from,
    one_row_counts,
    selection_segments,
    split_from,
)
from ngsim_pipeline.params import BuildParams

COUNTS_RELATION = "stp_counts"


def stp_sections(con: duckdb.DuckDBPyConnection, params: BuildParams) -> dict[str, Any]:
    """Segments, funnel, counts (`stp_counts` plus ingest faults) and split of an STP build."""
    return {
        "segments": selection_segments(con),
        "funnel": funnel_from(con),
        "counts": one_row_counts(con, COUNTS_RELATION),
        "split": split_from(con, params),
    }


def target_count(manifest: dict[str, Any]) -> int:
    """The targets of a build (the vehicles that pass T5), over its segments."""
    return sum(c["T5"] for c in manifest["funnel"].values())
