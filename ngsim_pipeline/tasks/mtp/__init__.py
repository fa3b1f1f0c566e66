"""MTP: an ego, its targets and surrounding vehicles per sample (docs/selection.md §4, mtp.md)."""

from __future__ import annotations

from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.tasks import DocumentedFile, Task
from ngsim_pipeline.tasks.mtp.manifest import mtp_sections
from ngsim_pipeline.tasks.mtp.report import mtp_report
from ngsim_pipeline.tasks.mtp.shards import COLUMN_DOCS, SORT_KEYS, mtp_schema, write_mtp_shards

# The paper's MTP split is 80/20 (533,564 train, 133,392 validation samples).
PAPER_MTP_PRESET = BuildParams(task="mtp", val_size=0.2)

TASK = Task(
    name="mtp",
    presets={"paper-mtp": PAPER_MTP_PRESET},
    runs_unmarked_sql=True,
    sort_keys=SORT_KEYS,
    documented_files={"mtp": DocumentedFile(mtp_schema, COLUMN_DOCS)},
    shard_schema=mtp_schema,
    write_shards=write_mtp_shards,
    manifest_sections=mtp_sections,
    report=mtp_report,
    split_unit="ego vehicle",
)
