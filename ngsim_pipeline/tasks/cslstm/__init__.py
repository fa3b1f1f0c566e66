"""CS-LSTM: the released script's protocol (recordings, labels, grid, split by vehicle id)."""

from __future__ import annotations

from pathlib import Path

from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.tasks import DocumentedFile, Exporter, Task
from ngsim_pipeline.tasks.cslstm.explain import explain_cslstm_vehicle
from ngsim_pipeline.tasks.cslstm.manifest import cslstm_derived_params, cslstm_sections
from ngsim_pipeline.tasks.cslstm.report import cslstm_report
from ngsim_pipeline.tasks.cslstm.shards import (
    COLUMN_DOCS,
    SORT_KEYS,
    TRACKS_COLUMN_DOCS,
    cslstm_schema,
    cslstm_tracks_schema,
    write_cslstm_shards,
    write_more_files,
)

# The CS-LSTM protocol: both sites; the loader's t_h 30, t_f 50, d_s 2 (16 + 25 points).
CSLSTM_PRESET = BuildParams(
    task="cslstm",
    combined_locations=("us-101", "i-80"),
    history_frames=30,
    future_frames=50,
    history_step_frames=2,
    future_step_frames=2,
)
# A CS-LSTM build windows over every row and sorts every kept row (about 8 M for the six
# recordings): without insertion order (every cslstm relation that is read in order says
# `order by`) it is faster and smaller. Set after ingest, whose rowids keep the input order.
CSLSTM_DUCKDB_SETTINGS = {"preserve_insertion_order": False}
# A CS-LSTM build of the six recordings holds 8 M rows in five relations; at 3 GB its grid
# windows spill (about 8 s more), at 4.5 GB they do not, for a peak of about 4.6 GB.
CSLSTM_DUCKDB_MEMORY_LIMIT_MB = 4500


def _export_mat(build_dir: Path, out_dir: Path, **options: object) -> list[Path]:
    """The three `.mat` files (scipy, the `mat` extra, is imported only here)."""
    from ngsim_pipeline.tasks.cslstm.export import export_cslstm_mat

    return export_cslstm_mat(build_dir, out_dir, **options)  # type: ignore[arg-type]


TASK = Task(
    name="cslstm",
    presets={"cslstm": CSLSTM_PRESET},
    runs_unmarked_sql=False,
    sort_keys=SORT_KEYS,
    documented_files={
        "cslstm": DocumentedFile(cslstm_schema, COLUMN_DOCS),
        "cslstm-tracks": DocumentedFile(lambda params: cslstm_tracks_schema(), TRACKS_COLUMN_DOCS),
    },
    shard_schema=cslstm_schema,
    write_shards=write_cslstm_shards,
    manifest_sections=cslstm_sections,
    write_more_files=write_more_files,
    derived_params=cslstm_derived_params,
    duckdb_settings=CSLSTM_DUCKDB_SETTINGS,
    memory_limit_mb=CSLSTM_DUCKDB_MEMORY_LIMIT_MB,
    explain=explain_cslstm_vehicle,
    exporters={
        "cslstm-mat": Exporter(
            help="cslstm-mat: TrainSet/ValSet/TestSet.mat of CS-LSTM's script.",
            write=_export_mat,
            needs="the .mat export needs scipy: pip install 'ngsim-pipeline[mat]'",
        )
    },
    report=cslstm_report,
    split_unit="vehicle",
)
