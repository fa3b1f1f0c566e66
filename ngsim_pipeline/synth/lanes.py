"""Lane changes: MOBIL decisions with ramp and exit incentives, manoeuvres, lateral position.

Forced merges use relaxed time gaps (a cut-in shortens the gap, which then recovers).
"""

from __future__ import annotations

import numpy as np

from ngsim_pipeline.synth.drivers import DT, Drivers
from ngsim_pipeline.synth.following import idm
from ngsim_pipeline.synth.geometry import Site
from ngsim_pipeline.synth.road import FREE_GAP, Occupancy, RoadState, neighbours, offset

LC_COOLDOWN_STEPS = (60, 250)  # pause after a change before the next decision (steps)
RELAX_MIN = 0.35  # time-gap factor right after a cut-in ...
RELAX_TAU_S = 12.0  # ... recovering with this time constant (s)
_PHI = np.exp(-DT / 8.0)  # lateral wander: Ornstein-Uhlenbeck, 8 s time constant


def quintic(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile 0 -> 1 with zero speed and acceleration at both ends."""
    tau = np.clip(tau, 0.0, 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def lateral(site: Site, d: Drivers, s: RoadState, ids: np.ndarray, age) -> np.ndarray:
    """True Local_X of vehicles ``ids``: centre line + personal offset, blended during changes."""
    yy = s.y[ids]
    lt, lf = s.lane[ids], s.lane_from[ids]
    off = offset(d, s.wander, s.v, ids, age)
    blend = np.where(lt != lf, quintic(s.lc_step[ids] / s.lc_dur[ids]), 1.0)
    o_from = np.clip(off, s.off_lo[lf], s.off_hi[lf])
    o_to = np.clip(off, s.off_lo[lt], s.off_hi[lt])
    return (1 - blend) * (site.centre(lf, yy) + o_from) + blend * (site.centre(lt, yy) + o_to)


def advance(d: Drivers, s: RoadState, lc_on: np.ndarray, step: int, rng) -> None:
    """One step of wander and of the manoeuvres under way; cut-in gaps recover a little."""
    active = s.active
    s.wander[active] = s.wander[active] * _PHI + d.wander_sd[active] * np.sqrt(
        1 - _PHI * _PHI
    ) * rng.standard_normal(active.size)
    s.lc_step[active[lc_on]] += 1
    done = active[lc_on & (s.lc_step[active] >= s.lc_dur[active])]
    s.lane_from[done] = s.lane[done]
    s.cooldown[done] = step + rng.integers(*LC_COOLDOWN_STEPS, done.size)
    # Cut-ins relax the time gap for a while (drivers accept a short gap, then fall back).
    s.relax[active] += (1.0 - s.relax[active]) * (DT / RELAX_TAU_S)


def decide(
    site: Site, d: Drivers, s: RoadState, occ: Occupancy, cand: np.ndarray, rng, vb: float
) -> None:
    """MOBIL with mandatory biases for ramps and exits; starts the chosen manoeuvres."""
    y, v, acc, lane, relax = s.y, s.v, s.acc, s.lane, s.relax
    length, v0, t_hw = d.length, d.v0, d.t_hw
    a_max, b_comf, s0 = d.a_max, d.b_comf, d.s0
    ramp_lane, main = site.ramp_lane, site.main_lanes
    yc, vc, lc_ = y[cand], v[cand], lane[cand]
    v0c = np.where(yc > site.bottleneck_y, np.minimum(v0[cand], vb), v0[cand])

    def idm_of(f, vf, gap, vl, t_factor):
        v0f = np.where(y[f] > site.bottleneck_y, np.minimum(v0[f], vb), v0[f])
        return idm(vf, v0f, gap, vf - vl, t_hw[f] * t_factor, a_max[f], b_comf[f], s0[f])

    # Own lane: current leader and follower of the candidate's primary entry.
    cur_lead, cur_foll = neighbours(occ, lc_, yc, cand)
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
    exiting = s.is_exit[cand]
    for direction in (-1, 1):
        tl = lc_ + direction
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
        nlead, nfoll = neighbours(occ, tl_c, yc, cand)
        nl_ = np.maximum(nlead, 0)
        nf_ = np.maximum(nfoll, 0)
        gap_f = np.where(nlead >= 0, y[nl_] - length[nl_] - yc, FREE_GAP)
        gap_b = np.where(nfoll >= 0, yc - length[cand] - y[nf_], FREE_GAP)
        # Mandatory incentives (ft/s²): ramp vehicles merge left, exiters head right.
        bias = np.zeros(cand.size)
        urgency = np.clip((yc - site.merge_y) / max(site.lane_end_y - site.merge_y, 1.0), 0, 1)
        on_ramp_lane = (lc_ == ramp_lane) & ~exiting
        bias += np.where(on_ramp_lane & (direction == -1), 2.0 + 10.0 * urgency, 0.0)
        if site.has_aux:
            ex_urg = np.clip((yc - 100.0) / (site.diverge_y - 100.0), 0, 1)
            bias += np.where(exiting, direction * (1.0 + 9.0 * ex_urg), 0.0)
            bias += np.where((tl_c == ramp_lane) & ~exiting, -0.8, 0.0)
        mandatory = bias > 1.0
        # A forced merge is judged with relaxed (short) time gaps on both sides.
        t_c = np.where(mandatory, RELAX_MIN, relax[cand])
        vl = np.where(nlead >= 0, v[nl_], 0.0)
        at_c = idm(vc, v0c, gap_f, vc - vl, t_hw[cand] * t_c, a_max[cand], b_comf[cand], s0[cand])
        if site.has_aux:
            # Through vehicles moving into the aux lane see its end as an obstacle.
            into_aux = (tl_c == ramp_lane) & ~exiting
            g_end = np.where(into_aux, site.lane_end_y - yc, FREE_GAP)
            a_end = idm(vc, v0c, g_end, vc, t_hw[cand] * t_c, a_max[cand], b_comf[cand], s0[cand])
            at_c = np.minimum(at_c, a_end)
        a_n = np.where(nfoll >= 0, acc[nf_], 0.0)
        t_n = np.where(mandatory, RELAX_MIN, relax[nf_])
        at_n = np.where(nfoll >= 0, idm_of(nf_, v[nf_], gap_b, vc, t_n), 0.0)
        b_safe = np.where(mandatory, 12.0, 7.0)
        gain = at_c - a_c + d.politeness[cand] * (at_n - a_n + at_o - a_o) + bias
        gain += rng.normal(0.0, 0.3, cand.size)  # a driver's mood at this moment
        s_min = np.where(mandatory, 3.0, 8.0)
        safe = (at_n >= -b_safe) & (at_c >= -b_safe) & (gap_f > s_min) & (gap_b > s_min)
        want = ok & safe & (gain > np.where(mandatory, 0.5, d.lc_threshold[cand])) & (gain > best)
        best = np.where(want, gain, best)
        best_lane = np.where(want, tl_c, best_lane)
        best_foll = np.where(want, nfoll, best_foll)
    _start_changes(s, cand, best_lane, best_foll)


def _start_changes(s: RoadState, cand, best_lane, best_foll) -> None:
    """Begin the chosen lane changes; the new follower accepts a short gap for a while."""
    go = best_lane > 0
    if go.any():
        ids = cand[go]
        s.lane_from[ids] = s.lane[ids]
        s.lane[ids] = best_lane[go]
        s.lc_step[ids] = 0
        s.relax[ids] = RELAX_MIN
        f = best_foll[go]
        f = f[f >= 0]
        s.relax[f] = np.minimum(s.relax[f], RELAX_MIN)
