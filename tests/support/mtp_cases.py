"""Hand-made cases for the MTP rules of docs/mtp.md, expectations worked out by hand.

Each case is a tiny canonical ``tracks`` table (built with the STP case helpers) plus what
docs/mtp.md says must come out of it, with the arithmetic in comments. Both the reference
(``tests/support/reference/mtp_reference.py``) and the SQL build are checked against them.

Conventions (as in tests/support/stp_cases.py): a frame is 0.1 s; lanes 1, 2, 3, 4, 5 at
``local_x`` 6, 18, 30, 42, 54; most tracks run frames 1000..1200 at
``local_y = y_std(f) + offset`` with ``y_std(f) = 100 + 5 * (f - 1000)``, so distances between
vehicles are constant and every value is exact in float32. With the paper's 30 / 50 frames an
ego on such a track has ego frames 1030..1150 (t - 30 >= 1000, t + 50 <= 1200).

Keys: ``(ego, frame)`` where ``ego`` is a vehicle id of ``MtpCase.segment`` or a
``(segment, id)`` pair; ``MtpCase.pair`` turns either into a pair.
``expected_values`` keys: ``("hist", node, step)`` (node index 0..N-1, step 0..15: frame
t - 30 + 2 * step), ``("fut", position, step)`` (target POSITION 1..8, i.e. array index
position - 1; step 0..9: frame t + 5 + 5 * step), or ``(name,)`` for a whole per-sample row
(``origin``, ``fut_mask``, ``node_lane``, ...). Every table's rows are shuffled.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ngsim_pipeline.params import BuildParams
from tests.support.stp_cases import DEFAULT_SEGMENT, OTHER_SEGMENT, span, track, tracks_of, y_std

VehicleKey = int | tuple[str, int]
SampleKey = tuple[VehicleKey, int]

MTP = BuildParams(task="mtp", val_size=0.2)  # the paper-mtp preset
X = {1: 6.0, 2: 18.0, 3: 30.0, 4: 42.0, 5: 54.0}  # lane -> local_x


def lane_track(vid: int, lane: int, offset: float, frames=None, **columns: Any):
    """A vehicle driving in one lane at y_std(f) + offset."""
    frames = span(1000, 1200) if frames is None else frames
    return track(vid, frames, X[lane], lambda f: y_std(f) + offset, lane, **columns)


def pad(values: tuple, n: int, fill: int) -> tuple:
    """values followed by `fill` up to length n (to write N-long rows readably)."""
    return (*values, *([fill] * (n - len(values))))


NONE8 = (-1,) * 8  # a node_slots row with no node


def slots_rows(*rows: tuple[int, ...]) -> tuple[tuple[int, ...], ...]:
    """node_slots of one sample: the given rows (ego first), the rest all -1, 9 rows."""
    return (*rows, *([NONE8] * (9 - len(rows))))


def frames_of(ego: int, first: int, last: int, step: int = 1) -> tuple[tuple[int, int], ...]:
    """(ego, t) for t = first, first + step, .., last."""
    return tuple((ego, t) for t in range(first, last + 1, step))


@dataclass(frozen=True)
class MtpCase:
    """A tiny tracks table and its MTP samples, worked out by hand from docs/mtp.md."""

    name: str
    tracks: Any  # pl.DataFrame
    params: BuildParams
    # every sample (ego, frame), sorted by (segment, ego, frame); None = not pinned
    expected_samples: tuple[SampleKey, ...] | None
    # (ego, frame) -> the N node ids
    expected_nodes: dict[SampleKey, tuple[int, ...]] = field(default_factory=dict)
    # (ego, frame) -> the N roles (0 ego, 1 target, 2 surrounding, -1 empty)
    expected_roles: dict[SampleKey, tuple[int, ...]] = field(default_factory=dict)
    # (ego, frame) -> 9 rows of 8 node indices (-1 = none)
    expected_node_slots: dict[SampleKey, tuple[tuple[int, ...], ...]] = field(default_factory=dict)
    # (ego, frame) -> {("hist", node, step): (x, y), ("fut", position, step): (x, y), ...}
    expected_values: dict[SampleKey, dict[tuple, Any]] = field(default_factory=dict)
    # (ego, frame) -> the (source, target) edges in order
    expected_edges: dict[SampleKey, list[tuple[int, int]]] = field(default_factory=dict)
    # (ego, frame) -> (n_targets, n_surrounding, surrounding_dropped)
    expected_counts: dict[SampleKey, tuple[int, int, int]] = field(default_factory=dict)
    segment: str = DEFAULT_SEGMENT

    def pair(self, key: VehicleKey) -> tuple[str, int]:
        """(segment, vehicle_id) of a key written as an id or as a pair."""
        return key if isinstance(key, tuple) else (self.segment, key)

    @property
    def n_nodes(self) -> int:
        """N of this case's parameters."""
        return 9 + self.params.mtp_max_surrounding


