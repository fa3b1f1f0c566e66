"""Plain numpy/Python reference of the MTP rules (docs/selection.md §4 as chosen in docs/mtp.md).

Written from docs/mtp.md alone, independently of ``sql/``, so that the tests can check the
DuckDB build against it. The slot rules are STP's (docs/selection.md §3) and are imported from
``stp_reference``; everything MTP-specific is one small function per rule of docs/mtp.md.

Input: a polars DataFrame with the canonical ``tracks`` columns of docs/selection.md §1, unique on
``(segment, vehicle_id, frame_id)``, rows in any order. Parameters: ``BuildParams``
(``mtp_frame_step``, ``mtp_min_targets``, ``mtp_max_surrounding``, the history / future
frames and steps, the split fields). No target criteria T1-T5 apply: every vehicle may be an
ego.

Choices docs/mtp.md leaves open are marked ``# MTP-AMBIGUITY:``; each says the reading taken.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import polars as pl

from ngsim_pipeline.params import BuildParams
from tests.support.reference.stp_reference import (
    Vehicle,
    _sha,
    future_frames_of,
    history_frames_of,
    lane_index,
    load_vehicles,
    neighbour_slots,
    split_sizes,
)

N_TARGETS = 8  # target positions 1..8 = the ego's slots 1..8
N_CENTRES = 1 + N_TARGETS  # rows of node_slots: the ego, then target positions 1..8
FIRST_SURROUNDING = 1 + N_TARGETS  # node index of the first surrounding vehicle

ROLE_EGO, ROLE_TARGET, ROLE_SURROUNDING, ROLE_EMPTY = 0, 1, 2, -1


def n_nodes(params: BuildParams) -> int:
    """N = 1 ego + 8 target positions + mtp_max_surrounding (33 by default)."""
    return FIRST_SURROUNDING + params.mtp_max_surrounding


# ---------------------------------------------------------------------------------------------
# frame completeness
# ---------------------------------------------------------------------------------------------


def complete(v: Vehicle | None, first: int, last: int) -> bool:
    """True when the track has a row at every frame first .. last (inclusive).

    Same answer as ``Vehicle.has_frames`` in O(1): frames are unique and strictly increasing,
    so all of first .. last are present iff both ends are and the rows between them number
    exactly last - first + 1.
    """
    if v is None:
        return False
    a = v.row_of.get(first)
    b = v.row_of.get(last)
    return a is not None and b is not None and b - a == last - first


# ---------------------------------------------------------------------------------------------
# docs/mtp.md "Which frames are samples": one function per rule
# ---------------------------------------------------------------------------------------------


def is_ego_frame(v: Vehicle, t: int, params: BuildParams) -> bool:
    """Rule 1: t % mtp_frame_step == 0 and the vehicle has every frame t - 30 .. t + 50."""
    # MTP-AMBIGUITY: "%" on frame ids is taken as the mathematical (non-negative) remainder;
    # NGSIM frame ids are positive, so SQL's sign-of-dividend % gives the same answer.
    if t % params.mtp_frame_step != 0:
        return False
    return complete(v, t - params.history_frames, t + params.future_frames)


def ego_frames(v: Vehicle, params: BuildParams) -> list[int]:
    """Every frame t of the vehicle at which it may be an ego (ascending)."""
    return [t for t in v.frames.tolist() if is_ego_frame(v, t, params)]


def choose_targets(
    vehicles: dict, ego: Vehicle, ego_slots: list[int], t: int, params: BuildParams
) -> list[int]:
    """Rule 2: the vehicle id per target position 1..8 (0 = empty), from the ego's slots 1-8.

    A slot's vehicle is a target when it has every frame t - 30 .. t + 50; one vehicle in two
    slots is a target once, in its lowest slot (the later slot stays empty).
    """
    seg = ego.segment
    h, f = params.history_frames, params.future_frames
    out = [0] * N_TARGETS
    seen: set[int] = set()
    for k, vid in enumerate(ego_slots):
        if vid == 0 or vid in seen:
            continue  # empty, or a later slot of a vehicle already looked at
        seen.add(vid)
        # MTP-AMBIGUITY: the ego can sit in its own slots 5-8 (e.g. slot 3's preceding vehicle
        # is the ego). docs/mtp.md does not exclude it from the targets, but it already is
        # node 0 ("each vehicle is one node"), so the ego is never its own target; that
        # position stays empty (node_slots still maps the slot to node 0, see below).
        if vid == ego.vehicle_id:
            continue
        # Also a slot id with no row at t (the NGSIM fault) or no track at all fails here.
        if complete(vehicles.get((seg, vid)), t - h, t + f):
            out[k] = vid
    return out


def choose_surrounding(
    vehicles: dict,
    segment: str,
    target_slots: list[list[int] | None],
    taken: set[int],
    t: int,
    params: BuildParams,
) -> tuple[list[int], int]:
    """Rule 4: (kept surrounding ids in node order, number of distinct vehicles dropped).

    Walks each present target's slots 1-8 (target position 1..8, then slot 1..8); a vehicle
    is a candidate when it has every frame t - 30 .. t and is neither the ego nor a target
    (``taken``); the first appearance numbers it; the first mtp_max_surrounding are kept.
    """
    h = params.history_frames
    kept: list[int] = []
    dropped: set[int] = set()
    for slots in target_slots:
        if slots is None:
            continue  # empty target position
        for vid in slots:
            if vid == 0 or vid in taken or vid in dropped or vid in kept:
                continue
            if not complete(vehicles.get((segment, vid)), t - h, t):
                continue  # no complete 3 s history (or no row at t): not a node, not counted
            if len(kept) < params.mtp_max_surrounding:
                kept.append(vid)
            else:
                # MTP-AMBIGUITY: "the rest are counted": counted here as DISTINCT vehicles
                # beyond the cap that would otherwise qualify (history complete, not ego or
                # target), not as slot occurrences.
                dropped.add(vid)
    return kept, len(dropped)


def map_slots(slot_ids: list[int], node_of: dict[int, int]) -> list[int]:
    """One row of node_slots: the node index of each slot's vehicle, -1 if empty / no node."""
    # MTP-AMBIGUITY: "-1 where ... its vehicle is no node" is read literally for every centre,
    # the ego included: an ego slot whose vehicle is not a target (no complete future) but was
    # kept as a surrounding vehicle (through some target's slots) maps to that surrounding
    # node; an ego slot holding a later duplicate maps to the node of its first slot; a slot
    # holding the ego maps to 0; a target slot holding that very target maps to its own node.
    return [node_of.get(vid, -1) if vid != 0 else -1 for vid in slot_ids]


