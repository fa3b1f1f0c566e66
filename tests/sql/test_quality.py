"""The plausibility checks and the smoothing of sql/10_staging and sql/60_quality.

Counts are compared, as equal integers, with a numpy walk over the definitions
(tests/support/reference/quality_reference.py) on synthetic recordings with planted
faults; the smoothing with the formula, to 1e-9 ft.
"""

from __future__ import annotations

import numpy as np
import polars as pl
import pytest

from ngsim_pipeline.params import CSLSTM_PRESET, PAPER_PRESET
from ngsim_pipeline.quality import CHECKS, check_rows, sections_from_rows
from tests.support.pipeline_harness import run_sql_pipeline
from tests.support.quality_cases import (
    OTHER,
    SEGMENT,
    concat_rows,
    planted_recordings,
    tracks_frame,
    vehicle_rows,
)
from tests.support.reference import quality_reference as ref


def test_tied_rows_take_the_row_after_them() -> None:
    rows = planted_recordings()
    keep = rows["vehicle_id"] >= 109
    rows = {name: values[keep] for name, values in rows.items()}
    con = run_sql_pipeline(tracks_frame(rows))
    # 109 and 110 overlap 111 at each of 6 frames; 114 is clear of 112 (the smaller id)
    assert ref.checks(rows)[SEGMENT]["overlap"] == (12, 36)
    assert _sql_counts(con)[SEGMENT]["overlap"] == (12, 36)


def test_places_beyond_the_packed_range_are_checked_alike() -> None:
    # the overlaps sort frames below 2^21 and lanes below 2^10 on one packed integer and
    # any other place on its four columns: the counts must not depend on which
    rows = planted_recordings()
    other = rows["segment"] == OTHER
    rows["frame_id"] = np.where(other, rows["frame_id"] + 3_000_000, rows["frame_id"])
    far_lane = rows["vehicle_id"] >= 109  # the tied places of lane 7
    rows["lane_id"] = np.where(far_lane, rows["lane_id"] + 5000, rows["lane_id"])
    con = run_sql_pipeline(tracks_frame(rows))
    expected = ref.checks(rows)
    assert expected == ref.checks(planted_recordings())
    assert _sql_counts(con) == expected


def _sql_counts(con, positions: str = "raw") -> dict[str, dict[str, tuple[int, int]]]:
    section = sections_from_rows(check_rows(con))[
        "quality" if positions == "raw" else "quality_smoothed"
    ]
    return {
        seg: {name: (c["count"], c["of"]) for name, c in checks.items()}
        for seg, checks in section.items()
    }


@pytest.fixture(scope="module")
def planted():
    rows = planted_recordings()
    return rows, run_sql_pipeline(tracks_frame(rows))


def test_counts_equal_the_reference_on_planted_faults(planted) -> None:
    rows, con = planted
    expected = ref.checks(rows)
    assert _sql_counts(con) == expected
    # every planted fault is there to be found
    first = expected[SEGMENT]
    assert all(first[name][0] >= 1 for name in CHECKS), first
    assert first["lane_flicker"][0] == 1 and first["lane_flicker"][1] == 3  # 104 twice, 105
    assert first["overlap"][0] >= 30 + 12  # 103 behind 102 for 30 frames; 109, 110 for 6


def test_each_fault_is_counted_where_it_was_planted(planted) -> None:
    rows, con = planted
    found = con.sql(
        "select vehicle_id, frame_id, speed_fps, accel_fps2, v_vel from int_quality_rows"
        " where segment = $s and positions = 'raw' and vehicle_id in (101, 106)"
        " and (speed_fps < 0 or abs(v_vel - speed_fps) > 5) order by all",
        params={"s": SEGMENT},
    ).fetchall()
    found_at = [(v, f) for v, f, *_ in found]
    assert (101, 39) in found_at and (101, 40) in found_at  # around the step back
    assert (106, 30) in found_at  # the speed spike