MTP_CASES: list[MtpCase] = []

# --- a pair of vehicles: ego frames clipped by history / future, zero targets, default N ------
# 10: lane 2 (x 18), y_std, frames 1000..1200, preceding 20.
# 20: lane 2, y_std + 40, frames 1000..1300, following 10 up to frame 1200 (10's last), then 0.
# 50: lane 5 (x 54), y_std, frames 1000..1200: lanes 4 and 6 are empty and its columns are 0,
#     so it has no slot vehicle at all -> zero targets -> never a sample.
# Ego 10: ego frames 1030..1150 (t - 30 >= 1000, t + 50 <= 1200). Slots: 1 = 20, nobody in
#   lanes 1 / 3 -> (20, 0, 0, 0, 0, 0, 0, 0). 20 has 1000..1300 so t - 30 .. t + 50 is complete:
#   target at position 1 -> samples 1030..1150 (121).
# Ego 20: ego frames 1030..1250 (t + 50 <= 1300). Slot 2 = 10 for t <= 1200. 10 is a target
#   only when t + 50 <= 1200 (t <= 1150). t = 1151..1200: 10 has a row but no complete future
#   -> not a target -> zero targets -> no sample; t = 1201..1250: slot 2 = 0 -> no sample.
#   Samples 1030..1150.
# Default N = 1 + 8 + 24 = 33.
# Sample (10, 1030): origin (18, y_std(1030) = 250).
#   nodes: 0 = 10 (ego), 1 = 20 (target, slot 1); 20's slots: following 10 = the ego -> no
#   surrounding. node_slots: ego row (1, -1, ...); row of position 1 (20): slot 2 is the ego
#   -> (-1, 0, -1, ...).
#   edges: centre 0, slot nodes [1]: 0->0, 1->0, 0->1; centre 1, slot nodes [0]: 1->1, then
#   0->1 and 1->0 are duplicates -> [(0,0), (1,0), (0,1), (1,1)].
#   hist[0, 0] = frame 1000: (18 - 18, 100 - 250) = (0, -150); hist[0, 15] = (0, 0).
#   hist[1, 0] = 20 at 1000: (0, 140 - 250) = (0, -110); hist[1, 15] = (0, 290 - 250 = 40).
#   fut position 1, step 0 = 20 at 1035: (0, 275 + 40 - 250) = (0, 65);
#                   step 9 = 20 at 1080: (0, 500 + 40 - 250) = (0, 290).
#   empty node 2 and empty position 2: zeros.
# Sample (20, 1150): origin (18, y_std(1150) + 40 = 850 + 40 = 890). nodes 0 = 20, 2 = 10.
#   fut position 2, step 9 = 10 at 1200: (0, 1100 - 890) = (0, 210);
#   hist[2, 0] = 10 at 1120: (0, 700 - 890) = (0, -190).
#   node_slots: ego row (-1, 2, -1, ...); position 2 (10): slot 1 = 20 = ego -> (0, -1, ...).
#   edges: [(0,0), (2,0), (0,2), (2,2)].
_PAIR = tracks_of(
    lane_track(10, 2, 0.0, preceding=20),
    lane_track(20, 2, 40.0, span(1000, 1300), following=lambda f: 10 if f <= 1200 else 0),
    lane_track(50, 5, 0.0),
)
N33 = 33
MTP_CASES.append(
    MtpCase(
        name="pair_ego_frames_clipped_zero_targets_default_n",
        tracks=_PAIR,
        params=MTP,
        expected_samples=(*frames_of(10, 1030, 1150), *frames_of(20, 1030, 1150)),
        expected_nodes={
            (10, 1030): pad((10, 20), N33, 0),
            (20, 1150): pad((20, 0, 10), N33, 0),
        },
        expected_roles={
            (10, 1030): pad((0, 1), N33, -1),
            (20, 1150): pad((0, -1, 1), N33, -1),
        },
        expected_node_slots={
            (10, 1030): slots_rows(pad((1,), 8, -1), pad((-1, 0), 8, -1)),
            (20, 1150): slots_rows(pad((-1, 2), 8, -1), NONE8, pad((0,), 8, -1)),
        },
        expected_edges={
            (10, 1030): [(0, 0), (1, 0), (0, 1), (1, 1)],
            (20, 1150): [(0, 0), (2, 0), (0, 2), (2, 2)],
        },
        expected_counts={(10, 1030): (1, 0, 0), (20, 1150): (1, 0, 0)},
        expected_values={
            (10, 1030): {
                ("origin",): (18.0, 250.0),
                ("hist", 0, 0): (0.0, -150.0),
                ("hist", 0, 15): (0.0, 0.0),
                ("hist", 1, 0): (0.0, -110.0),
                ("hist", 1, 15): (0.0, 40.0),
                ("hist", 2, 0): (0.0, 0.0),
                ("fut", 1, 0): (0.0, 65.0),
                ("fut", 1, 9): (0.0, 290.0),
                ("fut", 2, 0): (0.0, 0.0),
                ("fut_mask",): (True, False, False, False, False, False, False, False),
                ("node_lane",): pad((2, 2), N33, 0),
                ("node_size", 0): (15.0, 6.0),
                ("node_size", 1): (15.0, 6.0),
                ("node_size", 2): (0.0, 0.0),
            },
            (20, 1150): {
                ("origin",): (18.0, 890.0),
                ("fut", 2, 9): (0.0, 210.0),
                ("hist", 2, 0): (0.0, -190.0),
                ("fut_mask",): (False, True, False, False, False, False, False, False),
            },
        },
    )
)

