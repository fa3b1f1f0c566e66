"""The DuckDB build agrees with the independent reference on synthetic recordings.

A synthetic US-101 recording goes through the whole chain (file -> ingest -> sql/ ->
shards); the reference (tests/support/reference, plain Python from docs/selection.md) is
run on the build's own `tracks` and must find the same funnel, targets, lane changes,
candidates, sample set, slot ids, split and array values (within 1e-4 ft).
"""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

from ngsim_pipeline.build import build
from ngsim_pipeline.inspect import open_build
from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.shards import shard_paths
from ngsim_pipeline.synth import SynthConfig, simulate, write_recording
from ngsim_pipeline.tasks.stp.arrays import N_SLOTS
from tests.support.reference import stp_reference as ref

MINUTES = 3.0


@pytest.fixture(scope="module")
def recording_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("raw")
    path = folder / "trajectories-0750am-0805am.txt"
    write_recording(simulate(SynthConfig(minutes=MINUTES, seed=7)), path, fmt="txt")
    return path


def _build_and_reference(recording_file, tmp_path_factory, params: BuildParams):
    out = tmp_path_factory.mktemp("build") / "b"
    result = build([recording_file], out, params=params, progress=False)
    with open_build(out) as built:
        tracks = built.relation("tracks")
        sql_targets = built.relation("int_targets_selected")
        sql_candidates = built.relation("int_stp_candidates_judged")
    targets = ref.select_targets(tracks, params)
    samples = ref.build_samples(tracks, targets, params)
    shards = pq.read_table(shard_paths(out))
    return result.manifest, sql_targets, sql_candidates, shards, tracks, targets, samples


@pytest.fixture(scope="module")
def random_split(recording_file, tmp_path_factory):
    params = BuildParams(val_size=0.2, test_size=0.1, seed=3)
    return params, *_build_and_reference(recording_file, tmp_path_factory, params)


def test_the_recording_has_targets_and_samples(random_split) -> None:
    _, manifest, *_ = random_split
    (counts,) = manifest["funnel"].values()
    assert counts["T5"] >= 5 and manifest["counts"]["samples"] >= 500


def test_funnel(random_split) -> None:
    _, manifest, _, _, _, _, targets, _ = random_split
    assert manifest["funnel"] == ref.funnel(targets)


def test_first_failed_criterion_of_every_vehicle(random_split) -> None:
    _, _, sql_targets, _, _, _, targets, _ = random_split
    got = dict(
        zip(
            zip(sql_targets["segment"], sql_targets["vehicle_id"], strict=True),
            sql_targets["first_failed_criterion"],
            strict=True,
        )
    )
    want = dict(
        zip(
            zip(targets["segment"], targets["vehicle_id"], strict=True),
            targets["first_failed"],
            strict=True,
        )
    )
    assert got == want


def test_lane_change_frames_and_directions(random_split) -> None:
    _, _, sql_targets, _, _, _, targets, _ = random_split
    cols = ["segment", "vehicle_id", "lc_frame", "lc_direction"]
    got = sql_targets.filter(sql_targets["is_target"]).select(cols).sort(cols[:2])
    want = targets.filter(targets["is_target"]).select(cols).sort(cols[:2])
    assert got.rows() == want.rows()


def test_candidates_and_their_outcomes(random_split) -> None:
    params, _, _, sql_candidates, _, tracks, targets, _ = random_split
    outcomes = ref.candidate_outcomes(tracks, targets, params)
    key = ["segment", "target_id", "frame"]
    got = sql_candidates.select(*key, "is_sample", "n_neighbours_missing_at_t").sort(key)
    want = outcomes.select(*key, "is_sample", "n_missing_neighbours").sort(key)
    assert got.rows() == want.rows()


def test_sample_set_slots_and_split(random_split) -> None:
    params, _, _, _, shards, _, _, samples = random_split
    assert shards["segment"].to_pylist() == list(samples["segment"])
    assert shards["target_id"].to_numpy().tolist() == samples["target_id"].tolist()
    assert shards["frame"].to_numpy().tolist() == samples["frame"].tolist()
    slot_ids = np.stack(shards["slot_ids"].to_numpy(zero_copy_only=False))
    np.testing.assert_array_equal(slot_ids, samples["slot_ids"])
    np.testing.assert_array_equal(
        shards["split"].to_numpy(zero_copy_only=False), ref.assign_split(samples, params)
    )


def _array(shards, name: str, shape: tuple[int, ...]) -> np.ndarray:
    flat = shards[name].combine_chunks().values.to_numpy(zero_copy_only=False)
    return flat.reshape(shards.num_rows, *shape)


def test_array_values(random_split) -> None:
    params, _, _, _, shards, _, _, samples = random_split
    points, future = params.history_points, params.future_points
    np.testing.assert_allclose(
        _array(shards, "hist", (N_SLOTS, points, 2)), samples["hist"], atol=1e-4
    )
    np.testing.assert_allclose(_array(shards, "fut", (future, 2)), samples["fut"], atol=1e-4)
    np.testing.assert_allclose(_array(shards, "origin", (2,)), samples["origin"], atol=1e-9)
    np.testing.assert_array_equal(_array(shards, "hist_mask", (N_SLOTS,)), samples["hist_mask"])
    np.testing.assert_array_equal(_array(shards, "slot_lane", (N_SLOTS,)), samples["slot_lane"])
    np.testing.assert_allclose(_array(shards, "slot_size", (N_SLOTS, 2)), samples["slot_size"])


def test_vehicle_split_matches_and_leaks_no_target(recording_file, tmp_path_factory) -> None:
    params = BuildParams(split="vehicle", val_size=0.25, seed=1)
    _, _, _, shards, _, _, samples = _build_and_reference(recording_file, tmp_path_factory, params)
    split = shards["split"].to_numpy(zero_copy_only=False)
    np.testing.assert_array_equal(split, ref.assign_split(samples, params))
    targets = shards["target_id"].to_numpy()
    assert not set(targets[split == "val"]) & set(targets[split == "train"])
    assert (split == "val").sum() >= round(0.25 * len(split))
