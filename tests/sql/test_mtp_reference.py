"""Checks the plain-Python MTP reference (docs/mtp.md) against the hand-made cases.

The expectations in tests/support/mtp_cases.py were worked out by hand from docs/mtp.md, so these
tests validate the reference itself before it is used to check the SQL build.
"""

from __future__ import annotations

import hashlib
from functools import cache

import numpy as np
import polars as pl
import pytest

from tests.support.mtp_cases import MTP, MTP_CASE_BY_NAME, MTP_CASES, MtpCase
from tests.support.reference.mtp_reference import (
    assign_mtp_split,
    build_mtp_samples,
    complete,
    mtp_edges,
    sample_edges,
)
from tests.support.reference.stp_reference import load_vehicles, round_half_up
from tests.support.stp_cases import lane_changer, span, track, tracks_of, y_std


@cache
def _run(name: str) -> dict[str, np.ndarray]:
    """The reference's samples of one case, computed once."""
    case = MTP_CASE_BY_NAME[name]
    return build_mtp_samples(case.tracks, case.params)


def _ids(cases: list[MtpCase]) -> list[str]:
    return [c.name for c in cases]


def _with(attr: str) -> list[MtpCase]:
    return [c for c in MTP_CASES if getattr(c, attr)]


def _row(case: MtpCase, samples: dict[str, np.ndarray], key) -> int:
    (seg, ego), t = case.pair(key[0]), key[1]
    hits = np.flatnonzero(
        (samples["segment"] == seg) & (samples["ego_id"] == ego) & (samples["frame"] == t)
    )
    assert len(hits) == 1, f"no sample {seg} ego {ego} t={t}"
    return int(hits[0])


PINNED = [c for c in MTP_CASES if c.expected_samples is not None]


@pytest.mark.parametrize("case", PINNED, ids=_ids(PINNED))
def test_sample_keys(case: MtpCase) -> None:
    s = _run(case.name)
    got = list(zip(s["segment"].tolist(), s["ego_id"].tolist(), s["frame"].tolist(), strict=True))
    want = [(*case.pair(ego), t) for ego, t in case.expected_samples]
    assert got == sorted(want)  # and already in (segment, ego_id, frame) order


@pytest.mark.parametrize("case", _with("expected_nodes"), ids=_ids(_with("expected_nodes")))
def test_node_ids(case: MtpCase) -> None:
    s = _run(case.name)
    for key, want in case.expected_nodes.items():
        assert len(want) == case.n_nodes
        assert tuple(s["node_ids"][_row(case, s, key)].tolist()) == want, key


@pytest.mark.parametrize("case", _with("expected_roles"), ids=_ids(_with("expected_roles")))
def test_node_roles(case: MtpCase) -> None:
    s = _run(case.name)
    for key, want in case.expected_roles.items():
        assert tuple(s["node_role"][_row(case, s, key)].tolist()) == want, key


@pytest.mark.parametrize(
    "case", _with("expected_node_slots"), ids=_ids(_with("expected_node_slots"))
)
def test_node_slots(case: MtpCase) -> None:
    s = _run(case.name)
    for key, want in case.expected_node_slots.items():
        got = tuple(tuple(r) for r in s["node_slots"][_row(case, s, key)].tolist())
        assert got == want, key


@pytest.mark.parametrize("case", _with("expected_edges"), ids=_ids(_with("expected_edges")))
def test_edges(case: MtpCase) -> None:
    s = _run(case.name)
    edges = mtp_edges(s["node_slots"], s["hist_mask"])
    for key, want in case.expected_edges.items():
        assert edges[_row(case, s, key)] == want, key


@pytest.mark.parametrize("case", _with("expected_counts"), ids=_ids(_with("expected_counts")))
def test_counts(case: MtpCase) -> None:
    s = _run(case.name)
    for key, want in case.expected_counts.items():
        i = _row(case, s, key)
        got = (int(s["n_targets"][i]), int(s["n_surrounding"][i]), int(s["surrounding_dropped"][i]))
        assert got == want, key


@pytest.mark.parametrize("case", _with("expected_values"), ids=_ids(_with("expected_values")))
def test_values(case: MtpCase) -> None:
    s = _run(case.name)
    for key, values in case.expected_values.items():
        i = _row(case, s, key)
        for (name, *index), want in values.items():
            if name == "fut" and index:
                index = [index[0] - 1, *index[1:]]  # target position 1..8 -> array index
            got = s[name][i][tuple(index)]
            np.testing.assert_array_equal(got, np.asarray(want), err_msg=f"{key} {name}{index}")