# --- the same pair, every 5th frame -----------------------------------------------------------
# mtp_frame_step = 5: ego frames t with t % 5 == 0: 1030, 1035, .., 1150 (25 per ego; 1030 and
# 1150 are multiples of 5) for both 10 and 20 (20's 1155..1250 have no target, as above).
MTP_CASES.append(
    MtpCase(
        name="pair_frame_step_5",
        tracks=_PAIR,
        params=MTP.replace(mtp_frame_step=5),
        expected_samples=(*frames_of(10, 1030, 1150, 5), *frames_of(20, 1030, 1150, 5)),
        expected_nodes={(10, 1035): pad((10, 20), N33, 0)},
    )
)

# --- frame step 7: ego frames need not start at the first complete frame -----------------------
# t % 7 == 0 within 1030..1150: 7 * 148 = 1036 is the first (7 * 147 = 1029 < 1030), 7 * 164 =
# 1148 the last (7 * 165 = 1155 > 1150): 1036, 1043, .., 1148 (17 per ego).
MTP_CASES.append(
    MtpCase(
        name="pair_frame_step_7",
        tracks=_PAIR,
        params=MTP.replace(mtp_frame_step=7),
        expected_samples=(*frames_of(10, 1036, 1148, 7), *frames_of(20, 1036, 1148, 7)),
    )
)

# --- the same pair needing 2 targets: no sample at all ---------------------------------------
# Every ego above has exactly one target -> mtp_min_targets = 2 leaves no sample.
MTP_CASES.append(
    MtpCase(
        name="pair_min_targets_2_no_sample",
        tracks=_PAIR,
        params=MTP.replace(mtp_min_targets=2),
        expected_samples=(),
    )
)

