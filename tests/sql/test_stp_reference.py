"""Checks the plain-Python reference of docs/selection.md §2-§3 against the hand-made cases.

The expectations in tests/support/stp_cases.py were worked out by hand from docs/selection.md,
so these tests validate the reference itself before it is used to check the SQL build.
"""

from __future__ import annotations

import hashlib
from functools import cache

import numpy as np
import polars as pl
import pytest

from ngsim_pipeline.params import BuildParams
from tests.support.reference.stp_reference import (
    assign_split,
    build_samples,
    candidate_outcomes,
    funnel,
    resolve_size,
    select_targets,
)
from tests.support.stp_cases import CASE_BY_NAME, CASES, Case, lane_changer, tracks_of

PARAMS = BuildParams()


@cache
def _run(name: str) -> tuple[pl.DataFrame, dict[str, np.ndarray], pl.DataFrame]:
    """(targets, samples, candidate outcomes) of one case, computed once."""
    case = CASE_BY_NAME[name]
    targets = select_targets(case.tracks, PARAMS)
    return (
        targets,
        build_samples(case.tracks, targets, PARAMS),
        candidate_outcomes(case.tracks, targets, PARAMS),
    )


def _ids(cases: list[Case]) -> list[str]:
    return [c.name for c in cases]


def _with(attr: str) -> list[Case]:
    return [c for c in CASES if getattr(c, attr)]


def _sample_row(samples: dict[str, np.ndarray], pair: tuple[str, int], frame: int) -> int:
    hits = np.flatnonzero(
        (samples["segment"] == pair[0])
        & (samples["target_id"] == pair[1])
        & (samples["frame"] == frame)
    )
    assert len(hits) == 1, f"no sample {pair} t={frame}"
    return int(hits[0])


def _candidate(outcomes: pl.DataFrame, pair: tuple[str, int], frame: int) -> dict:
    rows = outcomes.filter(
        (pl.col("segment") == pair[0])
        & (pl.col("target_id") == pair[1])
        & (pl.col("frame") == frame)
    ).to_dicts()
    assert len(rows) == 1, f"no candidate {pair} t={frame}"
    return rows[0]


@pytest.mark.parametrize("case", CASES, ids=_ids(CASES))
def test_first_failed_criterion_of_every_vehicle(case: Case) -> None:
    targets, _, _ = _run(case.name)
    got = {(r["segment"], r["vehicle_id"]): r["first_failed"] for r in targets.to_dicts()}
    want = {case.pair(k): v for k, v in case.expected_first_failed.items()}
    assert got == want
    assert targets["is_target"].to_list() == [f is None for f in targets["first_failed"]]


@pytest.mark.parametrize("case", CASES, ids=_ids(CASES))
def test_funnel_counts_follow_first_failed(case: Case) -> None:
    targets, _, _ = _run(case.name)
    want: dict[str, dict[str, int]] = {}
    for key, failed in case.expected_first_failed.items():
        seg = case.pair(key)[0]
        counts = want.setdefault(seg, {"vehicles": 0, "T1": 0, "T2": 0, "T3": 0, "T4": 0, "T5": 0})
        counts["vehicles"] += 1
        # a vehicle first rejected by Tk still counts as selected after every criterion before k
        stop = 6 if failed is None else int(failed[1])
        for k in range(1, stop):
            counts[f"T{k}"] += 1
    assert funnel(targets) == want


@pytest.mark.parametrize("case", CASES, ids=_ids(CASES))
def test_lane_change_frame_and_direction(case: Case) -> None:
    targets, samples, _ = _run(case.name)
    chosen = targets.filter(pl.col("is_target"))
    got = {
        (r["segment"], r["vehicle_id"]): (r["lc_frame"], r["lc_direction"])
        for r in chosen.to_dicts()
    }
    assert got == {case.pair(k): v for k, v in case.expected_lc.items()}
    # every sample carries its target's lc
    for seg, tid, lc, d in zip(
        samples["segment"],
        samples["target_id"],
        samples["lc_frame"],
        samples["lc_direction"],
        strict=True,
    ):
        assert got[(seg, int(tid))] == (int(lc), d)