# ---------------------------------------------------------------------------------------------
# structure of every sample of every case, and values against the raw rows
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", MTP_CASES, ids=_ids(MTP_CASES))
def test_shapes_masks_and_roles_agree(case: MtpCase) -> None:
    s = _run(case.name)
    n, big_n, p, q = len(s["frame"]), case.n_nodes, 16, 10
    shapes = {
        "node_ids": ((n, big_n), np.int32),
        "node_role": ((n, big_n), np.int8),
        "hist": ((n, big_n, p, 2), np.float32),
        "hist_mask": ((n, big_n), np.bool_),
        "fut": ((n, 8, q, 2), np.float32),
        "fut_mask": ((n, 8), np.bool_),
        "node_slots": ((n, 9, 8), np.int8),
        "origin": ((n, 2), np.float64),
        "node_lane": ((n, big_n), np.int8),
        "node_size": ((n, big_n, 2), np.float32),
        "n_targets": ((n,), np.int8),
        "n_surrounding": ((n,), np.int8),
        "surrounding_dropped": ((n,), np.int16),
        "ego_id": ((n,), np.int32),
        "frame": ((n,), np.int32),
    }
    for name, (shape, dtype) in shapes.items():
        assert s[name].shape == shape and s[name].dtype == dtype, name
    present = s["node_ids"] != 0
    assert np.array_equal(s["hist_mask"], present)
    assert np.array_equal(s["node_role"] >= 0, present)
    assert np.all(s["node_role"][:, 0] == 0) and np.array_equal(s["node_ids"][:, 0], s["ego_id"])
    assert np.all(np.isin(s["node_role"][:, 1:9], (-1, 1)))
    assert np.all(np.isin(s["node_role"][:, 9:], (-1, 2)))
    assert np.array_equal(s["fut_mask"], s["node_role"][:, 1:9] == 1)
    assert np.array_equal(s["n_targets"], s["fut_mask"].sum(axis=1))
    assert np.all(s["n_targets"] >= case.params.mtp_min_targets)
    assert np.array_equal(s["n_surrounding"], (s["node_role"] == 2).sum(axis=1))
    # surrounding nodes are packed from position 9 on
    for i in range(n):
        k = int(s["n_surrounding"][i])
        assert np.all(present[i, 9 : 9 + k]) and not np.any(present[i, 9 + k :])
        ids = s["node_ids"][i][present[i]]
        assert len(set(ids.tolist())) == len(ids), "a vehicle is one node"
        # node_slots point at present nodes only; rows of empty target positions are -1
        ns = s["node_slots"][i]
        assert np.all(present[i][ns[ns >= 0]])
        for j in range(8):
            if not s["fut_mask"][i, j]:
                assert np.all(ns[1 + j] == -1)
    # empty nodes / positions hold zeros
    assert not np.any(s["hist"][~present]) and not np.any(s["node_size"][~present])
    assert not np.any(s["node_lane"][~present]) and not np.any(s["fut"][~s["fut_mask"]])


@pytest.mark.parametrize("case", MTP_CASES, ids=_ids(MTP_CASES))
def test_values_against_raw_rows(case: MtpCase) -> None:
    s = _run(case.name)
    pos = {
        (r["segment"], r["vehicle_id"], r["frame_id"]): (r["local_x"], r["local_y"])
        for r in case.tracks.iter_rows(named=True)
    }
    for i in range(0, len(s["frame"]), 7):  # every 7th sample keeps this quick
        seg, t = s["segment"][i], int(s["frame"][i])
        ox, oy = pos[(seg, int(s["ego_id"][i]), t)]
        assert tuple(s["origin"][i]) == (ox, oy)
        for k, vid in enumerate(s["node_ids"][i].tolist()):
            for step in (0, 7, 15):
                if vid:
                    x, y = pos[(seg, vid, t - 30 + 2 * step)]
                    want = np.array([x - ox, y - oy]).astype(np.float32)
                    assert np.array_equal(s["hist"][i, k, step], want)
            if 1 <= k <= 8 and s["fut_mask"][i, k - 1]:
                for step in (0, 9):
                    x, y = pos[(seg, vid, t + 5 + 5 * step)]
                    want = np.array([x - ox, y - oy]).astype(np.float32)
                    assert np.array_equal(s["fut"][i, k - 1, step], want)


@pytest.mark.parametrize("case", MTP_CASES, ids=_ids(MTP_CASES))
def test_edges_are_stars_without_duplicates(case: MtpCase) -> None:
    s = _run(case.name)
    for i, edges in enumerate(mtp_edges(s["node_slots"], s["hist_mask"])):
        assert len(edges) == len(set(edges))
        assert edges[0] == (0, 0)
        present = s["hist_mask"][i]
        for a, b in edges:
            assert present[a] and present[b]
            # every edge touches a centre: the ego or a present target
            assert a <= 8 or b <= 8
        centres = {c for c in range(9) if present[c]}
        assert {a for a, b in edges if a == b} == centres


