"""Vectorised microsimulation: IDM car following, MOBIL lane changes, ramps, 0.1 s steps.

One Python loop over time steps; every step updates all vehicles on the road at once, in this
order: who occupies which lane (``road``), accelerations and the move (``following``), wander
and manoeuvres under way, lane-change decisions (``lanes``), exits, what the camera records,
then vehicles leave and enter (``entry``). The drivers are drawn once (``drivers``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ngsim_pipeline.synth.drivers import DECIDE_EVERY, DT, Drivers, draw_drivers
from ngsim_pipeline.synth.entry import enter
from ngsim_pipeline.synth.following import accelerations, bottleneck_speed, move
from ngsim_pipeline.synth.geometry import Site
from ngsim_pipeline.synth.lanes import advance, decide, lateral
from ngsim_pipeline.synth.road import ENTRY_Y, Occupancy, RoadState, occupancy

# Simulated before frame 0 so the road is full and the queue built when recording starts:
# 10 min for a full recording, less (never under 2.5 min) for the short ones tests use.
WARMUP_STEPS = 6000
MIN_WARMUP_STEPS = 1500
OVERRUN_STEPS = 0  # steps recorded past the nominal end (tracks are cut there)
_RECORDED = tuple[np.ndarray, ...]  # (vehicle, frame, y, x, v, a) of one step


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
    drivers = draw_drivers(site, rng, warmup + frames + 10)
    road = RoadState.empty(site, drivers, rng)
    rec: list[_RECORDED] = []
    for step in range(max_steps):
        if progress is not None and step % 200 == 0:
            progress(step, max_steps)
        recorded = _step(site, drivers, road, step, step - warmup, frames, rng)
        if recorded is not None:
            rec.append(recorded)
    if progress is not None:
        progress(max_steps, max_steps)
    return _trace(drivers, road, rec, frames)


def _step(
    site: Site,
    d: Drivers,
    s: RoadState,
    step: int,
    frame: int,
    end_frame: int,
    rng: np.random.Generator,
) -> _RECORDED | None:
    """One 0.1 s step of every vehicle on the road; what the camera sees (None before frame 0)."""
    t = step * DT
    occ = occupancy(site, d, s, step)
    vb = bottleneck_speed(site, t)
    move(d, s, occ, accelerations(site, d, s, occ, vb))
    advance(d, s, occ.lc_on, step, rng)
    active = s.active
    # Lane-change decisions (MOBIL), once a second per vehicle.
    cand = active[
        (s.lane_from[active] == s.lane[active])
        & ((step + d.phase[active]) % DECIDE_EVERY == 0)
        & (s.cooldown[active] <= step)
        & (s.y[active] > ENTRY_Y + 50.0)
    ]
    if cand.size:
        decide(site, d, s, occ, cand, rng, vb)
    if site.has_aux:  # vehicles that missed the off-ramp carry on as through traffic
        exiting = s.is_exit[active]
        missed = active[
            exiting & (s.y[active] > site.diverge_y) & (s.lane[active] != site.ramp_lane)
        ]
        s.is_exit[missed] = False
        s.took_offramp[active[s.is_exit[active] & (s.y[active] > site.diverge_y)]] = True
    recorded = _record(site, d, s, occ, frame, end_frame) if frame >= 0 else None
    _leave(site, s)
    enter(site, d, s, occ, step, t)
    return recorded


def _record(
    site: Site, d: Drivers, s: RoadState, occ: Occupancy, frame: int, end_frame: int
) -> _RECORDED | None:
    """The vehicles inside the study area at ``frame`` (each from the frame it first entered)."""
    active, y = s.active, s.y
    x = lateral(site, d, s, active, occ.age)
    inside = (y[active] >= 0.0) & (y[active] <= site.record_length_ft)
    if site.has_aux:
        inside &= ~((s.lane[active] == site.ramp_lane) & (y[active] > site.offramp_end_y))
    fresh = inside & (s.first_frame[active] < 0)
    s.first_frame[active[fresh & (frame <= end_frame)]] = frame
    s.first_frame[active[fresh & (frame > end_frame)]] = -2  # entered too late: not recorded
    keep = inside & (s.first_frame[active] >= 0)
    ids = active[keep]
    if not ids.size:
        return None
    return (ids, np.full(ids.size, frame), y[ids], x[keep], s.v[ids], s.acc[ids])


def _leave(site: Site, s: RoadState) -> None:
    """Vehicles past the end of the simulated road (or of the off-ramp) leave it."""
    active = s.active
    gone = s.y[active] > site.sim_end_y
    if site.has_aux:
        gone |= (s.lane[active] == site.ramp_lane) & (s.y[active] > site.offramp_end_y + 50.0)
    s.active = active[~gone]


def _trace(d: Drivers, s: RoadState, rec: list[_RECORDED], frames: int) -> Trace:
    """The recorded states of a run, with the per-vehicle arrays they index."""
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
        length=d.length,
        width=d.width,
        v_class=d.v_class,
        spawn_step=s.spawn_step,
        is_ramp=d.is_ramp,
        is_exit=s.took_offramp & d.is_exit,
        frames=frames,
    )
