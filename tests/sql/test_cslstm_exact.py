"""A `--preset cslstm` build of a synthetic US-101 + I-80 pair: shards and tracks agree
exactly with the plain-Python reference (tests/reference/cslstm_reference.py), the `.mat`
export holds what docs/cslstm.md §7 says, and the native loader agrees row for row with a
plain port of §8 run on the exported files."""

from __future__ import annotations

import duckdb
import numpy as np
import polars as pl
import pyarrow.parquet as pq
import pytest

from model.cslstm.data import CslstmSplit
from ngsim_pipeline.build import INSPECT_DB_NAME, build
from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.params import CSLSTM_PRESET, PAPER_PRESET
from ngsim_pipeline.shards import build_files
from ngsim_pipeline.synth import synthesize
from ngsim_pipeline.tasks.cslstm.export import EXPORT_RECORD, MAT_FILES, export_cslstm_mat
from tests.support.cslstm_loader_port import MatSplit
from tests.support.reference.cslstm_reference import SPLITS, build_reference

scipy_io = pytest.importorskip("scipy.io")

RECORDINGS = (("us-101", "trajectories-0750am-0805am.txt"), ("i-80", "trajectories-0400-0415.txt"))


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    raw = tmp_path_factory.mktemp("raw")
    for seed, (location, name) in enumerate(RECORDINGS, start=21):
        synthesize(raw / name, location=location, minutes=0.75, seed=seed)
    out = tmp_path_factory.mktemp("build") / "b"
    result = build([raw], out, params=CSLSTM_PRESET, progress=False)
    con = duckdb.connect(str(out / INSPECT_DB_NAME), read_only=True)
    tracks = con.sql("select * from tracks").pl()
    con.close()
    mats = tmp_path_factory.mktemp("mat") / "m"
    export_cslstm_mat(out, mats)
    return out, result.manifest, build_reference(tracks), mats


def _samples(out, manifest) -> pl.DataFrame:
    return pl.from_arrow(pq.read_table(build_files(out, manifest, "shards")))


def test_both_recordings_have_samples_in_every_split(built) -> None:
    _, manifest, _, _ = built
    assert {s["segment"]: s["ds_id"] for s in manifest["segments"]} == {
        "us-101/0750am-0805am": 1,
        "i-80/0400pm-0415pm": 4,
    }
    for splits in manifest["counts"]["by_recording"].values():
        assert all(splits[s]["n_samples"] > 100 for s in SPLITS)


def test_kept_rows_agree_with_the_reference_bit_for_bit(built) -> None:
    out, manifest, ref, _ = built
    got = _samples(out, manifest)
    order = {s: k for k, s in enumerate(SPLITS)}
    # shards: (ds_id, vehicle_id, frame) order; the reference lists split by split
    got = got.with_columns(rank=pl.col("split").replace_strict(order)).sort(
        "rank", "ds_id", "vehicle_id", "frame", maintain_order=True
    )
    rows = ref.rows
    assert got.height == len(rows["frame"]) > 5000
    for mine, theirs in [
        ("split", "split"),
        ("ds_id", "ds_id"),
        ("vehicle_id", "vehicle_id"),
        ("frame", "frame"),
        ("lane_id", "lane"),
        ("lat_maneuver", "lat"),
        ("lon_maneuver", "lon"),
    ]:
        assert got[mine].to_list() == list(rows[theirs]), mine
    for mine, theirs in [("local_x", "x"), ("local_y", "y")]:
        want = np.array(rows[theirs], dtype=np.float32).view(np.int32)
        np.testing.assert_array_equal(got[mine].to_numpy().view(np.int32), want, err_msg=mine)
    np.testing.assert_array_equal(np.stack(got["grid"].to_numpy()), np.array(rows["grid"]))
    assert {1, 2, 3} <= set(got["lat_maneuver"]) and {1, 2} <= set(got["lon_maneuver"])
    assert (np.stack(got["grid"].to_numpy()) > 0).sum() > got.height  # neighbours exist


def test_shards_are_in_ds_vehicle_frame_order(built) -> None:
    out, manifest, _, _ = built
    got = _samples(out, manifest)
    assert got.select("ds_id", "vehicle_id", "frame").equals(
        got.select("ds_id", "vehicle_id", "frame").sort("ds_id", "vehicle_id", "frame")
    )


def test_tracks_agree_with_the_reference(built) -> None:
    out, manifest, ref, _ = built
    tracks = pq.read_table(build_files(out, manifest, "tracks")).to_pylist()
    assert [(t["split"], t["ds_id"], t["vehicle_id"]) for t in tracks] == sorted(
        ref.tracks, key=lambda k: (k[0], k[1], k[2])
    )
    for t in tracks:
        want = ref.tracks[(t["split"], t["ds_id"], t["vehicle_id"])]
        assert t["frames"] == want.frames
        assert np.array_equal(np.array(t["x"], np.float32), np.array(want.x, np.float32))
        assert np.array_equal(np.array(t["y"], np.float32), np.array(want.y, np.float32))


def test_manifest_counts_match_the_shards(built) -> None:
    out, manifest, _, _ = built
    got = _samples(out, manifest)
    counts = manifest["counts"]
    assert counts["samples"] == got.height
    assert counts["samples_by_split"] == dict(got.group_by("split").len().sort("split").iter_rows())
    occupied = int((np.stack(got["grid"].to_numpy()) > 0).sum())
    assert counts["totals"]["occupied_cells"] == occupied
    braking = int((got["lon_maneuver"] == 2).sum())
    assert counts["totals"]["lon_braking"] == braking