def test_thresholds_are_bound_by_name() -> None:
    rows = planted_recordings()
    params = PAPER_PRESET.replace(
        quality_flicker_frames=9, quality_max_accel_mps2=6.0, quality_max_speed_gap_fps=2.0
    )
    con = run_sql_pipeline(tracks_frame(rows), params)
    expected = ref.checks(rows, max_accel_mps2=6.0, max_speed_gap_fps=2.0, flicker_frames=9)
    assert _sql_counts(con) == expected
    assert expected[SEGMENT]["lane_flicker"][0] == 0  # back after 10 frames: not within 9
    assert expected != ref.checks(rows)


def _smoothing_rows() -> dict[str, np.ndarray]:
    """Runs of 1, 2, 5, 31, 200 and 3,000 rows (the last longer than the SQL's chunks of
    weights at 0.1 s and 0.5 s), a run broken by a frame gap, a reused id."""
    rng = np.random.default_rng(11)
    parts = [
        vehicle_rows(SEGMENT, vid, np.arange(10, 10 + n), 100.0 * vid, 40.0, 2, rng, 0.5)
        for vid, n in ((1, 1), (2, 2), (3, 5), (4, 31), (5, 200), (8, 3000))
    ]
    gap = np.concatenate([np.arange(0, 20), np.arange(22, 70)])
    parts.append(vehicle_rows(SEGMENT, 6, gap, 50.0, 30.0, 3, rng, 0.5))
    parts.append(vehicle_rows(SEGMENT, 7, np.arange(500, 520), 0.0, 25.0, 4, rng, 0.5))
    parts.append(vehicle_rows(OTHER, 7, np.arange(0, 45), 10.0, 25.0, 4, rng, 0.5))
    rows = concat_rows(parts)
    # the other columns the tasks read, so that a test sees them carried through
    n = len(rows["vehicle_id"])
    rows["v_width"] = np.round(rng.uniform(5.0, 7.0, n), 1)
    rows["preceding"] = rng.integers(0, 100, n)
    rows["following"] = rng.integers(0, 100, n)
    return rows


@pytest.mark.parametrize("window_s", [0.5, 0.1, 1.2])
def test_smoothing_follows_the_formula(window_s: float) -> None:
    rows = _smoothing_rows()
    params = PAPER_PRESET.replace(smoothing="sema", smoothing_window_s=window_s)
    con = run_sql_pipeline(tracks_frame(rows), params)
    got = con.sql(
        "select segment, vehicle_id, frame_id, local_x, local_y, local_x_raw, local_y_raw"
        " from int_tracks_smoothed"
    ).pl()
    expected = ref.smooth_tracks(rows, window_s)
    key = pl.DataFrame(
        {
            "segment": list(rows["segment"]),
            "vehicle_id": rows["vehicle_id"],
            "frame_id": rows["frame_id"],
            "want_x": expected["local_x"],
            "want_y": expected["local_y"],
            "raw_y": rows["local_y"],
        }
    )
    joined = key.join(got, on=["segment", "vehicle_id", "frame_id"], how="left")
    assert got.height == len(rows["vehicle_id"])
    assert np.max(np.abs((joined["local_x"] - joined["want_x"]).to_numpy())) < 1e-9
    assert np.max(np.abs((joined["local_y"] - joined["want_y"]).to_numpy())) < 1e-9
    assert joined["local_y_raw"].to_list() == joined["raw_y"].to_list()
    # a one-row run keeps its position; a long run's noise is smoothed away
    single = joined.filter(pl.col("vehicle_id") == 1)
    assert single["local_y"].to_list() == single["raw_y"].to_list()
    assert np.max(np.abs((joined["local_y"] - joined["raw_y"]).to_numpy())) > 0.1