PINNED = [c for c in CASES if c.expected_sample_frames is not None]


@pytest.mark.parametrize("case", PINNED, ids=_ids(PINNED))
def test_sample_frames(case: Case) -> None:
    targets, samples, _ = _run(case.name)
    got: dict[tuple[str, int], list[int]] = {}
    for seg, tid, t in zip(samples["segment"], samples["target_id"], samples["frame"], strict=True):
        got.setdefault((seg, int(tid)), []).append(int(t))
    want = {case.pair(k): list(v) for k, v in case.expected_sample_frames.items()}
    n_targets = int(targets["is_target"].sum())
    assert len(want) == n_targets, "a pinned case pins every target"
    assert {k: v for k, v in got.items() if v} == {k: v for k, v in want.items() if v}


@pytest.mark.parametrize("case", _with("expected_slots"), ids=_ids(_with("expected_slots")))
def test_slot_ids(case: Case) -> None:
    _, samples, outcomes = _run(case.name)
    for (key, t), slots in case.expected_slots.items():
        cand = _candidate(outcomes, case.pair(key), t)
        assert tuple(cand["slot_ids"]) == slots, (key, t)
        if cand["is_sample"]:
            row = _sample_row(samples, case.pair(key), t)
            assert tuple(samples["slot_ids"][row].tolist()) == slots


@pytest.mark.parametrize("case", _with("expected_values"), ids=_ids(_with("expected_values")))
def test_array_values(case: Case) -> None:
    _, samples, _ = _run(case.name)
    for (key, t), values in case.expected_values.items():
        row = _sample_row(samples, case.pair(key), t)
        for (name, *index), want in values.items():
            got = samples[name][row][tuple(index)]
            np.testing.assert_array_equal(got, np.asarray(want), err_msg=f"{name}{index} t={t}")


@pytest.mark.parametrize(
    "case", _with("expected_candidates"), ids=_ids(_with("expected_candidates"))
)
def test_candidate_frames(case: Case) -> None:
    _, _, outcomes = _run(case.name)
    for key, (first, stop) in case.expected_candidates.items():
        seg, tid = case.pair(key)
        mine = outcomes.filter((pl.col("segment") == seg) & (pl.col("target_id") == tid))
        assert mine["frame"].to_list() == list(range(first, stop))


@pytest.mark.parametrize(
    "case",
    _with("expected_missing_neighbour_candidates"),
    ids=_ids(_with("expected_missing_neighbour_candidates")),
)
def test_missing_neighbour_counts(case: Case) -> None:
    _, _, outcomes = _run(case.name)
    for key, want in case.expected_missing_neighbour_candidates.items():
        seg, tid = case.pair(key)
        mine = outcomes.filter((pl.col("segment") == seg) & (pl.col("target_id") == tid))
        assert int((mine["n_missing_neighbours"] > 0).sum()) == want
    for (key, t), want in case.expected_missing_neighbours.items():
        assert _candidate(outcomes, case.pair(key), t)["n_missing_neighbours"] == want


@pytest.mark.parametrize("case", _with("expected_reasons"), ids=_ids(_with("expected_reasons")))
def test_rejection_reasons(case: Case) -> None:
    _, _, outcomes = _run(case.name)
    for (key, t), reason in case.expected_reasons.items():
        cand = _candidate(outcomes, case.pair(key), t)
        assert cand["reason"] == reason, (key, t)
        assert cand["is_sample"] == (reason is None)


def test_outcomes_and_samples_agree() -> None:
    for case in CASES:
        _, samples, outcomes = _run(case.name)
        kept = outcomes.filter(pl.col("is_sample"))
        assert kept["frame"].to_list() == samples["frame"].tolist()
        assert kept["target_id"].to_list() == samples["target_id"].tolist()