# ---------------------------------------------------------------------------------------------
# one sample, before its arrays are filled
# ---------------------------------------------------------------------------------------------


@dataclass
class MtpSample:
    """One (segment, ego, t) sample: node ids by position and the node_slots matrix."""

    segment: str
    ego_id: int
    frame: int
    node_ids: list[int]  # length N, 0 = empty
    node_role: list[int]
    node_slots: list[list[int]]  # 9 x 8
    n_targets: int
    n_surrounding: int
    surrounding_dropped: int


def evaluate_ego(
    vehicles: dict, slots_at: SlotCache, ego: Vehicle, t: int, params: BuildParams
) -> MtpSample | None:
    """The sample of one ego frame, or None when it has fewer than mtp_min_targets targets."""
    # MTP-AMBIGUITY: unlike STP, no slot vehicle can reject a sample: a slot vehicle without a
    # row at t or without history is simply no node (the docs name no rejection rule for it).
    seg = ego.segment
    ego_slots = slots_at(ego.vehicle_id, t)
    targets = choose_targets(vehicles, ego, ego_slots, t, params)
    n_targets = sum(1 for vid in targets if vid)
    if n_targets < params.mtp_min_targets:  # rule 3
        return None
    target_slots = [slots_at(vid, t) if vid else None for vid in targets]
    taken = {ego.vehicle_id, *(vid for vid in targets if vid)}
    kept, dropped = choose_surrounding(vehicles, seg, target_slots, taken, t, params)

    n = n_nodes(params)
    node_ids = [0] * n
    node_role = [ROLE_EMPTY] * n
    node_ids[0], node_role[0] = ego.vehicle_id, ROLE_EGO
    node_of = {ego.vehicle_id: 0}
    for j, vid in enumerate(targets):
        if vid:
            node_ids[1 + j], node_role[1 + j] = vid, ROLE_TARGET
            node_of[vid] = 1 + j
    for s, vid in enumerate(kept):
        node_ids[FIRST_SURROUNDING + s] = vid
        node_role[FIRST_SURROUNDING + s] = ROLE_SURROUNDING
        node_of[vid] = FIRST_SURROUNDING + s

    rows = [map_slots(ego_slots, node_of)]
    for slots in target_slots:
        rows.append([-1] * 8 if slots is None else map_slots(slots, node_of))
    return MtpSample(
        seg, ego.vehicle_id, t, node_ids, node_role, rows, n_targets, len(kept), dropped
    )