# --- a scene: duplicate slot, slot without future, the ego in its own slot, shared and
# --- history-less surrounding vehicles (mtp_max_surrounding = 4, N = 13) ---------------------
# Lane 2 (x 18):
#   10: y_std,      1000..1200, preceding 21, following 22 while f <= 1100 (22's last), then 0
#   21: y_std + 40, 1000..1200, preceding 23, following 10
#   22: y_std - 40, 1000..1100, preceding 10
#   23: y_std + 80, 1040..1200, following 21
# Lane 1 (x 6):  31: y_std + 10, 1000..1200, no columns
# Lane 3 (x 30): 41: y_std - 10, 1000..1200, preceding 21 (a data quirk: 21 is in lane 2)
# Nearest (constant offsets): in lane 1 there is only 31, in lane 3 only 41, in lane 2 from
#   31 (+10): 10 at distance 10 beats 21 (30), 22 (50), 23 (70); from 41 (-10): 10 (10) beats
#   22 (30), 21 (50), 23 (90).
# Slots 1-8 at t (while 22 has a row, t <= 1100):
#   10: (21, 22, 31, 41, 0, 0, 21, 0)   slot 7 = 41's preceding = 21 again (duplicate)
#   21: (23, 10, 31, 41, 0, 0, 21, 0)   slot 7 = 21 itself (41's preceding)
#   22: (10, 0, 31, 41, 0, 0, 21, 0)
#   31: (0, 0, 0, 10, 0, 0, 21, 22)     slot 4 = 10, slots 7, 8 = 10's columns
#   41: (21, 0, 10, 0, 21, 22, 0, 0)    slot 3 = 10, slots 5, 6 = 10's columns
#   23 (from 1040): (0, 21, 31, 41, 0, 0, 21, 0)
# For t > 1100: 10's following is 0 and 22 has no rows, so 22 becomes 0 in 10's, 31's and
#   41's slots.
#
# Ego 10 at t = 1050 (origin (18, 350)):
#   targets need 1020..1100: 21 yes (pos 1), 22 yes (pos 2: its last frame is 1100), 31 (pos 3),
#   41 (pos 4); slot 7 = 21 is a duplicate of slot 1 -> position 7 empty.
#   surrounding: walk pos 1 (21): 23 needs 1020..1050 but starts at 1040 -> no node (not
#   counted); 10, 31, 41, 21 are ego / targets. pos 2, 3, 4 add only ego / targets (22 is a
#   target). -> none.
#   nodes (10, 21, 22, 31, 41, 0, 0, 0, 0 | 0, 0, 0, 0).
#   node_slots: ego (1, 2, 3, 4, -1, -1, 1, -1)     slot 7 -> node of slot 1
#               21  (-1, 0, 3, 4, -1, -1, 1, -1)    23 is no node; slot 7 = 21 itself -> 1
#               22  (0, -1, 3, 4, -1, -1, 1, -1)
#               31  (-1, -1, -1, 0, -1, -1, 1, 2)
#               41  (1, -1, 0, -1, 1, 2, -1, -1)
#   edges: c 0, slot nodes [1, 2, 3, 4]: 00 10 20 30 40 01 02 03 04
#          c 1, [0, 3, 4, 1]: 11, (01 dup) 31 41 (11 dup), (10 dup) 13 14 (11 dup)
#          c 2, [0, 3, 4, 1]: 22, (02 dup) 32 42 12, (20 dup) 23 24 21
#          c 3, [0, 1, 2]: 33, all others dup;  c 4, [1, 0, 2]: 44, all others dup.
#   values: hist[1, 15] = 21 at 1050: (0, 40); hist[3, 15] = 31: (6 - 18, 10) = (-12, 10);
#     hist[4, 0] = 41 at 1020: (30 - 18, 200 - 10 - 350) = (12, -160);
#     fut pos 1 step 0 = 21 at 1055: (0, 375 + 40 - 350) = (0, 65);
#     fut pos 2 step 9 = 22 at 1100: (0, 600 - 40 - 350) = (0, 210);
#     fut pos 3 step 9 = 31 at 1100: (-12, 600 + 10 - 350) = (-12, 260); fut pos 7: zeros.
#     node_lane (2, 2, 2, 1, 3, 0, ..).
# Ego 10 at t = 1080 (origin (18, 500)):
#   22 has 1050..1080 but not 1081..1130 -> NOT a target (position 2 empty); 23 has 1050..1080.
#   targets: 21 (pos 1), 31 (pos 3), 41 (pos 4).
#   surrounding: pos 1 (21): 23 -> node 9; pos 3 (31): ..., 22 (slot 8) -> node 10; pos 4 (41):
#   22 again (slot 6) -> the same node 10 (shared by two targets, one node).
#   nodes (10, 21, 0, 31, 41, 0, 0, 0, 0 | 23, 22, 0, 0); counts (3, 2, 0).
#   node_slots: ego (1, 10, 3, 4, -1, -1, 1, -1)    slot 2 = 22 is a node (surrounding)
#               21  (9, 0, 3, 4, -1, -1, 1, -1)
#               pos 2 empty: all -1
#               31  (-1, -1, -1, 0, -1, -1, 1, 10)
#               41  (1, -1, 0, -1, 1, 10, -1, -1)
#   edges: c 0, [1, 10, 3, 4]: 00 10 10->0 30 40 01 0->10 03 04
#          c 1, [9, 0, 3, 4, 1]: 11 9->1 31 41 1->9 13 14 (rest dup)
#          c 3, [0, 1, 10]: 33 10->3 3->10;  c 4, [1, 0, 10]: 44 10->4 4->10
#   values: hist[10, 15] = 22 at 1080: (0, -40); hist[10, 0] = 22 at 1050: (0, 350 - 40 - 500)
#     = (0, -190); hist[9, 0] = 23 at 1050: (0, 350 + 80 - 500) = (0, -70).
# Ego 10 at t = 1120: slots (21, 0, 31, 41, 0, 0, 21, 0); 31's slot 8 and 41's slot 6 are 0.
#   targets 21, 31, 41; surrounding 23 (has 1090..1120) -> nodes (10, 21, 0, 31, 41, 0.. | 23).
# Ego 21 at t = 1050: slot 1 = 23 lacks 1020..1039 -> not a target; targets 10 (pos 2), 31
#   (pos 3), 41 (pos 4); slot 7 = 21 is the ego -> not a target, maps to node 0.
#   surrounding: pos 2 (10): 21 ego, 22 has 1020..1050 -> node 9; pos 3, 4 add nothing new.
#   nodes (21, 0, 10, 31, 41, 0, 0, 0, 0 | 22, 0, 0, 0);
#   node_slots ego row (-1, 2, 3, 4, -1, -1, 0, -1).
# Ego 21 at t = 1080: 23 has 1050..1130 -> target (pos 1); 10 (2), 31 (3), 41 (4).
#   surrounding: pos 1 (23): 21, 31, 41, 21 -> nothing; pos 2 (10): 22 -> node 9.
#   nodes (21, 23, 10, 31, 41, 0, 0, 0, 0 | 22, 0, 0, 0); ego row (1, 2, 3, 4, -1, -1, 0, -1).
# Samples (every ego has 10 or 21 as a complete target at every ego frame):
#   10, 21, 31, 41: 1030..1150; 22 (1000..1100): 1030..1050; 23 (1040..1200): 1070..1150.
_SCENE = tracks_of(
    lane_track(10, 2, 0.0, preceding=21, following=lambda f: 22 if f <= 1100 else 0),
    lane_track(21, 2, 40.0, preceding=23, following=10),
    lane_track(22, 2, -40.0, span(1000, 1100), preceding=10),
    lane_track(23, 2, 80.0, span(1040, 1200), following=21),
    lane_track(31, 1, 10.0),
    lane_track(41, 3, -10.0, preceding=21),
)
# fmt: off
_SCENE_EDGES = {
    (10, 1050): [
        (0, 0), (1, 0), (2, 0), (3, 0), (4, 0), (0, 1), (0, 2), (0, 3), (0, 4),  # centre 0
        (1, 1), (3, 1), (4, 1), (1, 3), (1, 4),  # centre 1 (21)
        (2, 2), (3, 2), (4, 2), (1, 2), (2, 3), (2, 4), (2, 1),  # centre 2 (22)
        (3, 3),  # centre 3 (31)
        (4, 4),  # centre 4 (41)
    ],
    (10, 1080): [
        (0, 0), (1, 0), (10, 0), (3, 0), (4, 0), (0, 1), (0, 10), (0, 3), (0, 4),
        (1, 1), (9, 1), (3, 1), (4, 1), (1, 9), (1, 3), (1, 4),
        (3, 3), (10, 3), (3, 10),
        (4, 4), (10, 4), (4, 10),
    ],
}
# fmt: on
N13 = 13
MTP_CASES.append(
    MtpCase(
        name="scene_duplicate_no_future_own_slot_shared_and_historyless_surrounding",
        tracks=_SCENE,
        params=MTP.replace(mtp_max_surrounding=4),
        expected_samples=(
            *frames_of(10, 1030, 1150),
            *frames_of(21, 1030, 1150),
            *frames_of(22, 1030, 1050),
            *frames_of(23, 1070, 1150),
            *frames_of(31, 1030, 1150),
            *frames_of(41, 1030, 1150),
        ),
        expected_nodes={
            (10, 1050): (10, 21, 22, 31, 41, 0, 0, 0, 0, 0, 0, 0, 0),
            (10, 1080): (10, 21, 0, 31, 41, 0, 0, 0, 0, 23, 22, 0, 0),
            (10, 1120): (10, 21, 0, 31, 41, 0, 0, 0, 0, 23, 0, 0, 0),
            (21, 1050): (21, 0, 10, 31, 41, 0, 0, 0, 0, 22, 0, 0, 0),
            (21, 1080): (21, 23, 10, 31, 41, 0, 0, 0, 0, 22, 0, 0, 0),
        },
        expected_roles={
            (10, 1050): (0, 1, 1, 1, 1, -1, -1, -1, -1, -1, -1, -1, -1),
            (10, 1080): (0, 1, -1, 1, 1, -1, -1, -1, -1, 2, 2, -1, -1),
            (21, 1050): (0, -1, 1, 1, 1, -1, -1, -1, -1, 2, -1, -1, -1),
        },
        expected_node_slots={
            (10, 1050): slots_rows(
                (1, 2, 3, 4, -1, -1, 1, -1),
                (-1, 0, 3, 4, -1, -1, 1, -1),
                (0, -1, 3, 4, -1, -1, 1, -1),
                (-1, -1, -1, 0, -1, -1, 1, 2),
                (1, -1, 0, -1, 1, 2, -1, -1),
            ),
            (10, 1080): slots_rows(
                (1, 10, 3, 4, -1, -1, 1, -1),
                (9, 0, 3, 4, -1, -1, 1, -1),
                NONE8,
                (-1, -1, -1, 0, -1, -1, 1, 10),
                (1, -1, 0, -1, 1, 10, -1, -1),
            ),
        },
        expected_edges=_SCENE_EDGES,
        expected_counts={
            (10, 1050): (4, 0, 0),
            (10, 1080): (3, 2, 0),
            (10, 1120): (3, 1, 0),
            (21, 1050): (3, 1, 0),
            (21, 1080): (4, 1, 0),
        },
        expected_values={
            (10, 1050): {
                ("origin",): (18.0, 350.0),
                ("hist", 1, 15): (0.0, 40.0),
                ("hist", 3, 15): (-12.0, 10.0),
                ("hist", 4, 0): (12.0, -160.0),
                ("fut", 1, 0): (0.0, 65.0),
                ("fut", 2, 9): (0.0, 210.0),
                ("fut", 3, 9): (-12.0, 260.0),
                ("fut", 7, 0): (0.0, 0.0),
                ("fut_mask",): (True, True, True, True, False, False, False, False),
                ("node_lane",): (2, 2, 2, 1, 3, 0, 0, 0, 0, 0, 0, 0, 0),
            },
            (10, 1080): {
                ("origin",): (18.0, 500.0),
                ("hist", 10, 15): (0.0, -40.0),
                ("hist", 10, 0): (0.0, -190.0),
                ("hist", 9, 0): (0.0, -70.0),
                ("fut", 2, 0): (0.0, 0.0),
                ("fut_mask",): (True, False, True, True, False, False, False, False),
                ("node_lane",): (2, 2, 0, 1, 3, 0, 0, 0, 0, 2, 2, 0, 0),
            },
            (21, 1050): {("node_slots", 0): (-1, 2, 3, 4, -1, -1, 0, -1)},
            (21, 1080): {("node_slots", 0): (1, 2, 3, 4, -1, -1, 0, -1)},
        },
    )
)