def test_star_order_on_a_made_up_matrix() -> None:
    # centre 0 with slots -> nodes 2, 9, 2 (a repeated node), 0 (itself); target 2 with 9
    ns = np.full((9, 8), -1, dtype=np.int8)
    ns[0, :4] = (2, 9, 2, 0)
    ns[2, 3] = 9
    mask = np.zeros(12, dtype=bool)
    mask[[0, 2, 9]] = True
    # c 0, distinct [2, 9, 0]: 00, 20, 90, (00 dup), 02, 09, (00 dup);
    # c 2, [9]: 22, 92, 29
    assert sample_edges(ns, mask) == [
        (0, 0),
        (2, 0),
        (9, 0),
        (0, 2),
        (0, 9),
        (2, 2),
        (9, 2),
        (2, 9),
    ]


def test_complete_matches_has_frames_with_gaps() -> None:
    tracks = tracks_of(lane_changer(10, [*span(1000, 1100), *span(1111, 1210)]))
    v = load_vehicles(tracks)[(tracks["segment"][0], 10)]
    for first in range(995, 1215, 3):
        for length in (0, 1, 30, 80):
            assert complete(v, first, first + length) == v.has_frames(first, first + length)
    assert not complete(None, 1000, 1001)


def test_gap_in_ego_track_removes_ego_frames() -> None:
    # 10: frames 1000..1100 and 1111..1250 (gap 1101..1110), lane 2, preceding 20;
    # 20: frames 1000..1300, lane 2, y_std + 40. Ego frames of 10 need t - 30 .. t + 50 inside
    # one run: t + 50 <= 1100 (t <= 1050, from t >= 1030) or t - 30 >= 1111 (t >= 1141, to
    # t + 50 <= 1250: t <= 1200) -> 1030..1050 and 1141..1200.
    tracks = tracks_of(
        track(10, [*span(1000, 1100), *span(1111, 1250)], 18.0, y_std, 2, preceding=20),
        track(20, span(1000, 1300), 18.0, lambda f: y_std(f) + 40.0, 2),
    )
    s = build_mtp_samples(tracks, MTP)
    got = s["frame"][s["ego_id"] == 10].tolist()
    assert got == [*range(1030, 1051), *range(1141, 1201)]
    assert not np.any(s["ego_id"] == 20)  # 20's columns are 0 and lanes 1 / 3 are empty


def test_target_with_gap_is_not_a_target() -> None:
    # 10 (ego, 1000..1200) with preceding 20; 20 misses frame 1100 only. For t = 1050..1130
    # 20's t - 30 .. t + 50 holds 1100 -> not a target -> no sample; else a sample.
    tracks = tracks_of(
        track(10, span(1000, 1200), 18.0, y_std, 2, preceding=20),
        track(20, [f for f in span(1000, 1200) if f != 1100], 18.0, lambda f: y_std(f) + 40, 2),
    )
    s = build_mtp_samples(tracks, MTP)
    got = s["frame"][s["ego_id"] == 10].tolist()
    assert got == [*range(1030, 1050), *range(1131, 1151)]


# ---------------------------------------------------------------------------------------------
# split
# ---------------------------------------------------------------------------------------------


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


SPLIT_CASE = "scene_duplicate_no_future_own_slot_shared_and_historyless_surrounding"


def test_random_split_80_20_smallest_digests() -> None:
    s = _run(SPLIT_CASE)
    n = len(s["frame"])  # 4 * 121 + 21 + 81 = 586
    assert n == 586
    split = assign_mtp_split(s, MTP)  # val_size = 0.2 -> floor(0.2 * 586 + 0.5) = 117
    assert (split == "val").sum() == 117 and (split == "train").sum() == 469
    keys = [
        _digest(f"0/{seg}/{e}/{t}")
        for seg, e, t in zip(s["segment"], s["ego_id"], s["frame"], strict=True)
    ]
    cut = sorted(keys)[116]
    assert all((k <= cut) == (sp == "val") for k, sp in zip(keys, split, strict=True))
    other = assign_mtp_split(s, MTP.replace(seed=1))
    assert not np.array_equal(other, split)  # the seed is part of the key


