"""The SQL pipeline on the hand-made boundary cases of tests/stp_cases.py."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.shards import shard_paths, write_shards
from ngsim_pipeline.tasks.stp.arrays import N_SLOTS
from tests.support.pipeline_harness import run_sql_pipeline
from tests.support.stp_cases import CASES, Case

PARAMS = BuildParams()
P = PARAMS.history_points


@pytest.fixture(scope="module", params=CASES, ids=[c.name for c in CASES])
def built(request):
    case: Case = request.param
    con = run_sql_pipeline(case.tracks, PARAMS)
    yield case, con
    con.close()


def _pairs(con, query: str) -> dict:
    return {(row[0], row[1]): row[2:] for row in con.execute(query).fetchall()}


def test_first_failed_criterion(built) -> None:
    case, con = built
    got = _pairs(
        con, "select segment, vehicle_id, first_failed_criterion from int_targets_selected"
    )
    expected = {case.pair(k): v for k, v in case.expected_first_failed.items()}
    assert {k: v[0] for k, v in got.items()} == expected


def test_lane_change_frame_and_direction(built) -> None:
    case, con = built
    got = _pairs(
        con,
        "select segment, vehicle_id, lc_frame, lc_direction from int_targets_selected"
        " where is_target",
    )
    for key, (frame, direction) in case.expected_lc.items():
        assert got[case.pair(key)] == (frame, direction)


def test_sample_frames(built) -> None:
    case, con = built
    if case.expected_sample_frames is None:
        pytest.skip("case does not pin sample frames")
    rows = con.execute(
        "select segment, target_id, list(frame order by frame) from int_stp_samples group by 1, 2"
    ).fetchall()
    got = {(s, t): tuple(frames) for s, t, frames in rows}
    expected = {case.pair(k): v for k, v in case.expected_sample_frames.items() if v}
    assert got == expected


def test_candidate_windows(built) -> None:
    case, con = built
    got = _pairs(
        con,
        "select segment, target_id, min(frame), max(frame) + 1, count(*) from int_candidates"
        " group by 1, 2",
    )
    for key, (first, stop) in case.expected_candidates.items():
        assert got[case.pair(key)] == (first, stop, stop - first)


def test_slots(built) -> None:
    case, con = built
    rows = con.execute(
        "select segment, vehicle_id, frame, list(slot_vehicle_id order by slot) from int_slots"
        " group by 1, 2, 3"
    ).fetchall()
    got = {(s, t, f): tuple(ids) for s, t, f, ids in rows}
    for (key, frame), ids in case.expected_slots.items():
        segment, target = case.pair(key)
        assert got[(segment, target, frame)] == ids, (target, frame)


def test_missing_neighbour_counts(built) -> None:
    case, con = built
    got = _pairs(
        con,
        "select segment, target_id, count(*) filter (where n_neighbours_missing_at_t > 0)"
        " from int_stp_candidates_judged group by 1, 2",
    )
    for key, n in case.expected_missing_neighbour_candidates.items():
        assert got[case.pair(key)] == (n,)


# The reference's vocabulary for rejections, in the SQL's words.
REASONS = {
    None: None,
    "target_history": "target_history",
    "target_future": "target_future",
    "target_no_row": "target_missing_at_t",
    "neighbour_no_row": "neighbour_missing_at_t",
    "neighbour_history": "neighbour_history",
}


def test_reject_reasons(built) -> None:
    case, con = built
    rows = con.execute(
        "select segment, target_id, frame, reject_reason from int_stp_candidates_judged"
    ).fetchall()
    got = {(s, t, f): r for s, t, f, r in rows}
    for (key, frame), reason in case.expected_reasons.items():
        segment, target = case.pair(key)
        assert got[(segment, target, frame)] == REASONS[reason], (target, frame)


def _value(row: dict, index: tuple) -> object:
    name, *where = index
    if name == "hist":
        hist = np.asarray(row["hist"], dtype=np.float32).reshape(N_SLOTS, P, 2)
        return tuple(hist[where[0], where[1]].tolist())
    if name == "fut":
        fut = np.asarray(row["fut"], dtype=np.float32).reshape(-1, 2)
        return tuple(fut[where[0]].tolist())
    if name == "slot_size":
        return tuple(np.asarray(row["slot_size"]).reshape(N_SLOTS, 2)[where[0]].tolist())
    return tuple(row[name])


def test_array_values(built, tmp_path) -> None:
    # the arrays as the shards hold them: stp_shard_samples selects the slots and their rows,
    # the shard writer gathers the arrays
    case, con = built
    if not case.expected_values:
        pytest.skip("case does not pin array values")
    write_shards(con, tmp_path, PARAMS)
    samples = pq.read_table(shard_paths(tmp_path)).to_pylist()
    for (key, frame), values in case.expected_values.items():
        segment, target = case.pair(key)
        (row,) = [
            r
            for r in samples
            if (r["segment"], r["target_id"], r["frame"]) == (segment, target, frame)
        ]
        for index, expected in values.items():
            assert _value(row, index) == pytest.approx(tuple(expected), abs=1e-5), index