# --- the scene again, with a cap of 1: a dropped vehicle reached through two targets ----------
# Ego 10 at t = 1080 (see the scene): the walk meets 23 (from 21, kept: node 9), then 22 from
#   31 (slot 8) and 22 again from 41 (slot 6): the cap is full, 22 is dropped ONCE (distinct
#   vehicles are counted, not slot occurrences) -> counts (3, 1, 1). 22 is no node now, so the
#   ego's slot 2, 31's slot 8 and 41's slot 6 are -1.
MTP_CASES.append(
    MtpCase(
        name="scene_cap_1_dropped_vehicle_counted_once",
        tracks=_SCENE,
        params=MTP.replace(mtp_max_surrounding=1),
        expected_samples=MTP_CASES[-1].expected_samples,  # the cap never removes a sample
        expected_nodes={(10, 1080): (10, 21, 0, 31, 41, 0, 0, 0, 0, 23)},
        expected_node_slots={
            (10, 1080): slots_rows(
                (1, -1, 3, 4, -1, -1, 1, -1),
                (9, 0, 3, 4, -1, -1, 1, -1),
                NONE8,
                (-1, -1, -1, 0, -1, -1, 1, -1),
                (1, -1, 0, -1, 1, -1, -1, -1),
            )
        },
        expected_counts={(10, 1080): (3, 1, 1)},
    )
)

