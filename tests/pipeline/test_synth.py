"""Physics and bookkeeping of the synthetic NGSIM generator (short recordings)."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest

from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.synth import COLUMNS, SynthConfig, simulate, synthesize, write_recording
from ngsim_pipeline.synth.geometry import US101


@pytest.fixture(scope="module")
def us101():
    return simulate(SynthConfig("us-101", minutes=2.0, seed=3))


@pytest.fixture(scope="module")
def i80():
    return simulate(SynthConfig("i-80", minutes=1.0, seed=4))


def _key(vid, frame):
    return vid.astype(np.int64) * 1_000_000 + frame.astype(np.int64)


def test_rows_sorted_contiguous_and_counted(us101):
    c = us101.columns
    vid, frame = c["vehicle_id"], c["frame_id"]
    key = _key(vid, frame)
    assert np.all(np.diff(key) > 0), "rows must be sorted by (Vehicle_ID, Frame_ID), no repeats"
    same = vid[1:] == vid[:-1]
    assert np.all(np.diff(frame)[same] == 1), "frames of a vehicle are consecutive"
    ids, counts = np.unique(vid, return_counts=True)
    assert np.array_equal(c["total_frames"], counts[np.searchsorted(ids, vid)])
    assert np.array_equal(c["global_time"], US101.segments[0][1] + 100 * frame)
    # Vehicle ids ascend by entry: a later id never enters before an earlier one.
    first = frame[np.r_[True, ~same]]
    assert np.all(np.diff(first) >= 0)
    assert ids[0] == 1 and ids[-1] == ids.size


def test_no_two_vehicles_overlap_in_a_lane(us101):
    c = us101.columns
    o = np.lexsort((c["local_y"], c["lane_id"], c["frame_id"]))
    f, lane, y, ln = c["frame_id"][o], c["lane_id"][o], c["local_y"][o], c["v_length"][o]
    same = (f[1:] == f[:-1]) & (lane[1:] == lane[:-1])
    gap = (y[1:] - ln[1:]) - y[:-1]  # rear of the one ahead minus front of the one behind
    assert same.sum() > 10_000
    assert gap[same].min() > 0.0


def test_preceding_following_and_headways_agree_with_positions(us101):
    c = us101.columns
    key = _key(c["vehicle_id"], c["frame_id"])
    has = c["preceding"] > 0
    pk = _key(c["preceding"][has], c["frame_id"][has])
    idx = np.searchsorted(key, pk)
    assert np.array_equal(key[idx], pk), "the preceding vehicle has a row at that frame"
    assert np.array_equal(c["lane_id"][idx], c["lane_id"][has])
    dy = c["local_y"][idx] - c["local_y"][has]
    assert np.all(dy > 0)
    assert np.allclose(c["space_headway"][has], dy, atol=0.0051)
    v = c["v_vel"][has]
    th = c["time_headway"][has]
    moving = v > 0
    assert np.allclose(
        th[moving], np.minimum(c["space_headway"][has][moving] / v[moving], 9999.99), atol=0.0051
    )
    assert np.all(th[~moving] == 9999.99)
    assert np.all(c["space_headway"][~has] == 0) and np.all(c["time_headway"][~has] == 0)
    # Following is the mirror image of Preceding.
    hf = c["following"] > 0
    fk = _key(c["following"][hf], c["frame_id"][hf])
    jdx = np.searchsorted(key, fk)
    assert np.array_equal(c["preceding"][jdx], c["vehicle_id"][hf])


def test_preceding_is_the_nearest_vehicle_ahead_brute_force(us101):
    c = us101.columns
    for frame in (0, 400, 1100):
        rows = np.flatnonzero(c["frame_id"] == frame)
        for r in rows[:: max(1, rows.size // 40)]:
            same = rows[
                (c["lane_id"][rows] == c["lane_id"][r]) & (c["local_y"][rows] > c["local_y"][r])
            ]
            want = 0 if same.size == 0 else c["vehicle_id"][same[np.argmin(c["local_y"][same])]]
            assert c["preceding"][r] == want


def test_lane_ids_agree_with_lateral_positions(us101):
    c = us101.columns
    lane, x, y = c["lane_id"], c["local_x"], c["local_y"]
    main = lane <= 5
    # Measurement noise (sd 0.3 ft) may put Local_X a little past the border; never far.
    assert np.all(x[main] >= 12 * (lane[main] - 1) - 1.5)
    assert np.all(x[main] <= 12 * lane[main] + 1.5)
    assert np.all(x[lane >= 6] >= 60 - 1.5)
    # Lanes 7 / 6 / 8 along the ramp side; Local_Y noise is at most 0.5 ft.
    assert np.all(y[lane == 7] < US101.merge_y + 0.5)
    assert np.all(y[lane == 8] >= US101.diverge_y - 0.5)
    aux = lane == 6
    assert np.all((y[aux] >= US101.merge_y - 0.5) & (y[aux] < US101.diverge_y + 0.5))
    assert set(np.unique(lane)) <= set(range(1, 9))
    assert {7, 8} <= set(np.unique(lane).tolist()), "ramp users are present"


def test_lane_id_does_not_flicker_on_most_vehicles(us101):
    c = us101.columns
    vid, lane = c["vehicle_id"], c["lane_id"]
    chg = (vid[1:] == vid[:-1]) & (lane[1:] != lane[:-1])
    per = np.bincount(vid[1:][chg], minlength=vid.max() + 1)[1:]
    assert (per >= 4).mean() < 0.05
    assert (per == 0).mean() > 0.4


def test_speeds_accelerations_and_positions_are_physical(us101):
    c = us101.columns
    v, a = c["v_vel"], c["v_acc"]
    assert v.min() >= 0 and v.max() < 130
    assert np.abs(a).max() <= 11.2
    vid, y = c["vehicle_id"], c["local_y"]
    assert y.min() >= -1 and y.max() <= US101.record_length_ft + 1
    # Over whole tracks, distance travelled matches the recorded speeds.
    starts = np.flatnonzero(np.r_[True, vid[1:] != vid[:-1]])
    ends = np.r_[starts[1:], vid.size] - 1
    long = (ends - starts) > 100
    dist = y[ends] - y[starts]
    integ = np.add.reduceat(v, starts) * 0.1
    assert np.allclose(dist[long], integ[long], rtol=0.05, atol=5.0)
    # Vehicles never drive backwards by more than the measurement noise.
    same = vid[1:] == vid[:-1]
    assert np.diff(y)[same].min() > -1.5


def test_vehicle_classes_and_sizes(us101):
    c = us101.columns
    cls, ln, wd = c["v_class"], c["v_length"], c["v_width"]
    assert set(np.unique(cls)) <= {1, 2, 3}
    assert np.all((ln[cls == 2] >= 12) & (ln[cls == 2] <= 20))
    if (cls == 3).any():
        assert ln[cls == 3].min() >= 25
    assert np.all((wd > 2) & (wd < 9))


def test_global_coordinates_in_state_plane_magnitudes(us101, i80):
    gx, gy = us101.columns["global_x"], us101.columns["global_y"]
    assert gx.min() > 6.44e6 and gx.max() < 6.46e6 and gy.min() > 1.86e6 and gy.max() < 1.88e6
    gx, gy = i80.columns["global_x"], i80.columns["global_y"]
    assert gx.min() > 6.03e6 and gx.max() < 6.05e6 and gy.min() > 2.13e6 and gy.max() < 2.14e6
    # Distances are preserved by the local -> global placement.
    c = i80.columns
    d_local = np.hypot(np.diff(c["local_x"][:50]), np.diff(c["local_y"][:50]))
    d_global = np.hypot(np.diff(c["global_x"][:50]), np.diff(c["global_y"][:50]))
    assert np.allclose(d_local, d_global, atol=0.01)


def test_i80_lanes(i80):
    lane = i80.columns["lane_id"]
    assert set(np.unique(lane)) <= set(range(1, 8))
    assert 6 in lane and 7 in lane


def test_same_seed_same_bytes_other_seed_other_bytes(tmp_path):
    a = synthesize(tmp_path / "a.txt", minutes=0.5, seed=11)
    b = synthesize(tmp_path / "b.txt", minutes=0.5, seed=11)
    c = synthesize(tmp_path / "c.txt", minutes=0.5, seed=12)
    assert a.path.read_bytes() == b.path.read_bytes()
    assert a.path.read_bytes() != c.path.read_bytes()


@pytest.fixture(scope="module")
def small():
    return simulate(SynthConfig("us-101", minutes=0.5, seed=5))


def _parse_txt(text: str) -> dict[str, np.ndarray]:
    vals = np.array([line.split() for line in text.splitlines()], dtype=float)
    return {c: vals[:, i] for i, c in enumerate(COLUMNS)}


def _assert_same(got: dict[str, np.ndarray], rec) -> None:
    for c in COLUMNS:
        assert np.array_equal(np.asarray(got[c], dtype=float), rec.columns[c].astype(float)), c


def test_txt_shape_matches_ngsim(tmp_path, small):
    path = write_recording(small, tmp_path / "t.txt", "txt")
    text = path.read_text()
    first = text.splitlines()[0]
    assert first.startswith(" ") and first.endswith(" ") and "," not in first
    fields = first.split()
    assert len(fields) == 18
    # Decimals as NGSIM prints them.
    assert [len(f.split(".")[1]) if "." in f else 0 for f in fields] == [
        0,
        0,
        0,
        0,
        3,
        3,
        3,
        3,
        1,
        1,
        0,
        2,
        2,
        0,
        0,
        0,
        2,
        2,
    ]
    _assert_same(_parse_txt(text), small)


def test_csv_header_and_values(tmp_path, small):
    path = write_recording(small, tmp_path / "t.csv", "csv")
    rows = list(csv.reader(io.StringIO(path.read_text())))
    assert rows[0][8] == "v_Length" and rows[0][14] == "Preceeding"
    assert rows[0][16:] == ["Space_Hdwy", "Time_Hdwy"]
    vals = np.array(rows[1:], dtype=float)
    _assert_same({c: vals[:, i] for i, c in enumerate(COLUMNS)}, small)


def test_combined_with_portal_quirks(tmp_path, small):
    other = simulate(SynthConfig("us-101", minutes=0.5, seed=5, recording=1))
    path = write_recording(
        [small, other],
        tmp_path / "c.csv",
        "combined",
        bom=True,
        crlf=True,
        thousands=True,
        shuffle=True,
        duplicate_rows=7,
        seed=1,
    )
    raw = path.read_bytes()
    assert raw.startswith("\ufeff".encode()) and b"\r\n" in raw
    text = raw.decode("utf-8-sig")
    assert '"9,999.99"' in text or '",' in text
    rows = list(csv.reader(io.StringIO(text, newline="")))
    header = rows[0]
    assert len(header) == 25 and header[-1] == "Location" and header[8] == "v_length"
    body = rows[1:]
    assert len(body) == small.rows + other.rows + 7
    assert all(r[14:20] == [""] * 6 and r[24] == "us-101" for r in body)
    vals = np.array([[f.replace(",", "") for f in r[:14] + r[20:24]] for r in body], dtype=float)
    # Undo the shuffle and the duplicates, then compare with both recordings.
    got = {c: vals[:, i] for i, c in enumerate(COLUMNS)}
    start = got["global_time"] - 100 * got["frame_id"]
    for rec in (small, other):
        sel = start == rec.t0_ms
        keys = np.unique(np.stack([got[c][sel] for c in COLUMNS], axis=1), axis=0)
        want = np.stack([rec.columns[c].astype(float) for c in COLUMNS], axis=1)
        want = want[np.lexsort(want.T[::-1])]
        assert np.array_equal(keys, want)


def test_bad_requests_raise_ngsim_error(tmp_path, small):
    with pytest.raises(NgsimError, match="location"):
        SynthConfig("lankershim")
    with pytest.raises(NgsimError, match="format"):
        write_recording(small, tmp_path / "x", "parquet")
    with pytest.raises(NgsimError, match="combined"):
        write_recording([small, small], tmp_path / "x.txt", "txt")
    with pytest.raises(NgsimError, match="folder"):
        synthesize(tmp_path / "missing" / "x.txt", minutes=0.1)


def test_folder_gets_ngsim_file_names(tmp_path):
    s = synthesize(tmp_path, location="i-80", minutes=0.2, seed=1, fmt="csv")
    assert s.path.name == "trajectories-0400-0415.csv"
    s = synthesize(tmp_path, minutes=0.2, seed=1, fmt="combined", recordings=2)
    assert s.path.name == "ngsim-combined-synthetic.csv" and len(s.recordings) == 2
    # a new name without an extension (`--out raw/`) is a folder to create
    s = synthesize(tmp_path / "raw", minutes=0.2, seed=1)
    assert s.path == tmp_path / "raw" / "trajectories-0750am-0805am.txt"


def test_cli_synth(tmp_path):
    from typer.testing import CliRunner

    from cli.main import app

    runner = CliRunner()
    res = runner.invoke(app, ["synth", "--out", str(tmp_path), "--minutes", "0.2", "--seed", "2"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "trajectories-0750am-0805am.txt").stat().st_size > 0
    assert "vehicles" in res.output
    res = runner.invoke(app, ["synth", "--out", str(tmp_path), "--location", "nowhere"])
    assert res.exit_code == 1


@pytest.mark.parametrize("fmt", ["txt", "csv", "combined"])
def test_every_shape_reads_back_through_ingest(tmp_path, small, fmt):
    ingest = pytest.importorskip("ngsim_pipeline.ingest")
    duckdb = pytest.importorskip("duckdb")
    quirks = (
        {"bom": True, "crlf": True, "thousands": True, "shuffle": True} if fmt == "combined" else {}
    )
    name = "trajectories-0750am-0805am." + ("txt" if fmt == "txt" else "csv")
    if fmt == "combined":
        name = "ngsim-combined-synthetic.csv"
    path = write_recording(small, tmp_path / name, fmt, **quirks)
    con = duckdb.connect()
    ingest.load_tracks(con, [path])
    segs = con.execute("select distinct segment, location from tracks").fetchall()
    assert segs == [("us-101/0750am-0805am", "us-101")]
    got = con.execute(
        "select " + ", ".join(COLUMNS) + " from tracks order by vehicle_id, frame_id"
    ).fetchnumpy()
    _assert_same(got, small)


def test_speed_changes_frame_to_frame_stay_physical(us101):
    c = us101.columns
    same = c["vehicle_id"][1:] == c["vehicle_id"][:-1]
    dv = np.abs(np.diff(c["v_vel"]))[same]
    # 11.2 ft/s² over 0.1 s is 1.1 ft/s; the measurement noise adds a little on top.
    assert np.quantile(dv, 0.999) < 2.5
    assert (dv > 5.0).mean() < 1e-4


def test_lane_changes_are_smooth_lateral_moves(us101):
    c = us101.columns
    vid, lane, x, frame = c["vehicle_id"], c["lane_id"], c["local_x"], c["frame_id"]
    chg = np.flatnonzero(
        (vid[1:] == vid[:-1]) & (lane[1:] != lane[:-1]) & (lane[1:] <= 5) & (lane[:-1] <= 5)
    )
    checked = 0
    for i in chg:
        w = np.flatnonzero((vid == vid[i]) & (frame >= frame[i] - 60) & (frame < frame[i] + 60))
        if w.size < 120:
            continue
        xs = x[w]
        if np.ptp(xs) < 10:  # a slow drift across a border, not a manoeuvre
            continue
        checked += 1
        # No jump: at most ~1.9 * 12 ft / 4 s of lateral speed, over any 1 s.
        assert np.abs(xs[10:] - xs[:-10]).max() < 8.0
    assert checked >= 3


def _funnel(rec) -> list[int]:
    """The paper's target criteria T1-T5 (docs/selection.md §2), computed directly with numpy."""
    c = rec.columns
    vid, fr, lane, x, y = (
        c[k] for k in ("vehicle_id", "frame_id", "lane_id", "local_x", "local_y")
    )
    starts = np.flatnonzero(np.r_[True, vid[1:] != vid[:-1]])
    ends = np.r_[starts[1:], vid.size]
    ok = np.maximum.reduceat(lane, starts) <= 6
    out = [starts.size, int(ok.sum())]
    chg = np.r_[False, (vid[1:] == vid[:-1]) & (lane[1:] != lane[:-1])]
    ok &= np.add.reduceat(chg.astype(int), starts) == 1
    out.append(int(ok.sum()))
    ok &= np.maximum.reduceat(y, starts) - np.minimum.reduceat(y, starts) >= 1000
    out.append(int(ok.sum()))
    t4 = np.zeros_like(ok)
    t5 = np.zeros_like(ok)
    for i in np.flatnonzero(ok):
        s, e = starts[i], ends[i]
        j = s + int(np.flatnonzero(chg[s:e])[0]) - 1  # last row in the origin lane
        t4[i] = 300 <= y[j] <= 1900
        w = (fr[s:e] >= fr[j] - 60) & (fr[s:e] < fr[j] + 60)
        t5[i] = np.ptp(x[s:e][w]) > 10
    ok &= t4
    out.append(int(ok.sum()))
    ok &= t5
    out.append(int(ok.sum()))
    return out


@pytest.mark.slow
def test_fifteen_minutes_of_us101_look_like_the_paper():
    rec = simulate(SynthConfig("us-101", minutes=15.0, seed=0))
    assert 0.9e6 < rec.rows < 1.5e6
    f = _funnel(rec)
    assert 1600 < f[0] < 2400
    assert 0.04 < f[-1] / f[0] < 0.09  # the paper: 124 of 1,993
    assert all(a - b >= 3 for a, b in zip(f, f[1:], strict=False)), f  # every criterion rejects