class SlotCache:
    """Slots 1-8 of any vehicle of one segment at t (STP's rules), computed once per (id, t)."""

    def __init__(self, vehicles: dict, segment: str) -> None:
        self.vehicles = vehicles
        self.segment = segment
        self.index = lane_index(vehicles, segment)
        self.cache: dict[tuple[int, int], list[int]] = {}

    def __call__(self, vid: int, t: int) -> list[int]:
        """The 8 slot ids (0 = empty) of vehicle vid, which has a row at t."""
        key = (vid, t)
        if key not in self.cache:
            v = self.vehicles[(self.segment, vid)]
            self.cache[key] = neighbour_slots(self.vehicles, self.index, v, t)[1:]
        return self.cache[key]


def mtp_sample_list(tracks: pl.DataFrame, params: BuildParams) -> tuple[list[MtpSample], dict]:
    """Every MTP sample in (segment, ego_id, frame) order, plus the vehicles."""
    # MTP-AMBIGUITY: "every row of a built segment": which segments are built (locations,
    # combined_locations) is decided before this step; every segment of `tracks` is built.
    vehicles = load_vehicles(tracks)
    out: list[MtpSample] = []
    for segment in sorted({seg for seg, _ in vehicles}):
        slots_at = SlotCache(vehicles, segment)
        egos = sorted(vid for seg, vid in vehicles if seg == segment)
        for vid in egos:
            ego = vehicles[(segment, vid)]
            for t in ego_frames(ego, params):
                sample = evaluate_ego(vehicles, slots_at, ego, t, params)
                if sample is not None:
                    out.append(sample)
    return out, vehicles


# ---------------------------------------------------------------------------------------------
# docs/mtp.md "Arrays"
# ---------------------------------------------------------------------------------------------


def _flat_rows(vehicles: dict) -> tuple[dict, dict[str, np.ndarray]]:
    """All vehicles' rows concatenated: (key -> first global row, column arrays)."""
    base: dict[tuple[str, int], int] = {}
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("x", "y", "lane", "len", "wid")}
    pos = 0
    for key, v in vehicles.items():
        base[key] = pos
        pos += len(v.frames)
        parts["x"].append(v.local_x)
        parts["y"].append(v.local_y)
        parts["lane"].append(v.lane)
        parts["len"].append(v.v_length)
        parts["wid"].append(v.v_width)
    cols = {k: np.concatenate(p) if p else np.zeros(0) for k, p in parts.items()}
    return base, cols


