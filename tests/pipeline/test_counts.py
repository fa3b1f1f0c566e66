"""The counts relations of STP and MTP builds agree with counts taken by hand in polars."""

from __future__ import annotations

from pathlib import Path

import polars as pl
import pytest

from ngsim_pipeline.build import build
from ngsim_pipeline.inspect import open_build
from ngsim_pipeline.params import PRESETS
from ngsim_pipeline.synth import SynthConfig, simulate, write_recording


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("raw") / "trajectories-0750am-0805am.txt"
    write_recording(simulate(SynthConfig(minutes=1.5, seed=3)), path, fmt="txt")
    return path


def _by(frame: pl.DataFrame, column: str) -> dict[str, int]:
    counted = frame.group_by(column).len().sort(column)
    return dict(zip(counted[column].to_list(), counted["len"].to_list(), strict=True))


def _built(recording: Path, out: Path, preset: str, **changes) -> Path:
    build([recording], out, params=PRESETS[preset].replace(**changes))
    return out


def test_stp_counts(recording: Path, tmp_path: Path) -> None:
    out = _built(recording, tmp_path / "stp", "paper")
    with open_build(out) as built:
        samples, judged = (
            built.relation("int_stp_samples"),
            built.relation("int_stp_candidates_judged"),
        )
        expected = {
            "samples": samples.height,
            "samples_by_split": _by(built.relation("int_sample_splits"), "split"),
            "candidates": built.relation("int_candidates").height,
            "candidates_rejected": _by(judged.filter(~pl.col("is_sample")), "reject_reason"),
            "empty_slots": int((8 - samples["n_neighbours"]).sum()),
            "neighbour_ids_missing_at_t": int(judged["n_neighbours_missing_at_t"].sum()),
        }
        counts = built.manifest["counts"]
    assert samples.height > 0 and expected["candidates_rejected"]
    assert {k: counts[k] for k in expected} == expected
    assert set(counts) - set(expected) == {"duplicate_rows_dropped", "conflicting_rows"}


def test_mtp_counts(recording: Path, tmp_path: Path) -> None:
    out = _built(recording, tmp_path / "mtp", "paper-mtp", mtp_max_surrounding=3)
    with open_build(out) as built:
        samples, targets = built.relation("int_mtp_samples"), built.relation("int_mtp_targets")
        expected = {
            "samples": samples.height,
            "samples_by_split": _by(built.relation("int_sample_splits"), "split"),
            "ego_frames": built.relation("int_mtp_egos").height,
            "targets": int(samples["n_targets"].sum()),
            "surrounding": int(samples["n_surrounding"].sum()),
            "surrounding_dropped": int(samples["surrounding_dropped"].sum()),
            "ego_slots_not_targets": _by(targets.filter(~pl.col("is_target")), "not_target_reason"),
        }
        counts = built.manifest["counts"]
    assert expected["surrounding_dropped"] > 0 and expected["ego_slots_not_targets"]
    assert {k: counts[k] for k in expected} == expected


def test_counts_of_a_build_without_samples_are_zero_and_empty(recording, tmp_path) -> None:
    out = _built(recording, tmp_path / "none", "paper", min_track_length_ft=1e9)
    with open_build(out) as built:
        counts = built.manifest["counts"]
    assert counts["samples"] == counts["empty_slots"] == 0
    assert counts["samples_by_split"] == {} and counts["candidates_rejected"] == {}
