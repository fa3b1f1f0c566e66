"""Road layouts of the two NGSIM freeway sites, in NGSIM's local frame (feet).

``Local_Y`` runs along the road from the entry edge of the study area, ``Local_X`` to the right
from the left-most edge; lane ``k`` of the main road is centred at ``12 k - 6`` ft. The
simulation works in *sim lanes*: the main lanes ``1..main_lanes`` and one extra lane
``ramp_lane`` that holds the on-ramp. On US-101 that lane continues as the auxiliary lane 6
and ends in the off-ramp (lane ids 7 / 6 / 8 along it); on I-80 it is the on-ramp lane 7, which
ends where the merge taper closes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LANE_WIDTH_FT = 12.0


@dataclass(frozen=True)
class Site:
    """One freeway site: lanes, ramps, study area, clock and state-plane placement."""

    location: str  # "us-101" or "i-80"
    main_lanes: int  # lanes 1..main_lanes are the through lanes
    record_length_ft: float  # rows are recorded while 0 <= Local_Y <= this
    ramp_entry_y: float  # on-ramp vehicles appear here (upstream of the study area)
    merge_y: float  # ramp vehicles may leave the ramp lane from here ...
    lane_end_y: float  # ... and must have left it (through vehicles) before here
    ramp_taper: float  # lateral offset of the ramp per ft upstream of merge_y
    diverge_y: float  # US-101: the aux lane becomes the off-ramp here (inf: no off-ramp)
    offramp_end_y: float  # off-ramp vehicles leave the picture here
    offramp_taper: float  # lateral offset of the off-ramp per ft past diverge_y
    origin: tuple[float, float]  # Global_X/Y of Local (0, 0), state-plane feet
    heading: tuple[float, float]  # unit vector of travel in (Global_X, Global_Y)
    segments: tuple[tuple[str, int], ...]  # (segment name, T0 ms) of recordings 0, 1, 2
    # Traffic demand (veh/h): every main lane, the on-ramp; share of main vehicles exiting.
    lane_demand_vph: tuple[float, ...] = ()
    ramp_demand_vph: float = 400.0
    exit_share: float = 0.0
    # Downstream bottleneck that makes the queue and its stop-and-go waves.
    bottleneck_speed_fps: float = 30.0
    bottleneck_amp_fps: float = 18.0
    bottleneck_period_s: float = 240.0
    # Drivers' reluctance to change lanes, relative to the calibrated US-101 value.
    lc_threshold_scale: float = 1.0

    @property
    def ramp_lane(self) -> int:
        """The sim lane holding the on-ramp (and, on US-101, the aux lane and off-ramp)."""
        return self.main_lanes + 1

    @property
    def has_aux(self) -> bool:
        """True when the ramp lane continues as an auxiliary lane to an off-ramp."""
        return bool(np.isfinite(self.diverge_y))

    @property
    def sim_end_y(self) -> float:
        """Vehicles leave the simulation here, well past the study area."""
        return self.record_length_ft + 700.0

    @property
    def bottleneck_y(self) -> float:
        """Start of the downstream zone with the slower, oscillating speed limit."""
        return self.record_length_ft + 250.0

    def centre(self, lane: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Centre line Local_X of sim lane ``lane`` at Local_Y ``y``."""
        lane = np.asarray(lane)
        x = LANE_WIDTH_FT * lane - LANE_WIDTH_FT / 2
        ramp = lane == self.ramp_lane
        if ramp.any():
            extra = self.ramp_taper * np.maximum(0.0, self.merge_y - y)
            if self.has_aux:
                extra = extra + self.offramp_taper * np.maximum(0.0, y - self.diverge_y)
            x = np.where(ramp, x + extra, x)
        return x

    def label(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """NGSIM Lane_ID from a lateral and longitudinal position."""
        k = np.clip(np.floor(x / LANE_WIDTH_FT).astype(np.int64) + 1, 1, self.ramp_lane)
        if self.has_aux:
            # Right of lane 5: the on-ramp (7) before the merge, the aux lane (6), the off-ramp (8).
            outer = k == self.ramp_lane
            k = np.where(outer & (y < self.merge_y), 7, k)
            k = np.where(outer & (y >= self.diverge_y), 8, k)
        return k

    def local_to_global(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """State-plane Global_X/Global_Y (ft) of local positions."""
        ux, uy = self.heading
        # Local_X points to the right of travel: the heading turned clockwise.
        gx = self.origin[0] + y * ux + x * uy
        gy = self.origin[1] + y * uy - x * ux
        return gx, gy


def _unit(dx: float, dy: float) -> tuple[float, float]:
    n = float(np.hypot(dx, dy))
    return dx / n, dy / n


# US-101 southbound, Los Angeles (CA state plane zone V magnitudes). T0 of the first recording
# is the real one (frame 12 at 1118846979700); the others are 15 min apart.
US101 = Site(
    location="us-101",
    main_lanes=5,
    record_length_ft=2200.0,
    ramp_entry_y=-120.0,
    merge_y=560.0,
    lane_end_y=1360.0,
    ramp_taper=0.03,
    diverge_y=1430.0,
    offramp_end_y=1760.0,
    offramp_taper=0.06,
    origin=(6451027.0, 1873422.0),
    heading=_unit(0.746, -0.666),
    segments=(
        ("0750am-0805am", 1118846978500),
        ("0805am-0820am", 1118847878500),
        ("0820am-0835am", 1118848778500),
    ),
    lane_demand_vph=(2300.0, 2250.0, 2150.0, 1700.0, 1250.0),
    ramp_demand_vph=400.0,
    exit_share=0.055,
    bottleneck_speed_fps=44.0,
    bottleneck_amp_fps=14.0,
)

# I-80 eastbound, Emeryville (CA state plane zone III magnitudes). T0 of 0400 and 0500 are real.
I80 = Site(
    location="i-80",
    main_lanes=6,
    record_length_ft=1700.0,
    ramp_entry_y=-60.0,
    merge_y=400.0,
    lane_end_y=880.0,
    ramp_taper=0.05,
    diverge_y=float("inf"),
    offramp_end_y=float("inf"),
    offramp_taper=0.0,
    origin=(6042832.736, 2133067.082),
    heading=_unit(-0.144, 0.990),
    segments=(
        ("0400-0415", 1113433134900),
        ("0500-0515", 1113436766900),
        ("0515-0530", 1113437666900),
    ),
    lane_demand_vph=(1500.0, 1400.0, 1400.0, 1380.0, 1360.0, 1300.0),
    ramp_demand_vph=420.0,
    exit_share=0.0,
    bottleneck_speed_fps=32.0,
    lc_threshold_scale=1.3,
)

SITES: dict[str, Site] = {"us-101": US101, "i-80": I80}
