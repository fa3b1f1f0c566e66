"""The picture of `ngsim quality --plot`: position-derived accelerations per recording.

Reads the histogram `int_quality_accelerations` of a build's `inspect.duckdb` (raw and,
in a smoothed build, smoothed positions) and marks the hard-acceleration threshold.
Needs matplotlib (the `model` extra).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ngsim_pipeline.errors import output_space
from ngsim_pipeline.inspect import open_build
from ngsim_pipeline.quality import HISTOGRAM_RELATION, SECTIONS

BIN_MPS2 = 0.05  # the histogram's bin, as written in sql/60_quality
# Drawn in bins of 10 (0.5 m/s^2): NGSIM's 0.001 ft positions make accelerations steps of
# 0.1 ft/s^2, which finer bins would show as a comb.
DRAWN_BINS = 10
SHOWN_QUANTILE = 0.995  # the x range covers this share of the rows (at least 2.5 x threshold)
MAX_SHOWN_MPS2 = 60.0
_STYLE = {"raw": ("#555555", "raw positions"), "smoothed": ("#1f77b4", "smoothed positions")}


def plot_accelerations(build_dir: str | Path, out: str | Path) -> Path:
    """Draw one panel per recording (share of interior rows per m/s^2, log scale) to `out`."""
    with open_build(build_dir) as built:
        params, manifest = built.params, built.manifest
        frame = built.sql(
            f"select segment, positions, accel_bin, rows from {HISTOGRAM_RELATION}"
            " order by segment, positions, accel_bin"
        )
    from model.plotstyle import pyplot, save_png

    plt = pyplot()
    segments = sorted(set(frame["segment"].to_list()))
    fig, axes = plt.subplots(
        max(1, len(segments)), 1, figsize=(9, 3.4 * max(1, len(segments))), squeeze=False
    )
    limit = params.quality_max_accel_mps2
    for ax, segment in zip(axes[:, 0], segments, strict=False):
        reach = 2.5 * limit
        for positions, (colour, label) in _STYLE.items():
            part = frame.filter((frame["segment"] == segment) & (frame["positions"] == positions))
            if part.height == 0:
                continue
            centres, density, shown = _drawn(part)
            reach = max(reach, shown)
            hard = manifest[SECTIONS[positions]][segment]["hard_acceleration"]
            share = hard["count"] / hard["of"] if hard["of"] else 0.0
            ax.step(
                centres,
                density,
                where="mid",
                color=colour,
                linewidth=1.4,
                label=f"{label}: {share:.2%} of interior rows beyond \u00b1{limit:g} m/s$^2$",
            )
        for sign in (-1, 1):
            ax.axvline(sign * limit, color="#d62728", linestyle="--", linewidth=1)
        reach = min(reach, MAX_SHOWN_MPS2)
        ax.set_yscale("log")
        low, high = ax.get_ylim()
        ax.set_ylim(low, high * 40)  # room for the legend above the curves
        ax.set_xlim(-reach, reach)
        ax.set_title(segment, fontsize=11)
        ax.set_ylabel("share of rows per m/s$^2$")
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(loc="upper left", fontsize=9, framealpha=0.9)
    axes[-1, 0].set_xlabel(
        "acceleration from local_y, (y[f+1] - 2 y[f] + y[f-1]) / dt$^2$, in m/s$^2$"
        " (dashed red: quality_max_accel_mps2)"
    )
    smoothing = (
        f"smoothed by {params.smoothing}, T = {params.smoothing_window_s:g} s"
        if params.smoothing != "none"
        else "positions as ingested, no smoothing"
    )
    fig.suptitle(f"Position-derived accelerations per recording ({smoothing})", fontsize=12)
    fig.tight_layout()
    with output_space(out, tail="no file was left half-written"):
        return save_png(fig, out)


def _drawn(part: Any) -> tuple[np.ndarray, np.ndarray, float]:
    """Centres and density (share per m/s^2) of the drawn bins, and the |a| below which
    SHOWN_QUANTILE of the rows lie."""
    bins = part["accel_bin"].to_numpy()
    rows = part["rows"].to_numpy().astype(float)
    total = rows.sum()
    middles = np.abs((bins + 0.5) * BIN_MPS2)
    order = np.argsort(middles, kind="stable")
    covered = np.cumsum(rows[order]) / total
    at = min(int(np.searchsorted(covered, SHOWN_QUANTILE)), len(order) - 1)
    coarse = np.floor_divide(bins, DRAWN_BINS)
    first = int(coarse.min())
    counts = np.zeros(int(coarse.max()) - first + 1)
    np.add.at(counts, coarse - first, rows)
    width = BIN_MPS2 * DRAWN_BINS
    centres = (np.arange(first, first + len(counts)) + 0.5) * width
    return centres, counts / total / width, float(middles[order][at])
