"""The planned vehicles: arrival time, entry lane, body, and each driver's style, drawn once."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ngsim_pipeline.synth.geometry import Site

DT = 0.1  # s, NGSIM's frame period
DECIDE_EVERY = 10  # lane-change decisions once per second per vehicle
TIME_GAP_S = 1.1  # median IDM time gap (s)
LC_THRESHOLD = 9.5  # ft/s², median MOBIL threshold of a discretionary change (calibrated so
# that about 6 % of a 15-minute US-101 recording passes the paper's target criteria)


@dataclass(frozen=True)
class Drivers:
    """Per-vehicle arrays (one entry per planned vehicle, in arrival order), feet and seconds."""

    t_arr: np.ndarray  # arrival time (s)
    lane0: np.ndarray  # entry sim lane
    v_class: np.ndarray  # 1 motorcycle, 2 auto, 3 truck
    length: np.ndarray
    width: np.ndarray
    # Treiber's IDM: desired speed, time gap, acceleration, comfortable braking, jam gap
    v0: np.ndarray
    t_hw: np.ndarray
    a_max: np.ndarray
    b_comf: np.ndarray
    s0: np.ndarray
    # MOBIL: threshold of a discretionary change (ft/s²) and politeness
    lc_threshold: np.ndarray
    politeness: np.ndarray
    is_ramp: np.ndarray  # enters from the on-ramp
    is_exit: np.ndarray  # wants the off-ramp
    # lateral style: offset from the lane centre, slow drift across a border, wander
    bias: np.ndarray
    drift: np.ndarray
    wander_sd: np.ndarray
    phase: np.ndarray  # the step (mod DECIDE_EVERY) of the driver's lane-change decisions

    @property
    def n(self) -> int:
        """Planned vehicles."""
        return int(self.t_arr.size)


def _arrivals(site: Site, rng: np.random.Generator, horizon: float) -> tuple[np.ndarray, ...]:
    """(entry lane, arrival time) of every planned vehicle, in arrival order."""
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
    return lane[order], t_arr[order]


def draw_drivers(site: Site, rng: np.random.Generator, total_steps: int) -> Drivers:
    """Arrival times, entry lanes and driver / vehicle parameters of every planned vehicle."""
    # The draws keep their order: the same seed must give the same recording, byte for byte.
    lane, t_arr = _arrivals(site, rng, total_steps * DT)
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
    return Drivers(
        t_arr=t_arr,
        lane0=lane,
        v_class=v_class,
        length=length,
        width=width,
        v0=v0,
        t_hw=t_hw,
        a_max=a_max,
        b_comf=b_comf,
        s0=s0,
        lc_threshold=lc_threshold,
        politeness=politeness,
        is_ramp=is_ramp,
        is_exit=is_exit,
        bias=bias,
        drift=drift,
        wander_sd=wander_sd,
        phase=rng.integers(0, DECIDE_EVERY, n),
    )
