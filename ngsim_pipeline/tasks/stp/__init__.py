"""STP: one target and its eight neighbour slots per sample (docs/selection.md §2-§5)."""

from __future__ import annotations

from ngsim_pipeline.params import PAPER_PRESET
from ngsim_pipeline.tasks import DocumentedFile, Task
from ngsim_pipeline.tasks.stp.explain import explain_vehicle
from ngsim_pipeline.tasks.stp.manifest import stp_sections, target_count
from ngsim_pipeline.tasks.stp.report import stp_report
from ngsim_pipeline.tasks.stp.shards import COLUMN_DOCS, SORT_KEYS, stp_schema, write_stp_shards

TASK = Task(
    name="stp",
    presets={"paper": PAPER_PRESET},
    runs_unmarked_sql=True,
    sort_keys=SORT_KEYS,
    documented_files={"stp": DocumentedFile(stp_schema, COLUMN_DOCS)},
    shard_schema=stp_schema,
    write_shards=write_stp_shards,
    manifest_sections=stp_sections,
    explain=explain_vehicle,
    report=stp_report,
    split_unit="target",
    split_anchors=target_count,
)