# --- the cap on surrounding vehicles ----------------------------------------------------------
# Lane 2 (x 18): 10 at y_std (preceding 21); 21 at +40 (preceding 22, following 10);
#                22 at +80 (following 21).
# Lane 1 (x 6):  32 at -10 (no columns); 31 at +40 (preceding 33, following 32);
#                33 at +100 (no columns).
# All frames 1000..1200. Nearest in lane 1: to 10 (0): 32 (10) < 31 (40) < 33 (100) -> 32;
#   to 21 (+40): 31 (0) < 32 (50) < 33 (60) -> 31; to 22 (+80): 33 (20) < 31 (40).
#   In lane 2: to 32 (-10): 10 (10); to 31 (+40): 21 (0); to 33 (+100): 22 (20). Lane 3 empty.
# Slots: 10: (21, 0, 32, 0, 0, 0, 0, 0)   32's own columns are 0
#        21: (22, 10, 31, 0, 33, 32, 0, 0) slots 5, 6 = 31's columns
#        32: (0, 0, 0, 10, 0, 0, 21, 0)   slot 4 = 10, slots 7, 8 = 10's columns
# Ego 10 at t = 1050 (origin (18, 350)): targets 21 (pos 1), 32 (pos 3), all complete.
#   Surrounding walk: pos 1 (21): 22, (10 ego), 31, 33, (32 target) -> 22, 31, 33 in that order;
#   pos 3 (32): 10, 21 -> nothing. All have full history.
#   cap 1 (N = 10): kept [22] -> node 9; 31 and 33 dropped -> surrounding_dropped = 2.
#     node_slots: ego (1, -1, 3, -1, -1, -1, -1, -1)
#                 21  (9, 0, -1, -1, -1, 3, -1, -1)   31, 33 were dropped -> no node
#                 pos 2 empty; 32 (-1, -1, -1, 0, -1, -1, 1, -1)
#     edges: c 0, [1, 3]: 00 10 30 01 03; c 1, [9, 0, 3]: 11 9->1 31 1->9 13 (01, 10 dup);
#            c 3, [0, 1]: 33 (the rest dup).
#     hist[9, 0] = 22 at 1020: (0, 200 + 80 - 350) = (0, -70); fut pos 3 step 9 = 32 at 1100:
#     (6 - 18, 600 - 10 - 350) = (-12, 240).
#   default cap (N = 33): nodes 9, 10, 11 = 22, 31, 33; nothing dropped; 21's row
#     (9, 0, 10, -1, 11, 3, -1, -1).
# Every vehicle has a complete target at every ego frame (22: 21; 31: 33, 32; 33: slot 4 =
#   22; 32: 10) -> all six egos have samples 1030..1150.
_CAP = tracks_of(
    lane_track(10, 2, 0.0, preceding=21),
    lane_track(21, 2, 40.0, preceding=22, following=10),
    lane_track(22, 2, 80.0, following=21),
    lane_track(32, 1, -10.0),
    lane_track(31, 1, 40.0, preceding=33, following=32),
    lane_track(33, 1, 100.0),
)
# fmt: off
_CAP1_EDGES = {
    (10, 1050): [
        (0, 0), (1, 0), (3, 0), (0, 1), (0, 3),  # centre 0
        (1, 1), (9, 1), (3, 1), (1, 9), (1, 3),  # centre 1 (21)
        (3, 3),  # centre 3 (32)
    ]
}
# fmt: on
_CAP_SAMPLES = tuple(s for vid in (10, 21, 22, 31, 32, 33) for s in frames_of(vid, 1030, 1150))
MTP_CASES.append(
    MtpCase(
        name="surrounding_cap_1",
        tracks=_CAP,
        params=MTP.replace(mtp_max_surrounding=1),
        expected_samples=_CAP_SAMPLES,
        expected_nodes={(10, 1050): (10, 21, 0, 32, 0, 0, 0, 0, 0, 22)},
        expected_roles={(10, 1050): (0, 1, -1, 1, -1, -1, -1, -1, -1, 2)},
        expected_node_slots={
            (10, 1050): slots_rows(
                (1, -1, 3, -1, -1, -1, -1, -1),
                (9, 0, -1, -1, -1, 3, -1, -1),
                NONE8,
                (-1, -1, -1, 0, -1, -1, 1, -1),
            )
        },
        expected_edges=_CAP1_EDGES,
        expected_counts={(10, 1050): (2, 1, 2)},
        expected_values={
            (10, 1050): {
                ("hist", 9, 0): (0.0, -70.0),
                ("fut", 3, 9): (-12.0, 240.0),
                ("hist_mask",): (True, True, False, True, False, False, False, False, False, True),
            }
        },
    )
)
MTP_CASES.append(
    MtpCase(
        name="surrounding_default_cap",
        tracks=_CAP,
        params=MTP,
        expected_samples=_CAP_SAMPLES,
        expected_nodes={(10, 1050): pad((10, 21, 0, 32, 0, 0, 0, 0, 0, 22, 31, 33), N33, 0)},
        expected_roles={(10, 1050): pad((0, 1, -1, 1, -1, -1, -1, -1, -1, 2, 2, 2), N33, -1)},
        expected_node_slots={
            (10, 1050): slots_rows(
                (1, -1, 3, -1, -1, -1, -1, -1),
                (9, 0, 10, -1, 11, 3, -1, -1),
                NONE8,
                (-1, -1, -1, 0, -1, -1, 1, -1),
            )
        },
        expected_counts={(10, 1050): (2, 3, 0)},
    )
)

