"""Read NGSIM input in any of its three shapes into DuckDB tables ``tracks`` and ``ingest_report``.

Shapes, segment names and fault rules are those of docs/selection.md §1. One module per job:
``plan`` (shapes, twins, segments), ``files`` (what was read, hashed), ``tracks`` (the table,
recordings named, order checked), ``faults`` (duplicate and conflict rules), ``report``,
``load`` (the whole read into an open connection) and ``publish`` (a database file, atomically).
"""

from ngsim_pipeline.ingest.files import InputFile
from ngsim_pipeline.ingest.load import IngestResult, load_tracks
from ngsim_pipeline.ingest.publish import FILES, ingest
from ngsim_pipeline.ingest.report import REPORT, REPORT_SCHEMA
from ngsim_pipeline.ingest.tracks import TRACKS

__all__ = [
    "FILES",
    "REPORT",
    "REPORT_SCHEMA",
    "TRACKS",
    "IngestResult",
    "InputFile",
    "ingest",
    "load_tracks",
]