def test_mat_files_hold_traj_and_tracks_as_contract_section_7(built) -> None:
    out, manifest, ref, mats = built
    got = _samples(out, manifest)
    for split, name in MAT_FILES.items():
        mat = scipy_io.loadmat(mats / name)
        traj, cells = mat["traj"], mat["tracks"]
        assert traj.dtype == np.float32 and traj.shape[1] == 47
        rows = got.filter(pl.col("split") == split)
        np.testing.assert_array_equal(traj[:, 0], rows["ds_id"].to_numpy())
        np.testing.assert_array_equal(traj[:, 1], rows["vehicle_id"].to_numpy())
        np.testing.assert_array_equal(traj[:, 2], rows["frame"].to_numpy())
        np.testing.assert_array_equal(traj[:, 3], rows["local_x"].to_numpy())
        np.testing.assert_array_equal(traj[:, 7], rows["lon_maneuver"].to_numpy())
        np.testing.assert_array_equal(traj[:, 8:], np.stack(rows["grid"].to_numpy()))
        keys = [k for k in ref.tracks if k[0] == split]
        assert cells.shape == (max(k[1] for k in keys), max(k[2] for k in keys))
        for (_, ds, vehicle), track in ref.tracks.items():
            if _ != split:
                continue
            cell = cells[ds - 1, vehicle - 1]
            assert cell.dtype == np.float32 and cell.shape == (3, len(track.frames))
            np.testing.assert_array_equal(cell[2], np.array(track.y, np.float32))
        present = {(k[1], k[2]) for k in keys}
        empty = [
            cells[i, j].shape
            for i in range(cells.shape[0])
            for j in range(cells.shape[1])
            if (i + 1, j + 1) not in present
        ]
        assert empty and set(empty) == {(0, 0)}


def test_export_refuses_to_overwrite_without_force(built, tmp_path) -> None:
    out, _, _, _ = built
    target = tmp_path / "mats"
    export_cslstm_mat(out, target)
    before = (target / "ValSet.mat").read_bytes()
    with pytest.raises(NgsimError, match="--force"):
        export_cslstm_mat(out, target)
    export_cslstm_mat(out, target, force=True)
    assert (target / "ValSet.mat").read_bytes() == before
    # the three .mat files and the record that marks the folder as an export (for --force)
    assert sorted(p.name for p in target.iterdir()) == sorted([*MAT_FILES.values(), EXPORT_RECORD])


def test_export_refuses_a_build_of_another_task(tmp_path) -> None:
    from ngsim_pipeline.manifest import write_manifest

    fake = tmp_path / "stp"
    fake.mkdir()
    write_manifest({"task": PAPER_PRESET.task, "params": PAPER_PRESET.as_dict()}, fake)
    with pytest.raises(NgsimError, match="preset cslstm"):
        export_cslstm_mat(fake, tmp_path / "out")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("split", SPLITS)
def test_native_loader_agrees_with_a_port_of_section_8(built, split: str) -> None:
    out, _, _, mats = built
    loader = CslstmSplit(out, split)
    port = MatSplit(scipy_io.loadmat(mats / MAT_FILES[split]))
    assert len(loader) == len(port.D)
    rows = np.arange(len(loader))
    if len(rows) > 1500:
        rows = np.sort(np.random.default_rng(0).choice(rows, 1500, replace=False))
    batch = loader.batch(rows)
    social = batch.social_mask()
    n_neighbours = 0
    for b, k in enumerate(rows):
        hist, fut, neighbours, lat_enc, lon_enc = port.item(int(k))
        assert batch.hist_mask[b] == (len(hist) > 0)
        if len(hist):
            np.testing.assert_array_equal(batch.hist[b], hist)
        assert batch.op_mask[b].sum() == len(fut) and batch.op_mask[b, : len(fut)].all()
        np.testing.assert_array_equal(batch.fut[b, : len(fut)], fut)
        for cell, nbr in enumerate(neighbours):
            assert batch.nbrs_mask[b, cell] == (len(nbr) > 0)
            assert social[b, cell // 13, cell % 13] == (len(nbr) > 0)
            if len(nbr):
                n_neighbours += 1
                np.testing.assert_array_equal(batch.nbrs[b, cell], nbr)
        np.testing.assert_array_equal(batch.lat_enc[b], lat_enc)
        np.testing.assert_array_equal(batch.lon_enc[b], lon_enc)
    assert n_neighbours > len(rows)
    assert (batch.op_mask.sum(axis=1) < 25).any()  # short futures near track ends


def test_the_same_input_gives_byte_identical_shards_tracks_and_mat_files(built, tmp_path) -> None:
    out, manifest, _, mats = built
    raw = tmp_path / "raw"
    raw.mkdir()
    for seed, (location, name) in enumerate(RECORDINGS, start=21):
        synthesize(raw / name, location=location, minutes=0.75, seed=seed)
    again = build([raw], tmp_path / "again", params=CSLSTM_PRESET, progress=False).manifest
    assert again["shards"] == manifest["shards"] and again["tracks"] == manifest["tracks"]
    export_cslstm_mat(tmp_path / "again", tmp_path / "mats")
    for name in MAT_FILES.values():
        assert (tmp_path / "mats" / name).read_bytes() == (mats / name).read_bytes(), name
