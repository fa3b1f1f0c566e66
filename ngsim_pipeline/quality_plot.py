"""The picture of `ngsim quality --plot`: position-derived accelerations per recording.

Reads the histogram `int_quality_accelerations` of a build's `inspect.duckdb` (raw and,
in a smoothed build, smoothed positions) and marks the hard-acceleration threshold.
Needs matplotlib (the `model` extra).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ngsim_pipeline.inspect import open_build
from ngsim_pipeline.quality import HISTOGRAM_RELATION

BIN_MPS2 = 0.05  # the histogram's bin, as written in sql/60_quality
SHOWN_MPS2 = 10.0  # the x range drawn, +-; rows beyond it are counted in the legend
_STYLE = {"raw": ("#7f7f7f", "raw positions"), "smoothed": ("#1f77b4", "smoothed positions")}


def plot_accelerations(build_dir: str | Path, out: str | Path) -> Path:
    """Draw one panel per recording (share of interior rows per m/s^2, log scale) to `out`."""
    with open_build(build_dir) as built:
        params = built.params
        frame = built.sql(
            f"select segment, positions, accel_bin, rows from {HISTOGRAM_RELATION}"
            " order by segment, positions, accel_bin"
        )
    from model.plotstyle import pyplot, save_png

    plt = pyplot()
    segments = sorted(set(frame["segment"].to_list()))
    fig, axes = plt.subplots(
        len(segments) or 1, 1, figsize=(9, 3.2 * max(1, len(segments))), squeeze=False
    )
    limit = params.quality_max_accel_mps2
    for ax, segment in zip(axes[:, 0], segments, strict=True):
        for positions, (colour, label) in _STYLE.items():
            part = frame.filter((frame["segment"] == segment) & (frame["positions"] == positions))
            if part.height == 0:
                continue
            bins = part["accel_bin"].to_numpy()
            rows = part["rows"].to_numpy().astype(float)
            density = rows / rows.sum() / BIN_MPS2
            centres = (bins + 0.5) * BIN_MPS2
            beyond = rows[np.abs(centres) > limit].sum() / rows.sum()
            shown = np.abs(centres) <= SHOWN_MPS2
            ax.step(
                centres[shown],
                density[shown],
                where="mid",
                color=colour,
                linewidth=1.2,
                label=f"{label}: {beyond:.2%} beyond +-{limit:g} m/s$^2$",
            )
        for sign in (-1, 1):
            ax.axvline(sign * limit, color="#d62728", linestyle="--", linewidth=1)
        ax.set_yscale("log")
        ax.set_xlim(-SHOWN_MPS2, SHOWN_MPS2)
        ax.set_title(segment, fontsize=11)
        ax.set_ylabel("share of rows per m/s$^2$")
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(loc="upper right", fontsize=9, frameon=False)
    axes[-1, 0].set_xlabel(
        "acceleration from local_y, (y[f+1] - 2 y[f] + y[f-1]) / dt$^2$ (m/s$^2$);"
        " dashed: quality_max_accel_mps2"
    )
    smoothing = (
        f"smoothed: {params.smoothing}, T = {params.smoothing_window_s:g} s"
        if params.smoothing != "none"
        else "positions as ingested (no smoothing)"
    )
    fig.suptitle(f"Position-derived accelerations per recording ({smoothing})", fontsize=12)
    fig.tight_layout()
    return save_png(fig, out)