def build_mtp_samples(tracks: pl.DataFrame, params: BuildParams) -> dict[str, np.ndarray]:
    """The MTP samples as arrays, rows sorted by (segment, ego_id, frame).

    Keys (N = 1 + 8 + mtp_max_surrounding, P = history_points, F = future_points):
    segment (object str), ego_id, frame (int32), node_ids (n,N) int32, node_role (n,N) int8,
    hist (n,N,P,2) float32, hist_mask (n,N) bool, fut (n,8,F,2) float32, fut_mask (n,8) bool,
    node_slots (n,9,8) int8, origin (n,2) float64, node_lane (n,N) int8, node_size (n,N,2)
    float32, n_targets (n,) int8, n_surrounding (n,) int8, surrounding_dropped (n,) int16.
    Zeros where a node or target position is empty.
    """
    samples, vehicles = mtp_sample_list(tracks, params)
    n, big_n = len(samples), n_nodes(params)
    p, q = params.history_points, params.future_points
    t_hist = history_frames_of(0, params)  # frame offsets -30, -28, .., 0
    t_fut = future_frames_of(0, params)  # +5, +10, .., +50
    assert len(t_hist) == p and len(t_fut) == q

    base, cols = _flat_rows(vehicles)
    # the global row at t of every node (-1 = empty); a node's rows t - 30 .. t (+ 50 for
    # targets) are contiguous in its track (checked by `complete`), so row(t + d) = row(t) + d.
    g = np.full((n, big_n), -1, dtype=np.int64)
    for i, s in enumerate(samples):
        for k, vid in enumerate(s.node_ids):
            if vid:
                v = vehicles[(s.segment, vid)]
                g[i, k] = base[(s.segment, vid)] + v.row_of[s.frame]
    present = g >= 0
    ego_row = g[:, 0] if n else np.zeros(0, dtype=np.int64)

    out: dict[str, np.ndarray] = {
        "segment": np.array([s.segment for s in samples], dtype=object),
        "ego_id": np.array([s.ego_id for s in samples], dtype=np.int32),
        "frame": np.array([s.frame for s in samples], dtype=np.int32),
        "node_ids": np.array([s.node_ids for s in samples], dtype=np.int32).reshape(n, big_n),
        "node_role": np.array([s.node_role for s in samples], dtype=np.int8).reshape(n, big_n),
        "hist": np.zeros((n, big_n, p, 2), dtype=np.float32),
        "hist_mask": present,
        "fut": np.zeros((n, N_TARGETS, q, 2), dtype=np.float32),
        "fut_mask": present[:, 1:FIRST_SURROUNDING].copy(),
        "node_slots": np.array([s.node_slots for s in samples], dtype=np.int8).reshape(
            n, N_CENTRES, 8
        ),
        "origin": np.stack([cols["x"][ego_row], cols["y"][ego_row]], axis=1)
        if n
        else np.zeros((0, 2)),
        "node_lane": np.zeros((n, big_n), dtype=np.int8),
        "node_size": np.zeros((n, big_n, 2), dtype=np.float32),
        "n_targets": np.array([s.n_targets for s in samples], dtype=np.int8),
        "n_surrounding": np.array([s.n_surrounding for s in samples], dtype=np.int8),
        "surrounding_dropped": np.array([s.surrounding_dropped for s in samples], dtype=np.int16),
    }
    out["origin"] = out["origin"].astype(np.float64)
    gs = np.where(present, g, 0)
    last_row = max(len(cols["x"]) - 1, 0)
    # MTP-AMBIGUITY: node_lane and node_size are read from the node's row at t (as STP's
    # slot_lane / slot_size).
    out["node_lane"][present] = cols["lane"][gs][present]
    out["node_size"][..., 0][present] = cols["len"][gs][present]
    out["node_size"][..., 1][present] = cols["wid"][gs][present]

    # MTP-AMBIGUITY: docs/mtp.md says "zeros where empty" for fut only; hist, node_lane and
    # node_size of empty nodes are zeros too (node_lane / node_size say 0 = empty).
    chunk = 4096  # bounded float64 temporaries
    for lo in range(0, n, chunk):
        hi = min(n, lo + chunk)
        ox = out["origin"][lo:hi, 0][:, None, None]
        oy = out["origin"][lo:hi, 1][:, None, None]
        m = present[lo:hi]
        # empty nodes read row 0's neighbourhood (clipped), then are zeroed by the mask
        rows = np.clip(gs[lo:hi, :, None] + np.asarray(t_hist)[None, None, :], 0, last_row)
        # subtract in float64, cast to float32 once; empty nodes stay zero
        hx = np.where(m[:, :, None], cols["x"][rows] - ox, 0.0)
        hy = np.where(m[:, :, None], cols["y"][rows] - oy, 0.0)
        out["hist"][lo:hi] = np.stack([hx, hy], axis=-1).astype(np.float32)
        mt = m[:, 1:FIRST_SURROUNDING]
        rows = gs[lo:hi, 1:FIRST_SURROUNDING, None] + np.asarray(t_fut)[None, None, :]
        rows = np.clip(rows, 0, last_row)
        fx = np.where(mt[:, :, None], cols["x"][rows] - ox, 0.0)
        fy = np.where(mt[:, :, None], cols["y"][rows] - oy, 0.0)
        out["fut"][lo:hi] = np.stack([fx, fy], axis=-1).astype(np.float32)
    return out