# ---------------------------------------------------------------------------------------------
# properties of build_samples on a case with neighbours, checked against the raw rows
# ---------------------------------------------------------------------------------------------


def _positions(tracks: pl.DataFrame) -> dict[tuple[str, int, int], tuple[float, float]]:
    return {
        (r["segment"], r["vehicle_id"], r["frame_id"]): (r["local_x"], r["local_y"])
        for r in tracks.select("segment", "vehicle_id", "frame_id", "local_x", "local_y").to_dicts()
    }


@pytest.mark.parametrize(
    "name", ["slot_ties_smaller_id_and_duplicates", "lanes_literal_ramp_neighbour"]
)
def test_relative_frame_properties(name: str) -> None:
    case = CASE_BY_NAME[name]
    _, s, _ = _run(name)
    n = len(s["frame"])
    assert n > 0
    assert s["hist"].shape == (n, 9, 16, 2) and s["hist"].dtype == np.float32
    assert s["fut"].shape == (n, 10, 2) and s["fut"].dtype == np.float32
    assert s["slot_ids"].dtype == np.int32 and s["slot_lane"].dtype == np.int8
    keys = list(zip(s["segment"], s["target_id"].tolist(), s["frame"].tolist(), strict=True))
    assert keys == sorted(keys)
    assert (s["slot_ids"][:, 0] == s["target_id"]).all()
    np.testing.assert_array_equal(s["hist_mask"], s["slot_ids"] != 0)
    # the target at t is the origin
    np.testing.assert_array_equal(s["hist"][:, 0, -1], np.zeros((n, 2), np.float32))
    # empty slots are zeros everywhere
    empty = s["slot_ids"] == 0
    assert empty.any() and not s["hist"][empty].any() and not s["slot_size"][empty].any()
    assert not s["slot_lane"][empty].any()
    pos = _positions(case.tracks)
    for i in range(n):
        seg, tid, t = s["segment"][i], int(s["target_id"][i]), int(s["frame"][i])
        ox, oy = pos[(seg, tid, t)]
        assert tuple(s["origin"][i]) == (ox, oy)
        for j, f in enumerate(range(t + 5, t + 51, 5)):
            x, y = pos[(seg, tid, f)]
            assert tuple(s["fut"][i, j]) == (np.float32(x - ox), np.float32(y - oy))
        for k in range(9):
            vid = int(s["slot_ids"][i, k])
            if vid == 0:
                continue
            for j, f in enumerate(range(t - 30, t + 1, 2)):
                x, y = pos[(seg, vid, f)]
                assert tuple(s["hist"][i, k, j]) == (np.float32(x - ox), np.float32(y - oy))


def test_relative_frame_subtracts_in_float64_then_casts_once() -> None:
    # local_y values that float32 cannot hold: float32(a - b) != float32(a) - float32(b)
    tracks = tracks_of(lane_changer(10, local_y=lambda f: 100.123456789 + 5.00123 * (f - 1000)))
    targets = select_targets(tracks, PARAMS)
    s = build_samples(tracks, targets, PARAMS)
    row = int(np.flatnonzero(s["frame"] == 1100)[0])
    a, b = 100.123456789 + 5.00123 * 100, 100.123456789 + 5.00123 * 150  # frames 1100, 1150
    once = np.float32(b - a)
    twice = np.float32(b) - np.float32(a)
    assert once != twice  # the values chosen make the two casts differ
    assert s["fut"][row, 9, 1] == once
    c = 100.123456789 + 5.00123 * 72  # frame 1072 = t - 28, the second history point
    assert np.float32(c - a) != np.float32(c) - np.float32(a)
    assert s["hist"][row, 0, 1, 1] == np.float32(c - a)