# --- cap 0: only the ego and the targets ------------------------------------------------------
# The same tracks with mtp_max_surrounding = 0: N = 9; ego 10 at 1050 keeps nodes
#   (10, 21, 0, 32, 0, 0, 0, 0, 0); 22, 31, 33 are all dropped (3); 21's row (-1, 0, -1, -1,
#   -1, 3, -1, -1).
# Ego 31 (lane 1, +40) at 1050: preceding 33, following 32; lane 0 empty; lane 2 nearest to
#   +40: 21 (distance 0; 10 and 22 are 40 away); 21's columns 22, 10 -> slots
#   (33, 32, 0, 21, 0, 0, 22, 10): five targets at positions 1, 2, 4, 7, 8. Their slots hold
#   only each other and the ego (33: 22 in lane 2 at distance 20, 22's columns 0, 21;
#   22: 33 in lane 1 at distance 20 beats 31 at 40) -> nothing to drop: counts (5, 0, 0).
MTP_CASES.append(
    MtpCase(
        name="surrounding_cap_0",
        tracks=_CAP,
        params=MTP.replace(mtp_max_surrounding=0),
        expected_samples=_CAP_SAMPLES,
        expected_nodes={
            (10, 1050): (10, 21, 0, 32, 0, 0, 0, 0, 0),
            (31, 1050): (31, 33, 32, 0, 21, 0, 0, 22, 10),
        },
        expected_roles={(31, 1050): (0, 1, 1, -1, 1, -1, -1, 1, 1)},
        expected_node_slots={
            (10, 1050): slots_rows(
                (1, -1, 3, -1, -1, -1, -1, -1),
                (-1, 0, -1, -1, -1, 3, -1, -1),
                NONE8,
                (-1, -1, -1, 0, -1, -1, 1, -1),
            )
        },
        expected_counts={(10, 1050): (2, 0, 3), (31, 1050): (5, 0, 0)},
    )
)

