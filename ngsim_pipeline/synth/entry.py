"""Entry: the next waiting vehicle of each entry lane goes on the road when there is room."""

from __future__ import annotations

import numpy as np

from ngsim_pipeline.synth.drivers import Drivers
from ngsim_pipeline.synth.geometry import Site
from ngsim_pipeline.synth.road import FREE_GAP, KEY, Occupancy, RoadState


def enter(site: Site, d: Drivers, s: RoadState, occ: Occupancy, step: int, t: float) -> None:
    """Put the next waiting vehicle of each entry lane on the road when there is room."""
    nl = site.ramp_lane
    lanes = np.arange(1, nl + 1)
    heads = np.array(
        [q[i] if i < q.size else -1 for q, i in zip(s.queues[1:], s.next_arrival[1:], strict=True)]
    )
    due = (heads >= 0) & (d.t_arr[np.maximum(heads, 0)] <= t)
    if not due.any():
        return
    hd = np.maximum(heads, 0)
    ey = s.entry_y[hd]
    # Last (upstream-most) vehicle in each lane, from the occupancy at the start of the step.
    key, e_lane, e_veh = occ.key, occ.e_lane, occ.e_veh
    pos = np.searchsorted(key, lanes * KEY - 1.0e4, side="left")
    m = key.size
    if m:
        has = (pos < m) & (e_lane[np.minimum(pos, m - 1)] == lanes)
        last = np.where(has, e_veh[np.minimum(pos, m - 1)], 0)
    else:
        has = np.zeros(nl, dtype=bool)
        last = np.zeros(nl, dtype=np.int64)
    gap = np.where(has, s.y[last] - d.length[last] - ey, FREE_GAP)
    v_last = np.where(has, s.v[last], d.v0[hd])
    v_room = (gap - d.s0[hd]) / d.t_hw[hd]
    # Enter at the speed of the lane (never far slower): a queue at the entry then flows at
    # the lane's capacity instead of trickling in at walking pace.
    v_target = np.minimum(d.v0[hd] * 0.9, v_last + 3.0)
    v_ins = np.minimum(v_target, v_room)
    ok = due & (gap > d.s0[hd] + 4.0) & (v_room >= 0.8 * v_target)
    if not ok.any():
        return
    ids = hd[ok]
    s.y[ids] = ey[ok]
    s.v[ids] = v_ins[ok]
    s.lane_from[ids] = s.lane[ids]
    s.spawn_step[ids] = step
    s.next_arrival[1:] += ok
    s.active = np.concatenate([s.active, ids])