# ---------------------------------------------------------------------------------------------
# split
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("size", "n", "want"),
    [
        (0.25, 6, 2),  # 1.5 -> 2
        (0.25, 10, 3),  # 2.5 -> 3: half rounds up (Python's round() would give 2)
        (0.1, 7, 1),  # 0.7 -> 1
        (0.0, 100, 0),
        (0.5, 5, 3),  # a fraction is used as given, even >= 0.5: 2.5 -> 3
        (4, 10, 4),  # a count below half the samples
        (5, 10, 2),  # half or more: 10 * 10000 / 63176 = 1.58 -> 2
        (3, 5, 1),  # 5 * 0.1583 = 0.79 -> 1
        (10000, 63176, 10000),  # the paper
        (31588, 63176, 10000),  # exactly half: the paper's share, 10,000
        (10000, 400, 63),  # 400 * 0.15829 = 63.3 -> 63
    ],
)
def test_resolve_size(size: float, n: int, want: int) -> None:
    assert resolve_size(size, n, PARAMS.fallback_val_fraction) == want


def _fake_samples(n_targets: int = 12, frames: int = 15) -> dict[str, np.ndarray]:
    seg, tid, fr = [], [], []
    for s in ("us-101/0750am-0805am", "us-101/0805am-0820am"):
        for t in range(1, n_targets + 1):
            for f in range(1000, 1000 + frames * (t % 3 + 1)):  # 15, 30 or 45 samples
                seg.append(s)
                tid.append(t)
                fr.append(f)
    return {
        "segment": np.array(seg, dtype=object),
        "target_id": np.array(tid, dtype=np.int32),
        "frame": np.array(fr, dtype=np.int32),
    }


def _hex(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def test_random_split_takes_smallest_digests_then_test() -> None:
    s = _fake_samples()
    n = len(s["frame"])  # 2 * (4 * 15 + 4 * 30 + 4 * 45) = 720
    assert n == 720
    params = PARAMS.replace(val_size=100, test_size=0.05, seed=7)
    split = assign_split(s, params)
    digests = [
        _hex(f"7/{a}/{b}/{c}")
        for a, b, c in zip(s["segment"], s["target_id"], s["frame"], strict=True)
    ]

    def of(name: str) -> list[str]:
        return [d for d, x in zip(digests, split, strict=True) if x == name]

    assert (split == "val").sum() == 100
    assert (split == "test").sum() == 36  # 0.05 * 720 = 36
    assert max(of("val")) < min(of("test"))
    assert max(of("test")) < min(of("train"))
    assert (assign_split(s, params) == split).all()  # no hidden randomness
    assert (assign_split(s, params.replace(seed=8)) != split).any()


def test_vehicle_split_takes_whole_targets_in_digest_order() -> None:
    s = _fake_samples()
    params = PARAMS.replace(split="vehicle", val_size=100, test_size=50, seed=0)
    split = assign_split(s, params)
    by_target: dict[tuple[str, int], set[str]] = {}
    for seg, tid, name in zip(s["segment"], s["target_id"].tolist(), split, strict=True):
        by_target.setdefault((seg, tid), set()).add(name)
    assert all(len(v) == 1 for v in by_target.values())  # whole targets
    order = sorted(by_target, key=lambda k: _hex(f"0/{k[0]}/{k[1]}"))
    names = [next(iter(by_target[k])) for k in order]
    n_val = names.count("val")
    n_test = names.count("test")
    assert names == ["val"] * n_val + ["test"] * n_test + ["train"] * (len(names) - n_val - n_test)
    sizes = [int(((s["segment"] == k[0]) & (s["target_id"] == k[1])).sum()) for k in order]
    val = sum(sizes[:n_val])
    test = sum(sizes[n_val : n_val + n_test])
    assert val >= 100 and val - sizes[n_val - 1] < 100  # until at least N are in
    assert test >= 50 and test - sizes[n_val + n_test - 1] < 50


def test_split_of_the_paper_preset_falls_back_on_small_builds() -> None:
    s = _fake_samples()  # 720 samples: 10,000 is more than half -> 720 * 10000 / 63176 = 113.97
    split = assign_split(s, PARAMS)
    assert (split == "val").sum() == 114
    assert (split == "test").sum() == 0