def test_task_relations_read_smoothed_positions_when_on() -> None:
    rows = _smoothing_rows()
    smoothed = PAPER_PRESET.replace(smoothing="sema")
    con = run_sql_pipeline(tracks_frame(rows), smoothed)
    ((differ,),) = con.sql(
        "select count(*) from int_tracks_ordered join int_tracks_smoothed"
        " using (segment, vehicle_id, frame_id)"
        " where int_tracks_ordered.local_y is distinct from int_tracks_smoothed.local_y"
        " or int_tracks_ordered.local_x is distinct from int_tracks_smoothed.local_x"
    ).fetchall()
    assert differ == 0
    # every other column the tasks read is the input's
    ((n, differ),) = con.sql(
        "select count(*), count(*) filter (where"
        " (p.lane_id, p.v_length, p.v_width, p.preceding, p.following)"
        " is distinct from (s.lane_id, s.v_length, s.v_width, s.preceding, s.following))"
        " from int_tracks_positioned p join stg_tracks s using (segment, vehicle_id, frame_id)"
    ).fetchall()
    assert n == len(rows["vehicle_id"]) and differ == 0
    # the report is given for both positions; the smoothed one from the smoothed tracks
    expected = ref.checks(rows | ref.smooth_tracks(rows, 0.5))
    assert _sql_counts(con, "smoothed") == expected
    assert _sql_counts(con) == ref.checks(rows)


@pytest.mark.parametrize("frame_shift", [0, 3_000_000])
def test_smoothed_overlaps_where_the_smoothing_reorders_vehicles(frame_shift: int) -> None:
    # three vehicles half a foot apart in one lane, with a foot of noise: their raw order
    # flips from frame to frame and the smoothed one far less, so many places are
    # sorted again on the smoothed positions (frames beyond 2^21: the four-column sort)
    rng = np.random.default_rng(21)
    frames = np.arange(0, 300) + frame_shift
    parts = [
        vehicle_rows(SEGMENT, 201, frames, 100.0, 40.0, 2, rng, 1.0),
        vehicle_rows(SEGMENT, 202, frames, 100.5, 40.0, 2, rng, 1.0),
        vehicle_rows(SEGMENT, 203, frames, 101.0, 40.0, 2, rng, 1.0),
    ]
    rows = concat_rows(parts)
    smoothed = rows | ref.smooth_tracks(rows, 0.5)

    def order(y: np.ndarray) -> list[int]:
        ranked = np.lexsort((rows["vehicle_id"], y, rows["frame_id"]))
        return rows["vehicle_id"][ranked].tolist()

    assert order(rows["local_y"]) != order(smoothed["local_y"])
    con = run_sql_pipeline(tracks_frame(rows), PAPER_PRESET.replace(smoothing="sema"))
    expected = ref.checks(smoothed)
    assert expected[SEGMENT]["overlap"][0] > 0
    assert _sql_counts(con, "smoothed") == expected
    assert _sql_counts(con) == ref.checks(rows)


def test_cslstm_rows_read_smoothed_positions_when_on() -> None:
    rows = _smoothing_rows()
    params = CSLSTM_PRESET.replace(smoothing="sema", smoothing_window_s=0.3)
    con = run_sql_pipeline(tracks_frame(rows), params)
    ((differ, n),) = con.sql(
        "select count(*) filter"
        " (where r.local_y <> s.local_y::float or r.local_x <> s.local_x::float),"
        " count(*) from int_cslstm_rows r join int_cslstm_segments g using (ds_id)"
        " join int_tracks_smoothed s on s.segment = g.segment"
        " and s.vehicle_id = r.vehicle_id and s.frame_id = r.frame"
    ).fetchall()
    assert n > 0 and differ == 0


def test_a_default_build_reads_the_raw_positions() -> None:
    rows = _smoothing_rows()
    con = run_sql_pipeline(tracks_frame(rows))
    assert con.sql("select count(*) from int_tracks_smoothed").fetchall() == [(0,)]
    read = (
        "select segment, vehicle_id, frame_id, local_x, local_y, v_length, v_width, lane_id,"
        " preceding, following from {}"
    )
    ((missing, extra),) = con.sql(
        f"select (select count(*) from ({read.format('stg_tracks')} except all"
        f" select * from int_tracks_positioned)),"
        f" (select count(*) from (select * from int_tracks_positioned except all"
        f" {read.format('stg_tracks')}))"
    ).fetchall()
    assert (missing, extra) == (0, 0)
    assert "quality_smoothed" not in sections_from_rows(check_rows(con))
