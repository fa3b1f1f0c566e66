"""The MTP build agrees with the independent MTP reference on a synthetic recording."""

from __future__ import annotations

import numpy as np
import polars as pl
import pyarrow.parquet as pq
import pytest

from ngsim_pipeline.params import PRESETS
from ngsim_pipeline.shards import write_shards
from ngsim_pipeline.synth import SynthConfig, simulate
from tests.support.pipeline_harness import run_sql_pipeline
from tests.support.reference.mtp_reference import assign_mtp_split, build_mtp_samples

PARAMS = PRESETS["paper-mtp"].replace(mtp_frame_step=3, mtp_max_surrounding=12)


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    recording = simulate(SynthConfig(minutes=0.75, seed=4))
    tracks = pl.DataFrame(recording.columns).with_columns(
        segment=pl.lit("us-101/0750am-0805am"), location=pl.lit("us-101")
    )
    con = run_sql_pipeline(tracks, PARAMS)
    out = tmp_path_factory.mktemp("mtp")
    files = write_shards(con, out, PARAMS)
    con.close()
    table = pq.read_table([out / f.name for f in files]).sort_by(
        [("segment", "ascending"), ("ego_id", "ascending"), ("frame", "ascending")]
    )
    return table, build_mtp_samples(tracks, PARAMS)


def _array(table, name: str, shape) -> np.ndarray:
    flat = table[name].combine_chunks().values.to_numpy(zero_copy_only=False)
    return flat.reshape(table.num_rows, *shape)


def test_same_samples(both) -> None:
    table, ref = both
    assert table.num_rows > 1000
    assert table["ego_id"].to_numpy().tolist() == ref["ego_id"].tolist()
    assert table["frame"].to_numpy().tolist() == ref["frame"].tolist()


def test_same_nodes_slots_and_counts(both) -> None:
    table, ref = both
    n = ref["node_ids"].shape[1]
    np.testing.assert_array_equal(_array(table, "node_ids", (n,)), ref["node_ids"])
    np.testing.assert_array_equal(_array(table, "node_role", (n,)), ref["node_role"])
    np.testing.assert_array_equal(_array(table, "node_slots", (9, 8)), ref["node_slots"])
    np.testing.assert_array_equal(_array(table, "fut_mask", (8,)), ref["fut_mask"])
    for name in ("n_targets", "n_surrounding", "surrounding_dropped"):
        np.testing.assert_array_equal(table[name].to_numpy(), ref[name], err_msg=name)


def test_same_values(both) -> None:
    table, ref = both
    n, p, f = ref["node_ids"].shape[1], PARAMS.history_points, PARAMS.future_points
    np.testing.assert_allclose(_array(table, "hist", (n, p, 2)), ref["hist"], atol=1e-4)
    np.testing.assert_allclose(_array(table, "fut", (8, f, 2)), ref["fut"], atol=1e-4)
    np.testing.assert_allclose(_array(table, "origin", (2,)), ref["origin"])
    np.testing.assert_array_equal(_array(table, "node_lane", (n,)), ref["node_lane"])
    np.testing.assert_allclose(_array(table, "node_size", (n, 2)), ref["node_size"])


def test_same_split(both) -> None:
    table, ref = both
    np.testing.assert_array_equal(
        table["split"].to_numpy(zero_copy_only=False), assign_mtp_split(ref, PARAMS)
    )