def test_random_split_with_test_size() -> None:
    s = _run(SPLIT_CASE)
    split = assign_mtp_split(s, MTP.replace(val_size=0.1, test_size=0.1))
    # floor(58.6 + 0.5) = 59 each; test are the next 59 digests after validation
    assert (split == "val").sum() == 59 and (split == "test").sum() == 59
    keys = [
        _digest(f"0/{seg}/{e}/{t}")
        for seg, e, t in zip(s["segment"], s["ego_id"], s["frame"], strict=True)
    ]
    order = np.argsort(np.array(keys))
    assert set(split[order[:59]]) == {"val"} and set(split[order[59:118]]) == {"test"}


def test_vehicle_split_whole_egos() -> None:
    s = _run(SPLIT_CASE)
    split = assign_mtp_split(s, MTP.replace(split="vehicle"))
    per_ego: dict[int, set[str]] = {}
    for e, sp in zip(s["ego_id"].tolist(), split, strict=True):
        per_ego.setdefault(e, set()).add(sp)
    assert all(len(v) == 1 for v in per_ego.values()), "no ego in two splits"
    # egos in digest order until >= 117 samples: recompute by hand from the sample counts
    counts = {e: int((s["ego_id"] == e).sum()) for e in per_ego}
    seg = s["segment"][0]
    order = sorted(counts, key=lambda e: _digest(f"0/{seg}/{e}"))
    want_val, taken = set(), 0
    for e in order:
        if taken >= round_half_up(0.2 * len(split)):
            break
        want_val.add(e)
        taken += counts[e]
    assert {e for e, v in per_ego.items() if v == {"val"}} == want_val
    assert (split == "val").sum() == taken >= 117


def test_split_of_no_samples() -> None:
    s = _run("pair_min_targets_2_no_sample")
    assert len(assign_mtp_split(s, MTP)) == 0


# ---------------------------------------------------------------------------------------------
# random traffic: the rules re-checked on every sample, from the raw rows
# ---------------------------------------------------------------------------------------------


def _random_traffic(seed: int = 5, n_vehicles: int = 40) -> pl.DataFrame:
    """Vehicles in lanes 1-3 with random entries, speeds, one lane change and missing rows.

    preceding / following are the next vehicle ahead / behind in the same lane at each frame
    (as NGSIM defines them), so slots overlap, repeat and reach vehicles without futures.
    """
    rng = np.random.default_rng(seed)
    parts = []
    for vid in range(1, n_vehicles + 1):
        first = int(rng.integers(1000, 1200))
        frames = np.arange(first, first + int(rng.integers(60, 260)))
        frames = frames[rng.random(len(frames)) > 0.005]  # a few missing rows
        speed = float(rng.uniform(3.0, 6.0))
        lc = int(rng.integers(first, first + 300))
        a, b = int(rng.integers(1, 4)), int(rng.integers(1, 4))
        lane = np.where(frames <= lc, a, b)
        y = 20.0 + speed * (frames - first) + rng.uniform(0, 50)
        parts.append(track(vid, frames.tolist(), 12.0 * lane - 6.0, y.tolist(), lane.tolist()))
    df = pl.concat(parts).sort("frame_id", "lane_id", "local_y", "vehicle_id")
    group = ["frame_id", "lane_id"]
    return df.with_columns(
        preceding=pl.col("vehicle_id").shift(-1).over(group).fill_null(0),
        following=pl.col("vehicle_id").shift(1).over(group).fill_null(0),
    )


def test_rules_hold_on_random_traffic() -> None:
    tracks = _random_traffic()
    s = build_mtp_samples(tracks, MTP.replace(mtp_max_surrounding=6))
    assert len(s["frame"]) > 200 and s["surrounding_dropped"].sum() > 0
    frames: dict[int, set[int]] = {}
    for vid, f in zip(tracks["vehicle_id"].to_list(), tracks["frame_id"].to_list(), strict=True):
        frames.setdefault(vid, set()).add(f)

    def has(vid: int, a: int, b: int) -> bool:
        return all(f in frames[vid] for f in range(a, b + 1))

    for i in range(len(s["frame"])):
        t = int(s["frame"][i])
        ids, roles = s["node_ids"][i].tolist(), s["node_role"][i].tolist()
        for vid, role in zip(ids, roles, strict=True):
            if role in (0, 1):
                assert has(vid, t - 30, t + 50)
            elif role == 2:
                assert has(vid, t - 30, t)
    # and the other way round: every ego frame (paper step 1) whose slot 1 (preceding) is a
    # complete vehicle other than the ego has a target, so it IS a sample.
    keys = set(zip(s["ego_id"].tolist(), s["frame"].tolist(), strict=True))
    pre = {(r["vehicle_id"], r["frame_id"]): r["preceding"] for r in tracks.iter_rows(named=True)}
    for (vid, t), p in pre.items():
        if has(vid, t - 30, t + 50) and p and p != vid and has(p, t - 30, t + 50):
            assert (vid, t) in keys
