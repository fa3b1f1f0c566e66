"""Public entry points: ``simulate`` one recording, ``synthesize`` files for the CLI."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.synth.columns import Recording, build_columns, recording_stats
from ngsim_pipeline.synth.geometry import SITES
from ngsim_pipeline.synth.traffic import run_traffic

FORMATS = ("txt", "csv", "combined")
COMBINED_NAME = "ngsim-combined-synthetic.csv"


@dataclass(frozen=True)
class SynthConfig:
    """One recording to simulate; ``recording`` 0, 1, 2 picks the site's real T0 and name."""

    location: str = "us-101"
    minutes: float = 15.0
    seed: int = 0
    recording: int = 0

    def __post_init__(self) -> None:
        if self.location not in SITES:
            raise NgsimError(
                f"unknown location {self.location!r}: expected one of {', '.join(SITES)}"
            )
        if not (0 < self.minutes <= 120):
            raise NgsimError(f"minutes must be in (0, 120], got {self.minutes}")
        if self.recording not in (0, 1, 2):
            raise NgsimError(f"recording must be 0, 1 or 2, got {self.recording}")
        if self.seed < 0:
            raise NgsimError(f"seed must be >= 0, got {self.seed}")


@dataclass(frozen=True)
class SynthSummary:
    """What ``synthesize`` wrote: the file, its recordings' statistics and the time taken."""

    path: Path
    fmt: str
    recordings: tuple[dict[str, Any], ...]
    simulate_s: float
    write_s: float

    @property
    def rows(self) -> int:
        """Rows over all recordings (before any injected duplicates)."""
        return sum(r["rows"] for r in self.recordings)

    @property
    def vehicles(self) -> int:
        """Vehicles over all recordings (counted per recording)."""
        return sum(r["vehicles"] for r in self.recordings)


def simulate(config: SynthConfig, progress: Callable[[int, int], None] | None = None) -> Recording:
    """Simulate one recording; the same config gives the same arrays."""
    site = SITES[config.location]
    segment, t0 = site.segments[config.recording]
    # Independent streams for traffic and for measurement noise, both from the one seed.
    ss = np.random.SeedSequence([config.seed, config.recording, 101 if site.has_aux else 80])
    traffic_seed, noise_seed = ss.spawn(2)
    started = time.perf_counter()
    trace = run_traffic(site, config.minutes, np.random.default_rng(traffic_seed), progress)
    cols = build_columns(site, trace, t0, np.random.default_rng(noise_seed))
    stats = recording_stats(cols, trace, site)
    stats["simulate_s"] = round(time.perf_counter() - started, 3)
    recording = Recording(
        location=site.location, segment=segment, t0_ms=t0, columns=cols, stats=stats
    )
    stats["segment"] = recording.segment_key  # the name `ngsim build` gives the same file
    return recording


def default_file_name(location: str, recording: int, fmt: str) -> str:
    """NGSIM's own file name of a recording (or the combined file's name)."""
    if fmt == "combined":
        return COMBINED_NAME
    segment = SITES[location].segments[recording][0]
    return f"trajectories-{segment}.{fmt}"


def synthesize(
    out: Path,
    *,
    location: str = "us-101",
    minutes: float = 15.0,
    seed: int = 0,
    fmt: str = "txt",
    recordings: int = 1,
    progress: Callable[[int, int], None] | None = None,
    **quirks: Any,
) -> SynthSummary:
    """Simulate ``recordings`` recordings and write them in ``fmt`` to ``out`` (file or folder)."""
    from ngsim_pipeline.guards import check_replaceable_file, check_writable_folder
    from ngsim_pipeline.synth.writers import write_recording

    if fmt not in FORMATS:
        raise NgsimError(f"unknown format {fmt!r}: expected one of {', '.join(FORMATS)}")
    if not (1 <= recordings <= 3):
        raise NgsimError(f"recordings must be 1, 2 or 3, got {recordings}")
    if recordings > 1 and fmt != "combined":
        raise NgsimError("several recordings go into one file only with --format combined")
    out = Path(out)
    if not out.is_dir() and not out.suffix and out.parent.exists():
        out.mkdir()  # `--out raw/` (a name without extension) means a folder
    if out.is_dir():
        out = out / default_file_name(location, 0, fmt)
    elif not out.parent.exists():
        raise NgsimError(f"{out.parent}: folder does not exist")
    check_writable_folder(out.parent, "--out")
    check_replaceable_file(out, "--out")
    t_sim = time.perf_counter()
    recs = []
    for k in range(recordings):
        recs.append(simulate(SynthConfig(location, minutes, seed, k), progress))
    t_write = time.perf_counter()
    path = write_recording(recs if recordings > 1 else recs[0], out, fmt, seed=seed, **quirks)
    done = time.perf_counter()
    return SynthSummary(
        path=path,
        fmt=fmt,
        recordings=tuple(r.stats for r in recs),
        simulate_s=t_write - t_sim,
        write_s=done - t_write,
    )


__all__ = ["SynthConfig", "SynthSummary", "simulate", "synthesize", "default_file_name"]
