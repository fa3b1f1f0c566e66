"""Car following: IDM accelerations towards each hard leader, then the ballistic move.

Congestion comes from a downstream bottleneck (an oscillating speed limit past the study area,
which sends stop-and-go waves upstream). Drivers behind a vehicle waiting at the end of its
lane yield a little to it, and through vehicles brake for the end of the aux / ramp lane.
"""

from __future__ import annotations

import numpy as np

from ngsim_pipeline.synth.drivers import DT, Drivers
from ngsim_pipeline.synth.geometry import Site
from ngsim_pipeline.synth.road import FREE_GAP, Occupancy, RoadState

MIN_GAP_FT = 2.0  # hard floor on bumper-to-bumper gaps (IDM keeps them far larger)
YIELD_DECEL = 4.0  # ft/s², the most a driver brakes to let a merging vehicle in


def idm(v, v0, gap, dv, t_hw, a_max, b_comf, s0):
    """IDM acceleration (ft/s²); ``gap`` >= FREE_GAP means no leader."""
    s_star = s0 + np.maximum(0.0, v * t_hw + v * dv / (2.0 * np.sqrt(a_max * b_comf)))
    free = 1.0 - (v / v0) ** 4
    inter = (s_star / np.maximum(gap, 0.1)) ** 2
    inter = np.where(gap >= FREE_GAP, 0.0, inter)
    return a_max * (free - inter)


def bottleneck_speed(site: Site, t: float) -> float:
    """The downstream limit at time ``t``: its oscillation makes stop-and-go waves."""
    vb = site.bottleneck_speed_fps + site.bottleneck_amp_fps * np.sin(
        2 * np.pi * t / site.bottleneck_period_s
    )
    return max(vb, 6.0)


def accelerations(site: Site, d: Drivers, s: RoadState, occ: Occupancy, vb: float) -> np.ndarray:
    """Acceleration of each active vehicle: the hardest of what each lane it covers asks."""
    y, v, relax = s.y, s.v, s.relax
    length, v0, t_hw = d.length, d.v0, d.t_hw
    ev, e_lane, e_soft = occ.e_veh, occ.e_lane, occ.e_soft
    m = ev.size
    v0_eff = np.where(y[ev] > site.bottleneck_y, np.minimum(v0[ev], vb), v0[ev])
    t_ev = t_hw[ev] * relax[ev]
    a_max, b_comf, s0 = d.a_max[ev], d.b_comf[ev], d.s0[ev]
    a_e = idm(v[ev], v0_eff, occ.gap, occ.dv, t_ev, a_max, b_comf, s0)
    # Yield to a signalling vehicle just ahead, but never brake hard for it.
    soft_next = np.zeros(m, bool)
    if m > 1:
        soft_next[:-1] = e_soft[1:] & (e_lane[1:] == e_lane[:-1])
    if soft_next.any():
        sl = np.where(soft_next, np.roll(ev, -1), 0)
        g_s = y[sl] - length[sl] - y[ev]
        a_s = idm(v[ev], v0_eff, g_s, v[ev] - v[sl], t_ev, a_max, b_comf, s0)
        # Too close already to make room: the driver carries on.
        a_s = np.where(soft_next & (g_s > 6.0), np.maximum(a_s, -YIELD_DECEL), np.inf)
        a_e = np.minimum(a_e, a_s)
    a_e = np.where(e_soft, np.maximum(a_e, -YIELD_DECEL), a_e)
    # Lane end: through vehicles must leave the aux lane / the I-80 ramp before lane_end_y.
    must_leave = (
        occ.e_prim & (e_lane == site.ramp_lane) & ~s.is_exit[ev] & (y[ev] < site.lane_end_y)
    )
    if must_leave.any():
        g_end = site.lane_end_y - y[ev]
        a_end = idm(v[ev], v0_eff, g_end, v[ev], t_ev, a_max, b_comf, s0)
        a_e = np.where(must_leave, np.minimum(a_e, a_end), a_e)
    acc_new = np.full(d.n, np.inf)
    np.minimum.at(acc_new, ev, a_e)
    return np.clip(acc_new[s.active], -28.0, d.a_max[s.active])


def move(d: Drivers, s: RoadState, occ: Occupancy, a_act: np.ndarray) -> None:
    """Ballistic update of the active vehicles, then the hard no-overlap floor behind leaders."""
    active, y, v, length, lead = s.active, s.y, s.v, d.length, occ.lead
    va = v[active]
    v_new = np.maximum(va + a_act * DT, 0.0)
    y_new = y.copy()
    y_new[active] = y[active] + 0.5 * (va + v_new) * DT
    bound = np.where(occ.has_lead & ~occ.e_soft, y_new[lead] - length[lead] - MIN_GAP_FT, np.inf)
    cap = np.full(d.n, np.inf)
    np.minimum.at(cap, occ.e_veh, bound)
    capped = y_new[active] > cap[active]
    if capped.any():
        ids = active[capped]
        y_new[ids] = np.maximum(y[ids], cap[ids])
        v_new[capped] = np.minimum(v_new[capped], np.maximum(0.0, (y_new[ids] - y[ids]) / DT))
    s.acc[active] = (v_new - va) / DT
    v[active] = v_new
    y[active] = y_new[active]
