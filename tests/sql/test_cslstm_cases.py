"""The hand-made CS-LSTM cases (tests/support/cslstm_cases.py) against the plain-Python
reference and against the SQL build; one neighbour case also through a real build and the
native loader."""

from __future__ import annotations

from functools import cache

import duckdb
import numpy as np
import pytest

from model.cslstm.data import CslstmSplit
from ngsim_pipeline.build import build
from ngsim_pipeline.columns import TRACKS_TYPES
from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.params import CSLSTM_PRESET
from tests.support.cslstm_cases import CASE_BY_NAME, CASES, US, Case, rows, table
from tests.support.pipeline_harness import run_sql_pipeline
from tests.support.reference.cslstm_reference import (
    DS_IDS,
    build_reference,
    lateral,
    longitudinal,
    matlab_round,
    split_bounds,
)

IDS = [c.name for c in CASES]


@cache
def _reference(name: str):
    return build_reference(CASE_BY_NAME[name].tracks)


@cache
def _sql(name: str) -> dict:
    """What the SQL build made of a case, in the same shapes as the reference's."""
    con = run_sql_pipeline(CASE_BY_NAME[name].tracks, CSLSTM_PRESET)

    def q(query: str) -> list[tuple]:
        return con.execute(query).fetchall()

    seg = {ds: s for s, ds in q("select segment, ds_id from stg_cslstm_segments")}
    out = {
        "grid": {
            (seg[d], v, f): g
            for d, v, f, g in q("select ds_id, vehicle_id, frame, grid from cslstm_shard_samples")
        },
        "labels": {
            (seg[d], v, f): (lat, lon)
            for d, v, f, lat, lon in q(
                "select ds_id, vehicle_id, frame, lat_maneuver, lon_maneuver from int_cslstm_labels"
            )
        },
        "kept": {},
        "split": {
            (seg[d], v): s
            for d, v, s in q("select ds_id, vehicle_id, split from int_cslstm_vehicle_splits")
        },
        "lane": {},
        "skipped": sorted(
            s for (s,) in q("select segment from stg_cslstm_segments where not is_built")
        ),
    }
    for d, v, f, kept, lane in q(
        "select r.ds_id, r.vehicle_id, r.frame, k.is_kept, r.lane from int_cslstm_rows r"
        " join int_cslstm_kept k using (ds_id, vehicle_id, frame) order by all"
    ):
        key = (seg[d], v)
        out["kept"].setdefault(key, [])
        if kept:
            out["kept"][key].append(f)
        out["lane"].setdefault(key, set()).add(lane)
    con.close()
    return out


def _ref_track(case: Case, segment: str, vehicle: int):
    ref = _reference(case.name)
    found = [t for (_, ds, v), t in ref.tracks.items() if ds == DS_IDS[segment] and v == vehicle]
    assert len(found) == 1
    return found[0]


def _ref_rows(case: Case) -> dict:
    ref = _reference(case.name).rows
    segment_of = {ds: s for s, ds in DS_IDS.items()}
    return {
        (segment_of[d], v, f): k
        for k, (d, v, f) in enumerate(
            zip(ref["ds_id"], ref["vehicle_id"], ref["frame"], strict=True)
        )
    }


def _cells(expected: dict[int, int]) -> list[int]:
    grid = [0] * 39
    for cell, vehicle in expected.items():
        grid[cell - 1] = vehicle
    return grid


def test_matlab_round_is_half_away_and_python_round_is_not() -> None:
    assert matlab_round(np.float32(0.5)) == 1 and matlab_round(np.float32(-0.5)) == -1
    assert matlab_round(np.float32(11.5)) == 12
    assert split_bounds(2175) == (1523, 1740)
    assert round(0.7 * 2175) == 1522  # what the contract warns about


@pytest.mark.parametrize("case", [c for c in CASES if c.grid], ids=lambda c: c.name)
def test_grid(case: Case) -> None:
    rows, ref, sql = _ref_rows(case), _reference(case.name).rows, _sql(case.name)
    for key, expected in case.grid.items():
        assert ref["grid"][rows[key]] == _cells(expected), ("reference", key)
        assert sql["grid"][key] == _cells(expected), ("sql", key)


