"""Vectorised microsimulation: IDM car following, MOBIL lane changes, ramps, 0.1 s steps.

One Python loop over time steps; every step updates all vehicles on the road at once. A
vehicle that is changing lanes (or drives so close to a lane border that its body is over it)
occupies both lanes, so followers in either lane see it and no two vehicles ever overlap in a
lane, whatever lane id its lateral position gives it.

Congestion comes from a downstream bottleneck (an oscillating speed limit past the study area,
which sends stop-and-go waves upstream) and from the US-101 weave (on-ramp merges, exits).
Forced merges use relaxed time gaps (a cut-in shortens the gap, which then recovers) and
drivers in the target lane yield a little to a vehicle waiting at the end of its lane.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ngsim_pipeline.synth.geometry import Site

DT = 0.1  # s, NGSIM's frame period
# Simulated before frame 0 so the road is full and the queue built when recording starts:
# 10 min for a full recording, less (never under 2.5 min) for the short ones tests use.
WARMUP_STEPS = 6000
MIN_WARMUP_STEPS = 1500
OVERRUN_STEPS = 0  # steps recorded past the nominal end (tracks are cut there)
MIN_GAP_FT = 2.0  # hard floor on bumper-to-bumper gaps (IDM keeps them far larger)
DECIDE_EVERY = 10  # lane-change decisions once per second per vehicle
ENTRY_Y = -900.0  # main-road vehicles enter far upstream so lanes settle before the camera
KEY = 1.0e5  # sort key = lane * KEY + Local_Y
FREE_GAP = 1.0e9  # gap value meaning "no leader"
YIELD_DECEL = 4.0  # ft/s², the most a driver brakes to let a merging vehicle in
TIME_GAP_S = 1.1  # median IDM time gap (s)
LC_THRESHOLD = 9.5  # ft/s², median MOBIL threshold of a discretionary change (calibrated so
# that about 6 % of a 15-minute US-101 recording passes the paper's target criteria)
LC_COOLDOWN_STEPS = (60, 250)  # pause after a change before the next decision (steps)
RELAX_MIN = 0.35  # time-gap factor right after a cut-in ...
RELAX_TAU_S = 12.0  # ... recovering with this time constant (s)


@dataclass(frozen=True)
class Trace:
    """Noise-free recorded states, one entry per (vehicle, frame) inside the study area."""

    veh: np.ndarray  # int64 index into the per-vehicle arrays
    frame: np.ndarray  # int64 frame id (0 = first recorded step)
    y: np.ndarray
    x: np.ndarray
    v: np.ndarray
    a: np.ndarray
    length: np.ndarray  # per vehicle (ft)
    width: np.ndarray  # per vehicle (ft)
    v_class: np.ndarray  # per vehicle (1 motorcycle, 2 auto, 3 truck)
    spawn_step: np.ndarray  # per vehicle, -1 when never on the road
    is_ramp: np.ndarray  # per vehicle: entered from the on-ramp
    is_exit: np.ndarray  # per vehicle: left by the off-ramp
    frames: int  # nominal recording length in frames


def _idm(v, v0, gap, dv, t_hw, a_max, b_comf, s0):
    """IDM acceleration (ft/s²); ``gap`` >= FREE_GAP means no leader."""
    s_star = s0 + np.maximum(0.0, v * t_hw + v * dv / (2.0 * np.sqrt(a_max * b_comf)))
    free = 1.0 - (v / v0) ** 4
    inter = (s_star / np.maximum(gap, 0.1)) ** 2
    inter = np.where(gap >= FREE_GAP, 0.0, inter)
    return a_max * (free - inter)


def _quintic(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile 0 -> 1 with zero speed and acceleration at both ends."""
    tau = np.clip(tau, 0.0, 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def _draw_vehicles(site: Site, rng: np.random.Generator, total_steps: int) -> dict:
    """Arrival times, entry lanes and driver / vehicle parameters of every planned vehicle."""
    horizon = total_steps * DT
    lanes, times = [], []
    rates = list(site.lane_demand_vph) + [site.ramp_demand_vph]
    for lane, rate in enumerate(rates, start=1):
        # Poisson arrivals with a slow demand swing (traffic builds up and eases).
        n = int(rate / 3600.0 * horizon * 1.6) + 20
        gaps = rng.exponential(3600.0 / rate, size=n)
        t = np.cumsum(gaps)
        t = t[t < horizon]
        lanes.append(np.full(t.size, lane, dtype=np.int64))
        times.append(t)
    lane = np.concatenate(lanes)
    t_arr = np.concatenate(times)
    order = np.lexsort((lane, t_arr))
    lane, t_arr = lane[order], t_arr[order]
    n = lane.size
    u = rng.random(n)
    v_class = np.where(u < 0.012, 1, np.where(u < 0.045, 3, 2)).astype(np.int64)
    length = np.clip(rng.normal(15.0, 1.4, n), 12.0, 19.5)
    width = np.clip(rng.normal(6.2, 0.35, n), 5.4, 7.4)
    moto = v_class == 1
    length[moto] = rng.uniform(6.0, 7.6, moto.sum())
    width[moto] = rng.uniform(2.6, 3.6, moto.sum())
    truck = v_class == 3
    length[truck] = rng.uniform(26.0, 72.0, truck.sum())
    width[truck] = rng.uniform(7.8, 8.5, truck.sum())
    # Driver parameters in feet and seconds (Treiber's IDM, congested-freeway values).
    v0 = np.clip(rng.normal(92.0, 9.0, n), 65.0, 120.0)
    t_hw = np.clip(rng.lognormal(np.log(TIME_GAP_S), 0.22, n), 0.9, 2.6)
    a_max = np.clip(rng.normal(3.6, 0.6, n), 2.2, 5.5)
    b_comf = np.clip(rng.normal(6.5, 1.0, n), 4.5, 9.0)
    s0 = np.clip(rng.normal(7.0, 1.2, n), 4.5, 10.0)
    v0[truck] *= 0.85
    t_hw[truck] *= 1.25
    a_max[truck] *= 0.6
    # Lane-change style: threshold (ft/s²) and politeness; some drivers hardly ever change.
    lc_threshold = rng.lognormal(np.log(LC_THRESHOLD * site.lc_threshold_scale), 0.6, n)
    lc_threshold[truck] *= 2.0
    politeness = rng.uniform(0.0, 0.4, n)
    is_ramp = lane == site.ramp_lane
    is_exit = np.zeros(n, dtype=bool)
    if site.has_aux:
        # Off-ramp users come mostly from the right lanes and from the on-ramp (weaving).
        share = np.where(lane >= site.main_lanes - 1, 2.0, np.where(lane >= 3, 0.5, 0.15))
        is_exit = rng.random(n) < site.exit_share * share
        is_exit[is_ramp] = rng.random(is_ramp.sum()) < 0.18
    # Lateral style: offset from the lane centre (ft); a few drivers hug a lane border.
    bias = rng.normal(0.0, 0.8, n)
    hugger = rng.random(n) < 0.035
    bias[hugger] = rng.choice([-1.0, 1.0], hugger.sum()) * rng.uniform(4.6, 5.7, hugger.sum())
    wander_sd = np.where(hugger, rng.uniform(0.3, 0.6, n), rng.uniform(0.15, 0.45, n))
    # A few drift slowly across a lane border once: a lane id change without a manoeuvre.
    drift = np.zeros(n)
    drifter = ~hugger & (rng.random(n) < 0.05)
    sign = rng.choice([-1.0, 1.0], drifter.sum())
    bias[drifter] = sign * rng.uniform(3.5, 4.5, drifter.sum())
    drift[drifter] = sign * rng.uniform(0.02, 0.05, drifter.sum())
    wander_sd[drifter] = 0.05
    return {
        "t_arr": t_arr,
        "lane0": lane,
        "v_class": v_class,
        "length": length,
        "width": width,
        "v0": v0,
        "t_hw": t_hw,
        "a_max": a_max,
        "b_comf": b_comf,
        "s0": s0,
        "lc_threshold": lc_threshold,
        "politeness": politeness,
        "is_ramp": is_ramp,
        "is_exit": is_exit,
        "bias": bias,
        "drift": drift,
        "wander_sd": wander_sd,
        "phase": rng.integers(0, DECIDE_EVERY, n),
    }


def run_traffic(
    site: Site,
    minutes: float,
    rng: np.random.Generator,
    progress: Callable[[int, int], None] | None = None,
) -> Trace:
    """Simulate ``minutes`` of recorded traffic (plus warm-up and overrun) on ``site``."""
    frames = int(round(minutes * 600))
    warmup = int(np.clip(frames * 2 // 3, MIN_WARMUP_STEPS, WARMUP_STEPS))
    max_steps = warmup + frames + OVERRUN_STEPS
    p = _draw_vehicles(site, rng, warmup + frames + 10)
    n = p["t_arr"].size
    length, v0, t_hw = p["length"], p["v0"], p["t_hw"]
    a_max, b_comf, s0 = p["a_max"], p["b_comf"], p["s0"]
    is_exit = p["is_exit"].copy()
    exit_wish = p["is_exit"]
    ramp_lane = site.ramp_lane
    nl = ramp_lane  # sim lanes 1..nl

    # Per-vehicle state.
    y = np.zeros(n)
    v = np.zeros(n)
    acc = np.zeros(n)
    lane = p["lane0"].copy()
    lane_from = lane.copy()
    lc_step = np.zeros(n, dtype=np.int64)
    lc_dur = rng.integers(40, 61, n)  # 4-6 s manoeuvres
    cooldown = np.zeros(n, dtype=np.int64)
    wander = rng.normal(0.0, 1.0, n) * p["wander_sd"]
    spawn_step = np.full(n, -1, dtype=np.int64)
    first_frame = np.full(n, -1, dtype=np.int64)
    took_offramp = np.zeros(n, dtype=bool)
    relax = np.ones(n)
    # Offsets a vehicle may keep from its centre line in each sim lane: never outward at the
    # right edge of the main road, nor anywhere on the ramp lane.
    off_lo = np.full(nl + 1, -7.0)
    off_hi = np.full(nl + 1, 7.0)
    off_lo[1] = -3.0
    off_hi[site.main_lanes] = 3.0
    off_lo[ramp_lane], off_hi[ramp_lane] = -3.0, 3.0

    entry_y = np.where(p["is_ramp"], site.ramp_entry_y, ENTRY_Y)
    next_arrival = np.zeros(nl + 1, dtype=np.int64)  # per entry lane: index into its queue
    queues = [np.flatnonzero(p["lane0"] == k) for k in range(nl + 1)]
    active = np.zeros(0, dtype=np.int64)
    phi = np.exp(-DT / 8.0)  # lateral wander: Ornstein-Uhlenbeck, 8 s time constant
    rec: list[tuple[np.ndarray, ...]] = []
    end_frame = frames

    for step in range(max_steps):
        t = step * DT
        frame = step - warmup
        if progress is not None and step % 200 == 0:
            progress(step, max_steps)

        # ---------- occupancy: one entry per vehicle and lane it covers
        age = (step - spawn_step[active]) * DT
        off = np.clip(_offset(p, wander, v, active, age), -7.0, 7.0)
        lc_on = lane_from[active] != lane[active]
        near = np.abs(off) > 4.0
        nb = lane[active] + np.sign(off).astype(np.int64)
        nb_ok = (
            near & ~lc_on & (nb >= 1) & (nb <= site.main_lanes) & (lane[active] <= site.main_lanes)
        )
        # A through vehicle waiting to leave the ramp / aux lane "signals": drivers behind it in
        # the next lane see it as a soft leader and yield a little (zipper merging).
        signal = (
            ~lc_on
            & (lane[active] == ramp_lane)
            & ~is_exit[active]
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

        # Desired speed: the downstream bottleneck's oscillating limit makes stop-and-go waves.
        vb = site.bottleneck_speed_fps + site.bottleneck_amp_fps * np.sin(
            2 * np.pi * t / site.bottleneck_period_s
        )
        vb = max(vb, 6.0)
        ev = e_veh
        v0_eff = np.where(y[ev] > site.bottleneck_y, np.minimum(v0[ev], vb), v0[ev])
        t_ev = t_hw[ev] * relax[ev]
        a_e = _idm(v[ev], v0_eff, gap, dv, t_ev, a_max[ev], b_comf[ev], s0[ev])
        # Yield to a signalling vehicle just ahead, but never brake hard for it.
        soft_next = np.zeros(m, bool)
        if m > 1:
            soft_next[:-1] = e_soft[1:] & (e_lane[1:] == e_lane[:-1])
        if soft_next.any():
            sl = np.where(soft_next, np.roll(e_veh, -1), 0)
            g_s = y[sl] - length[sl] - y[ev]
            a_s = _idm(v[ev], v0_eff, g_s, v[ev] - v[sl], t_ev, a_max[ev], b_comf[ev], s0[ev])
            # Too close already to make room: the driver carries on.
            a_s = np.where(soft_next & (g_s > 6.0), np.maximum(a_s, -YIELD_DECEL), np.inf)
            a_e = np.minimum(a_e, a_s)
        a_e = np.where(e_soft, np.maximum(a_e, -YIELD_DECEL), a_e)
        # Lane end: through vehicles must leave the aux lane / the I-80 ramp before lane_end_y.
        must_leave = e_prim & (e_lane == ramp_lane) & ~is_exit[ev] & (y[ev] < site.lane_end_y)
        if must_leave.any():
            g_end = site.lane_end_y - y[ev]
            a_end = _idm(v[ev], v0_eff, g_end, v[ev], t_ev, a_max[ev], b_comf[ev], s0[ev])
            a_e = np.where(must_leave, np.minimum(a_e, a_end), a_e)
        acc_new = np.full(n, np.inf)
        np.minimum.at(acc_new, ev, a_e)
        a_act = np.clip(acc_new[active], -28.0, a_max[active])

        # ---------- longitudinal update (ballistic), then the hard no-overlap floor
        va = v[active]
        v_new = np.maximum(va + a_act * DT, 0.0)
        y_new = y.copy()
        y_new[active] = y[active] + 0.5 * (va + v_new) * DT
        bound = np.where(has_lead & ~e_soft, y_new[lead] - length[lead] - MIN_GAP_FT, np.inf)
        cap = np.full(n, np.inf)
        np.minimum.at(cap, ev, bound)
        capped = y_new[active] > cap[active]
        if capped.any():
            ids = active[capped]
            y_new[ids] = np.maximum(y[ids], cap[ids])
            v_new[capped] = np.minimum(v_new[capped], np.maximum(0.0, (y_new[ids] - y[ids]) / DT))
        acc[active] = (v_new - va) / DT
        v[active] = v_new
        y[active] = y_new[active]

        # ---------- lateral: wander, lane-change progress
        wander[active] = wander[active] * phi + p["wander_sd"][active] * np.sqrt(
            1 - phi * phi
        ) * rng.standard_normal(active.size)
        lc_step[active[lc_on]] += 1
        done = active[lc_on & (lc_step[active] >= lc_dur[active])]
        lane_from[done] = lane[done]
        cooldown[done] = step + rng.integers(*LC_COOLDOWN_STEPS, done.size)
        # Cut-ins relax the time gap for a while (drivers accept a short gap, then fall back).
        relax[active] += (1.0 - relax[active]) * (DT / RELAX_TAU_S)

        # ---------- lane-change decisions (MOBIL), once a second per vehicle
        cand = active[
            (lane_from[active] == lane[active])
            & ((step + p["phase"][active]) % DECIDE_EVERY == 0)
            & (cooldown[active] <= step)
            & (y[active] > ENTRY_Y + 50.0)
        ]
        if cand.size:
            _decide(
                site,
                p,
                cand,
                y,
                v,
                acc,
                lane,
                lane_from,
                lc_step,
                is_exit,
                e_veh,
                e_lane,
                key,
                rng,
                vb,
                relax,
            )
        # Exits: vehicles that missed the off-ramp carry on as through traffic.
        if site.has_aux:
            missed = active[
                is_exit[active] & (y[active] > site.diverge_y) & (lane[active] != ramp_lane)
            ]
            is_exit[missed] = False
            took_offramp[active[is_exit[active] & (y[active] > site.diverge_y)]] = True

        # ---------- record
        if frame >= 0:
            x = _lateral(
                site, active, y, v, lane, lane_from, lc_step, lc_dur, p, wander, age, off_lo, off_hi
            )
            inside = (y[active] >= 0.0) & (y[active] <= site.record_length_ft)
            if site.has_aux:
                inside &= ~((lane[active] == ramp_lane) & (y[active] > site.offramp_end_y))
            fresh = inside & (first_frame[active] < 0)
            first_frame[active[fresh & (frame <= end_frame)]] = frame
            first_frame[active[fresh & (frame > end_frame)]] = -2  # entered too late: not recorded
            keep = inside & (first_frame[active] >= 0)
            ids = active[keep]
            if ids.size:
                rec.append((ids, np.full(ids.size, frame), y[ids], x[keep], v[ids], acc[ids]))

        # ---------- leave and enter
        gone = y[active] > site.sim_end_y
        if site.has_aux:
            gone |= (lane[active] == ramp_lane) & (y[active] > site.offramp_end_y + 50.0)
        active = active[~gone]
        active = _insert(
            site,
            p,
            step,
            t,
            active,
            y,
            v,
            lane,
            lane_from,
            entry_y,
            queues,
            next_arrival,
            e_veh,
            e_lane,
            key,
            spawn_step,
        )

    if progress is not None:
        progress(max_steps, max_steps)
    if rec:
        cols = [np.concatenate(c) for c in zip(*rec, strict=True)]
    else:
        cols = [np.zeros(0, np.int64), np.zeros(0, np.int64)] + [np.zeros(0)] * 4
    return Trace(
        veh=cols[0].astype(np.int64),
        frame=cols[1].astype(np.int64),
        y=cols[2],
        x=cols[3],
        v=cols[4],
        a=cols[5],
        length=length,
        width=p["width"],
        v_class=p["v_class"],
        spawn_step=spawn_step,
        is_ramp=p["is_ramp"],
        is_exit=took_offramp & exit_wish,
        frames=frames,
    )


def _offset(p, wander, v, ids, age):
    """Offset from the lane centre: drivers keep nearer the centre when traffic is slow."""
    drift = p["drift"][ids]
    hug = p["bias"][ids] * np.clip(v[ids] / 30.0, 0.3, 1.0)
    drifted = p["bias"][ids] + np.clip(drift * age, -3.5, 3.5)
    return np.where(drift != 0.0, drifted, hug) + wander[ids]


def _lateral(site, ids, y, v, lane, lane_from, lc_step, lc_dur, p, wander, age, off_lo, off_hi):
    """True Local_X of vehicles ``ids``: centre line + personal offset, blended during changes."""
    yy = y[ids]
    lt, lf = lane[ids], lane_from[ids]
    off = _offset(p, wander, v, ids, age)
    s = np.where(lt != lf, _quintic(lc_step[ids] / lc_dur[ids]), 1.0)
    o_from = np.clip(off, off_lo[lf], off_hi[lf])
    o_to = np.clip(off, off_lo[lt], off_hi[lt])
    return (1 - s) * (site.centre(lf, yy) + o_from) + s * (site.centre(lt, yy) + o_to)


def _neighbours(key, e_lane, e_veh, tl, yq, me):
    """Leader and follower of vehicles ``me`` in lane ``tl`` at position ``yq`` (-1 when none).

    The sort keys are from the start of the step; a vehicle's own entry in ``tl`` (a second
    lane it covers) is skipped whichever side of ``yq`` it now falls.
    """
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


def _decide(
    site,
    p,
    cand,
    y,
    v,
    acc,
    lane,
    lane_from,
    lc_step,
    is_exit,
    e_veh,
    e_lane,
    key,
    rng,
    vb,
    relax,
):
    """MOBIL with mandatory biases for ramps and exits; starts the chosen manoeuvres."""
    length, v0, t_hw = p["length"], p["v0"], p["t_hw"]
    a_max, b_comf, s0 = p["a_max"], p["b_comf"], p["s0"]
    ramp_lane, main = site.ramp_lane, site.main_lanes
    yc, vc, lc_ = y[cand], v[cand], lane[cand]
    v0c = np.where(yc > site.bottleneck_y, np.minimum(v0[cand], vb), v0[cand])

    def idm_of(f, vf, gap, vl, t_factor):
        v0f = np.where(y[f] > site.bottleneck_y, np.minimum(v0[f], vb), v0[f])
        return _idm(vf, v0f, gap, vf - vl, t_hw[f] * t_factor, a_max[f], b_comf[f], s0[f])

    # Own lane: current leader and follower of the candidate's primary entry.
    cur_lead, cur_foll = _neighbours(key, e_lane, e_veh, lc_, yc, cand)
    lead_y = np.where(cur_lead >= 0, y[cur_lead] - length[np.maximum(cur_lead, 0)], np.inf)
    lead_v = np.where(cur_lead >= 0, v[np.maximum(cur_lead, 0)], 0.0)
    of = np.maximum(cur_foll, 0)
    has_o = cur_foll >= 0
    a_o = np.where(has_o, acc[of], 0.0)
    gap_o_new = np.where(np.isfinite(lead_y), lead_y - y[of], FREE_GAP)
    at_o = np.where(has_o, idm_of(of, v[of], gap_o_new, lead_v, relax[of]), 0.0)
    a_c = acc[cand]

    best = np.full(cand.size, -np.inf)
    best_lane = np.zeros(cand.size, dtype=np.int64)
    best_foll = np.full(cand.size, -1, dtype=np.int64)
    exiting = is_exit[cand]
    for d in (-1, 1):
        tl = lc_ + d
        ok = (tl >= 1) & (tl <= ramp_lane)
        # Between the last main lane and the ramp lane only inside the merge/weave zone.
        edge = ((lc_ == main) & (tl == ramp_lane)) | ((lc_ == ramp_lane) & (tl == main))
        zone_hi = site.diverge_y - 20.0 if site.has_aux else site.lane_end_y
        ok &= ~edge | ((yc >= site.merge_y) & (yc <= zone_hi))
        if site.has_aux:
            # Through traffic only uses the aux lane where it has room to leave it again.
            ok &= ~((tl == ramp_lane) & ~exiting & (yc > site.lane_end_y - 350.0))
        else:
            ok &= ~((lc_ == main) & (tl == ramp_lane))  # nobody moves onto the I-80 ramp
        tl_c = np.clip(tl, 1, ramp_lane)
        nlead, nfoll = _neighbours(key, e_lane, e_veh, tl_c, yc, cand)
        nl_ = np.maximum(nlead, 0)
        nf_ = np.maximum(nfoll, 0)
        gap_f = np.where(nlead >= 0, y[nl_] - length[nl_] - yc, FREE_GAP)
        gap_b = np.where(nfoll >= 0, yc - length[cand] - y[nf_], FREE_GAP)
        # Mandatory incentives (ft/s²): ramp vehicles merge left, exiters head right.
        bias = np.zeros(cand.size)
        urgency = np.clip((yc - site.merge_y) / max(site.lane_end_y - site.merge_y, 1.0), 0, 1)
        on_ramp_lane = (lc_ == ramp_lane) & ~exiting
        bias += np.where(on_ramp_lane & (d == -1), 2.0 + 10.0 * urgency, 0.0)
        if site.has_aux:
            ex_urg = np.clip((yc - 100.0) / (site.diverge_y - 100.0), 0, 1)
            bias += np.where(exiting, d * (1.0 + 9.0 * ex_urg), 0.0)
            bias += np.where((tl_c == ramp_lane) & ~exiting, -0.8, 0.0)
        mandatory = bias > 1.0
        # A forced merge is judged with relaxed (short) time gaps on both sides.
        t_c = np.where(mandatory, RELAX_MIN, relax[cand])
        vl = np.where(nlead >= 0, v[nl_], 0.0)
        at_c = _idm(vc, v0c, gap_f, vc - vl, t_hw[cand] * t_c, a_max[cand], b_comf[cand], s0[cand])
        if site.has_aux:
            # Through vehicles moving into the aux lane see its end as an obstacle.
            into_aux = (tl_c == ramp_lane) & ~exiting
            g_end = np.where(into_aux, site.lane_end_y - yc, FREE_GAP)
            a_end = _idm(vc, v0c, g_end, vc, t_hw[cand] * t_c, a_max[cand], b_comf[cand], s0[cand])
            at_c = np.minimum(at_c, a_end)
        a_n = np.where(nfoll >= 0, acc[nf_], 0.0)
        t_n = np.where(mandatory, RELAX_MIN, relax[nf_])
        at_n = np.where(nfoll >= 0, idm_of(nf_, v[nf_], gap_b, vc, t_n), 0.0)
        b_safe = np.where(mandatory, 12.0, 7.0)
        gain = at_c - a_c + p["politeness"][cand] * (at_n - a_n + at_o - a_o) + bias
        gain += rng.normal(0.0, 0.3, cand.size)  # a driver's mood at this moment
        s_min = np.where(mandatory, 3.0, 8.0)
        safe = (at_n >= -b_safe) & (at_c >= -b_safe) & (gap_f > s_min) & (gap_b > s_min)
        want = (
            ok & safe & (gain > np.where(mandatory, 0.5, p["lc_threshold"][cand])) & (gain > best)
        )
        best = np.where(want, gain, best)
        best_lane = np.where(want, tl_c, best_lane)
        best_foll = np.where(want, nfoll, best_foll)
    go = best_lane > 0
    if go.any():
        ids = cand[go]
        lane_from[ids] = lane[ids]
        lane[ids] = best_lane[go]
        lc_step[ids] = 0
        relax[ids] = RELAX_MIN
        f = best_foll[go]
        f = f[f >= 0]
        relax[f] = np.minimum(relax[f], RELAX_MIN)


def _insert(
    site,
    p,
    step,
    t,
    active,
    y,
    v,
    lane,
    lane_from,
    entry_y,
    queues,
    next_arrival,
    e_veh,
    e_lane,
    key,
    spawn_step,
):
    """Put the next waiting vehicle of each entry lane on the road when there is room."""
    nl = site.ramp_lane
    lanes = np.arange(1, nl + 1)
    heads = np.array(
        [q[i] if i < q.size else -1 for q, i in zip(queues[1:], next_arrival[1:], strict=True)]
    )
    due = (heads >= 0) & (p["t_arr"][np.maximum(heads, 0)] <= t)
    if not due.any():
        return active
    hd = np.maximum(heads, 0)
    ey = entry_y[hd]
    # Last (upstream-most) vehicle in each lane.
    pos = np.searchsorted(key, lanes * KEY - 1.0e4, side="left")
    m = key.size
    if m:
        has = (pos < m) & (e_lane[np.minimum(pos, m - 1)] == lanes)
        last = np.where(has, e_veh[np.minimum(pos, m - 1)], 0)
    else:
        has = np.zeros(nl, dtype=bool)
        last = np.zeros(nl, dtype=np.int64)
    gap = np.where(has, y[last] - p["length"][last] - ey, FREE_GAP)
    v_last = np.where(has, v[last], p["v0"][hd])
    v_room = (gap - p["s0"][hd]) / p["t_hw"][hd]
    # Enter at the speed of the lane (never far slower): a queue at the entry then flows at
    # the lane's capacity instead of trickling in at walking pace.
    v_target = np.minimum(p["v0"][hd] * 0.9, v_last + 3.0)
    v_ins = np.minimum(v_target, v_room)
    ok = due & (gap > p["s0"][hd] + 4.0) & (v_room >= 0.8 * v_target)
    if not ok.any():
        return active
    ids = hd[ok]
    y[ids] = ey[ok]
    v[ids] = v_ins[ok]
    lane_from[ids] = lane[ids]
    spawn_step[ids] = step
    next_arrival[1:] += ok
    return np.concatenate([active, ids])
