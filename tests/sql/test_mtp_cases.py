"""The MTP SQL (sql/30_samples_mtp, sql/50_marts/02) on the hand-made cases of mtp_cases.py."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

from ngsim_pipeline.shards import write_shards
from ngsim_pipeline.tasks.mtp.arrays import N_TARGET_PLACES
from tests.support.mtp_cases import MTP_CASES, MtpCase
from tests.support.pipeline_harness import run_sql_pipeline
from tests.support.reference.mtp_reference import mtp_edges


@pytest.fixture(scope="module", params=MTP_CASES, ids=[c.name for c in MTP_CASES])
def built(request, tmp_path_factory):
    case: MtpCase = request.param
    con = run_sql_pipeline(case.tracks, case.params)
    out = tmp_path_factory.mktemp("mtp")
    files = write_shards(con, out, case.params)
    table = pq.read_table([out / f.name for f in files])
    con.close()
    rows = {}
    for row in table.to_pylist():
        rows[((row["segment"], row["ego_id"]), row["frame"])] = row
    return case, rows


def _key(case: MtpCase, key) -> tuple:
    ego, frame = key
    return (case.pair(ego), frame)


def test_sample_set(built) -> None:
    case, rows = built
    if case.expected_samples is None:
        pytest.skip("case does not pin its samples")
    assert sorted(rows) == sorted(_key(case, k) for k in case.expected_samples)


def test_nodes_roles_and_counts(built) -> None:
    case, rows = built
    for key, ids in case.expected_nodes.items():
        assert tuple(rows[_key(case, key)]["node_ids"]) == ids, key
    for key, roles in case.expected_roles.items():
        assert tuple(rows[_key(case, key)]["node_role"]) == roles, key
    for key, counts in case.expected_counts.items():
        row = rows[_key(case, key)]
        assert (row["n_targets"], row["n_surrounding"], row["surrounding_dropped"]) == counts


def test_node_slots_and_edges(built) -> None:
    case, rows = built
    for key, expected in case.expected_node_slots.items():
        got = np.asarray(rows[_key(case, key)]["node_slots"]).reshape(1 + N_TARGET_PLACES, 8)
        assert tuple(map(tuple, got.tolist())) == expected, key
    for key, edges in case.expected_edges.items():
        row = rows[_key(case, key)]
        slots = np.asarray(row["node_slots"]).reshape(1, 1 + N_TARGET_PLACES, 8)
        mask = np.asarray(row["hist_mask"]).reshape(1, -1)
        assert mtp_edges(slots, mask)[0] == edges


def test_array_values(built) -> None:
    case, rows = built
    points, future = case.params.history_points, case.params.future_points
    for key, values in case.expected_values.items():
        row = rows[_key(case, key)]
        hist = np.asarray(row["hist"], dtype=np.float32).reshape(case.n_nodes, points, 2)
        fut = np.asarray(row["fut"], dtype=np.float32).reshape(N_TARGET_PLACES, future, 2)
        for index, expected in values.items():
            name, *where = index
            if name == "hist":
                got = tuple(hist[where[0], where[1]].tolist())
            elif name == "fut":
                got = tuple(fut[where[0] - 1, where[1]].tolist())
            elif name == "node_slots":
                got = tuple(np.asarray(row["node_slots"]).reshape(-1, 8)[where[0]].tolist())
            elif name == "node_size":
                got = tuple(np.asarray(row["node_size"]).reshape(-1, 2)[where[0]].tolist())
            else:
                got = tuple(row[name])
            assert got == pytest.approx(tuple(expected), abs=1e-5), (key, index)
