"""The road's state during a run: every vehicle's position and manoeuvre, and who occupies what.

A vehicle that is changing lanes (or drives so close to a lane border that its body is over it)
occupies both lanes, so followers in either lane see it and no two vehicles ever overlap in a
lane, whatever lane id its lateral position gives it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ngsim_pipeline.synth.drivers import DT, Drivers
from ngsim_pipeline.synth.geometry import Site

ENTRY_Y = -900.0  # main-road vehicles enter far upstream so lanes settle before the camera
KEY = 1.0e5  # sort key = lane * KEY + Local_Y
FREE_GAP = 1.0e9  # gap value meaning "no leader"


@dataclass
class RoadState:
    """Per-vehicle state (one entry per planned vehicle) and the entry queues; updated in place."""

    y: np.ndarray
    v: np.ndarray
    acc: np.ndarray
    lane: np.ndarray  # the sim lane a vehicle is in (or heading for, during a change)
    lane_from: np.ndarray  # the lane it comes from; equal to `lane` when not changing
    lc_step: np.ndarray  # steps into the current lane change
    lc_dur: np.ndarray  # steps a lane change takes
    cooldown: np.ndarray  # no lane-change decision before this step
    wander: np.ndarray  # lateral wander (ft)
    spawn_step: np.ndarray  # -1 until on the road
    first_frame: np.ndarray  # -1 until recorded, -2 when it entered too late to be
    took_offramp: np.ndarray
    relax: np.ndarray  # time-gap factor, short after a cut-in
    is_exit: np.ndarray  # still heading for the off-ramp
    off_lo: np.ndarray  # per sim lane: the offsets a vehicle may keep from its centre line
    off_hi: np.ndarray
    entry_y: np.ndarray  # per vehicle: where it enters
    queues: list[np.ndarray]  # per entry lane: its vehicles in arrival order
    next_arrival: np.ndarray  # per entry lane: index into its queue
    active: np.ndarray  # the vehicles on the road

    @classmethod
    def empty(cls, site: Site, drivers: Drivers, rng: np.random.Generator) -> RoadState:
        """The road before the first vehicle enters."""
        n = drivers.n
        nl = site.ramp_lane  # sim lanes 1..nl
        lane = drivers.lane0.copy()
        lc_dur = rng.integers(40, 61, n)  # 4-6 s manoeuvres
        wander = rng.normal(0.0, 1.0, n) * drivers.wander_sd
        # Never outward at the right edge of the main road, nor anywhere on the ramp lane.
        off_lo = np.full(nl + 1, -7.0)
        off_hi = np.full(nl + 1, 7.0)
        off_lo[1] = -3.0
        off_hi[site.main_lanes] = 3.0
        off_lo[site.ramp_lane], off_hi[site.ramp_lane] = -3.0, 3.0
        return cls(
            y=np.zeros(n),
            v=np.zeros(n),
            acc=np.zeros(n),
            lane=lane,
            lane_from=lane.copy(),
            lc_step=np.zeros(n, dtype=np.int64),
            lc_dur=lc_dur,
            cooldown=np.zeros(n, dtype=np.int64),
            wander=wander,
            spawn_step=np.full(n, -1, dtype=np.int64),
            first_frame=np.full(n, -1, dtype=np.int64),
            took_offramp=np.zeros(n, dtype=bool),
            relax=np.ones(n),
            is_exit=drivers.is_exit.copy(),
            off_lo=off_lo,
            off_hi=off_hi,
            entry_y=np.where(drivers.is_ramp, site.ramp_entry_y, ENTRY_Y),
            queues=[np.flatnonzero(drivers.lane0 == k) for k in range(nl + 1)],
            next_arrival=np.zeros(nl + 1, dtype=np.int64),
            active=np.zeros(0, dtype=np.int64),
        )


@dataclass(frozen=True)
class Occupancy:
    """One entry per (vehicle, lane it covers) at the start of a step, sorted by lane and y."""

    e_veh: np.ndarray
    e_lane: np.ndarray
    e_prim: np.ndarray  # the vehicle's own lane (not a second one it covers)
    e_soft: np.ndarray  # a signalling vehicle: followers yield, but it is no hard leader
    key: np.ndarray  # lane * KEY + y, ascending
    has_lead: np.ndarray  # per entry: a hard leader ahead in the same lane
    lead: np.ndarray
    gap: np.ndarray
    dv: np.ndarray
    lc_on: np.ndarray  # per active vehicle: changing lanes
    age: np.ndarray  # per active vehicle: seconds on the road


def offset(drivers: Drivers, wander: np.ndarray, v: np.ndarray, ids, age) -> np.ndarray:
    """Offset from the lane centre: drivers keep nearer the centre when traffic is slow."""
    drift = drivers.drift[ids]
    hug = drivers.bias[ids] * np.clip(v[ids] / 30.0, 0.3, 1.0)
    drifted = drivers.bias[ids] + np.clip(drift * age, -3.5, 3.5)
    return np.where(drift != 0.0, drifted, hug) + wander[ids]


def occupancy(site: Site, drivers: Drivers, s: RoadState, step: int) -> Occupancy:
    """Who covers which lane, and each entry's hard leader, gap and closing speed."""
    active, y, v, lane, lane_from = s.active, s.y, s.v, s.lane, s.lane_from
    length = drivers.length
    ramp_lane = site.ramp_lane
    age = (step - s.spawn_step[active]) * DT
    off = np.clip(offset(drivers, s.wander, v, active, age), -7.0, 7.0)
    lc_on = lane_from[active] != lane[active]
    near = np.abs(off) > 4.0
    nb = lane[active] + np.sign(off).astype(np.int64)
    nb_ok = near & ~lc_on & (nb >= 1) & (nb <= site.main_lanes) & (lane[active] <= site.main_lanes)
    # A through vehicle waiting to leave the ramp / aux lane "signals": drivers behind it in
    # the next lane see it as a soft leader and yield a little (zipper merging).
    signal = (
        ~lc_on
        & (lane[active] == ramp_lane)
        & ~s.is_exit[active]
        & (y[active] > site.merge_y + 0.6 * (site.lane_end_y - site.merge_y))
        & (y[active] < site.lane_end_y)
    )
    second = np.where(
        lc_on, lane_from[active], np.where(nb_ok, nb, np.where(signal, site.main_lanes, 0))
    )
    two = second > 0
    e_veh = np.concatenate([active, active[two]])
    e_lane = np.concatenate([lane[active], second[two]])
    e_prim = np.concatenate([np.ones(active.size, bool), np.zeros(two.sum(), bool)])
    e_soft = np.concatenate([np.zeros(active.size, bool), signal[two]])
    key = e_lane * KEY + y[e_veh]
    order = np.argsort(key, kind="stable")
    e_veh, e_lane, e_prim, key = e_veh[order], e_lane[order], e_prim[order], key[order]
    e_soft = e_soft[order]
    m = e_veh.size
    # Hard leader: the next entry ahead in the lane that is not a soft (signalling) one.
    pos = np.arange(m)
    nxt = np.where(~e_soft, pos, m)
    nxt = np.minimum.accumulate(nxt[::-1])[::-1]
    nxt_hard = np.r_[nxt[1:], m] if m else nxt
    has_lead = nxt_hard < m
    has_lead[has_lead] = e_lane[nxt_hard[has_lead]] == e_lane[has_lead]
    lead = np.where(has_lead, e_veh[np.minimum(nxt_hard, max(m - 1, 0))], 0)
    gap = np.where(has_lead, y[lead] - length[lead] - y[e_veh], FREE_GAP)
    dv = np.where(has_lead, v[e_veh] - v[lead], 0.0)
    return Occupancy(e_veh, e_lane, e_prim, e_soft, key, has_lead, lead, gap, dv, lc_on, age)


def neighbours(occ: Occupancy, tl, yq, me) -> tuple[np.ndarray, np.ndarray]:
    """Leader and follower of vehicles ``me`` in lane ``tl`` at position ``yq`` (-1 when none).

    The sort keys are from the start of the step; a vehicle's own entry in ``tl`` (a second
    lane it covers) is skipped whichever side of ``yq`` it now falls.
    """
    key, e_lane, e_veh = occ.key, occ.e_lane, occ.e_veh
    m = key.size
    q = tl * KEY + yq
    r = np.searchsorted(key, q, side="right")
    r = np.where((r < m) & (e_veh[np.minimum(r, m - 1)] == me), r + 1, r)
    left = np.searchsorted(key, q, side="left") - 1
    left = np.where((left >= 0) & (e_veh[np.maximum(left, 0)] == me), left - 1, left)
    r_ok = (r < m) & (e_lane[np.minimum(r, m - 1)] == tl)
    l_ok = (left >= 0) & (e_lane[np.maximum(left, 0)] == tl)
    lead = np.where(r_ok, e_veh[np.minimum(r, m - 1)], -1)
    foll = np.where(l_ok, e_veh[np.maximum(left, 0)], -1)
    return lead, foll