# ---------------------------------------------------------------------------------------------
# docs/mtp.md "Graph"
# ---------------------------------------------------------------------------------------------


def sample_edges(node_slots: np.ndarray, hist_mask: np.ndarray) -> list[tuple[int, int]]:
    """(source, target) edges of one sample: a star per centre, duplicates dropped (first kept).

    Centres: the ego (node 0), then each present target position 1..8. For a centre c and
    its distinct slot nodes i in slot order: c -> c, then every i -> c, then every c -> i.
    """
    edges: list[tuple[int, int]] = []
    seen: set[tuple[int, int]] = set()

    def add(edge: tuple[int, int]) -> None:
        if edge not in seen:
            seen.add(edge)
            edges.append(edge)

    for c in range(N_CENTRES):
        if not hist_mask[c]:
            continue  # an empty target position is no centre
        distinct: list[int] = []
        for i in node_slots[c].tolist():
            if i >= 0 and i not in distinct:
                distinct.append(i)
        # MTP-AMBIGUITY: a centre among its own slot nodes (the ego in its own slot 7, say)
        # gives c -> c again, which is a duplicate and dropped like any other.
        add((c, c))
        for i in distinct:
            add((i, c))
        for i in distinct:
            add((c, i))
    return edges


def mtp_edges(node_slots: np.ndarray, hist_mask: np.ndarray) -> list[list[tuple[int, int]]]:
    """Per sample, its (source, target) edge list per docs/mtp.md "Graph"."""
    return [sample_edges(node_slots[i], hist_mask[i]) for i in range(len(node_slots))]


# ---------------------------------------------------------------------------------------------
# docs/mtp.md "Split"
# ---------------------------------------------------------------------------------------------


def assign_mtp_split(samples: dict[str, np.ndarray], params: BuildParams) -> np.ndarray:
    """'train' / 'val' / 'test' per sample: STP's split with the ego in place of the target."""
    segs = [str(s) for s in samples["segment"]]
    egos = [int(x) for x in samples["ego_id"]]
    frames = [int(x) for x in samples["frame"]]
    n = len(segs)
    n_val, n_test = split_sizes(n, params)  # same size rules (and fallback) as STP
    split = np.array(["train"] * n, dtype=object)
    seed = params.seed
    if params.split == "random":
        # the samples in ascending order of their hex digest
        order = sorted(range(n), key=lambda i: (_sha(f"{seed}/{segs[i]}/{egos[i]}/{frames[i]}"), i))
        for i in order[:n_val]:
            split[i] = "val"
        for i in order[n_val : n_val + n_test]:
            split[i] = "test"
        return split
    # vehicle: whole egos in ascending order of their digest until >= the size is in
    members: dict[tuple[str, int], list[int]] = {}
    for i in range(n):
        members.setdefault((segs[i], egos[i]), []).append(i)
    order_e = sorted(members, key=lambda k: (_sha(f"{seed}/{k[0]}/{k[1]}"), k))
    pos = 0
    for name, wanted in (("val", n_val), ("test", n_test)):
        taken = 0
        while taken < wanted and pos < len(order_e):
            for i in members[order_e[pos]]:
                split[i] = name
            taken += len(members[order_e[pos]])
            pos += 1
    return split


__all__ = [
    "N_CENTRES",
    "N_TARGETS",
    "assign_mtp_split",
    "build_mtp_samples",
    "complete",
    "mtp_edges",
    "mtp_sample_list",
    "n_nodes",
    "sample_edges",
]