@pytest.mark.parametrize("case", [c for c in CASES if c.lat or c.lon], ids=lambda c: c.name)
def test_labels(case: Case) -> None:
    sql = _sql(case.name)
    for (segment, vehicle, frame), code in case.lat.items():
        track = _ref_track(case, segment, vehicle)
        assert lateral(track.lane, track.frames.index(frame)) == code, ("reference", vehicle, frame)
        assert sql["labels"][(segment, vehicle, frame)][0] == code, ("sql", vehicle, frame)
    for (segment, vehicle, frame), code in case.lon.items():
        track = _ref_track(case, segment, vehicle)
        assert longitudinal(track.y, track.frames.index(frame)) == code, ("reference", vehicle)
        assert sql["labels"][(segment, vehicle, frame)][1] == code, ("sql", vehicle, frame)


@pytest.mark.parametrize("case", [c for c in CASES if c.kept_frames], ids=lambda c: c.name)
def test_kept_rows(case: Case) -> None:
    rows, sql = _ref_rows(case), _sql(case.name)
    for (segment, vehicle), frames in case.kept_frames.items():
        ref_frames = tuple(f for (s, v, f) in rows if (s, v) == (segment, vehicle))
        assert ref_frames == frames, ("reference", vehicle)
        assert tuple(sql["kept"][(segment, vehicle)]) == frames, ("sql", vehicle)


@pytest.mark.parametrize("case", [c for c in CASES if c.split], ids=lambda c: c.name)
def test_split(case: Case) -> None:
    ref, sql = _reference(case.name), _sql(case.name)
    ref_split = {(s, v): split for (split, ds, v) in ref.tracks for s in DS_IDS if DS_IDS[s] == ds}
    for key, split in case.split.items():
        assert ref_split[key] == split, ("reference", key)
        assert sql["split"][key] == split, ("sql", key)


@pytest.mark.parametrize("case", [c for c in CASES if c.lane], ids=lambda c: c.name)
def test_capped_lanes(case: Case) -> None:
    sql = _sql(case.name)
    for (segment, vehicle), lane in case.lane.items():
        assert set(_ref_track(case, segment, vehicle).lane) == {lane}, ("reference", vehicle)
        assert sql["lane"][(segment, vehicle)] == {lane}, ("sql", vehicle)


def test_segments_outside_the_protocol_are_skipped() -> None:
    case = CASE_BY_NAME["neighbour_in_another_split"]
    assert _reference(case.name).skipped_segments == list(case.skipped)
    assert _sql(case.name)["skipped"] == list(case.skipped)


def test_neighbour_in_another_split_is_dropped_by_the_loader(tmp_path) -> None:
    case = CASE_BY_NAME["neighbour_in_another_split"]
    db = tmp_path / "ingested.duckdb"
    con = duckdb.connect(str(db))
    con.register("case_tracks", case.tracks.to_arrow())
    columns = ", ".join(f"{name}::{kind} as {name}" for name, kind in TRACKS_TYPES.items())
    con.execute(f"create table tracks as select {columns} from case_tracks")
    con.execute(
        "create table ingest_report as select segment, any_value(location) as location,"
        " 'txt' as source_shape from tracks group by segment"
    )
    con.close()
    out = tmp_path / "build"
    build([db], out, params=CSLSTM_PRESET, progress=False)
    train = CslstmSplit(out, "train")
    at = int(np.flatnonzero((train.vehicle_id == 7) & (train.frame == 150))[0])
    batch = train.batch(np.array([at]))
    assert train.grid[at, 34] == 8  # cell 35 holds vehicle 8 ...
    assert not batch.nbrs_mask[0].any()  # ... which has no track in the train split
    val = CslstmSplit(out, "val")
    at = int(np.flatnonzero((val.vehicle_id == 8) & (val.frame == 150))[0])
    assert val.grid[at, 4] == 7 and not val.batch(np.array([at])).nbrs_mask[0].any()


def test_a_build_whose_y_span_the_lane_key_cannot_hold_fails_with_a_clear_error() -> None:
    """The grid orders rows by lane * 1,000,000 ft + y; a wider span of y is refused, not wrong."""
    tracks = table(rows(US, 1, 10.0, 3), rows(US, 2, 2_000_000.0, 3))
    with pytest.raises(NgsimError, match="int_cslstm_grid.*local_y spans more than 1,000,000 ft"):
        run_sql_pipeline(tracks, CSLSTM_PRESET)