# --- two segments with the same ids -----------------------------------------------------------
# Segment 0750: the pair 10 / 20 of the first case (without 50).
# Segment 0805: a vehicle 10 in lane 1 and a vehicle 30 in lane 3, both at y_std, no columns.
#   0805/10 (lane 1) looks at lanes 0 and 2 of 0805: empty -> no target -> no sample;
#   0805/30 (lane 3) looks at lanes 2 and 4 of 0805: empty -> no sample.
# Mixing segments would give 0750/10 a slot 3 (0805/10 in lane 1) and a slot 4 (0805/30).
# Kept apart: 0750's samples are those of the pair, nodes (10, 20, 0, ...).
MTP_CASES.append(
    MtpCase(
        name="segments_kept_apart",
        tracks=tracks_of(
            lane_track(10, 2, 0.0, preceding=20),
            lane_track(20, 2, 40.0, span(1000, 1300), following=lambda f: 10 if f <= 1200 else 0),
            lane_track(10, 1, 0.0, segment=OTHER_SEGMENT),
            lane_track(30, 3, 0.0, segment=OTHER_SEGMENT),
        ),
        params=MTP,
        expected_samples=(
            *(((DEFAULT_SEGMENT, 10), t) for t in range(1030, 1151)),
            *(((DEFAULT_SEGMENT, 20), t) for t in range(1030, 1151)),
        ),
        expected_nodes={((DEFAULT_SEGMENT, 10), 1100): pad((10, 20), N33, 0)},
    )
)

MTP_CASE_BY_NAME: dict[str, MtpCase] = {c.name: c for c in MTP_CASES}

__all__ = ["MTP", "MTP_CASES", "MTP_CASE_BY_NAME", "MtpCase", "lane_track", "pad", "slots_rows"]
