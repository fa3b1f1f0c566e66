"""The scenes of every task: lanes, vehicle boxes, the 2x lateral stretch, one scale per figure."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import torch
from torch import Tensor

#: Lateral distances are drawn this many times longer than longitudinal ones: a 600 ft
#: stretch of three 12 ft lanes is otherwise a sliver.
STRETCH = 2.0
#: The lateral axis label of every scene.
LATERAL_LABEL = f"local x (ft),\nstretched {STRETCH:g}x sideways"
#: Lane markings.
LANE_COLOUR = "#555555"
#: Room (ft) between the outermost border or box and the panel's edge.
EDGE_PAD_FT = 1.0


def lane_centres(x: Tensor, lanes: Tensor, present: Tensor) -> dict[int, float]:
    """Median absolute lateral position (ft) of the vehicles in each lane, by lane id (> 0)."""
    keep = present & (lanes > 0)
    return {
        int(lane): float(x[keep & (lanes == lane)].median())
        for lane in torch.unique(lanes[keep]).tolist()
    }


def spacing_of(centres: dict[int, float]) -> float:
    """The median distance (ft) between neighbouring lane centres (12 ft with one lane)."""
    ids = sorted(centres)
    gaps = [centres[b] - centres[a] for a, b in zip(ids, ids[1:], strict=False)]
    return float(torch.tensor(gaps).median()) if gaps else 12.0


def nearest_lane(centres: dict[int, float], x: float) -> int:
    """The lane whose centre is nearest to lateral position ``x`` (ft)."""
    return min(centres, key=lambda k: (abs(centres[k] - x), k))


def lanes_between(centres: dict[int, float], ids: Iterable[int]) -> list[int]:
    """Every lane from the lowest to the highest of ``ids``, less those overlapping a neighbour.

    A lane whose centre lies within 0.6 lane widths of the previous one (a ramp merging
    into its neighbour) would draw a second border inside a lane, so it is left out.
    """
    ids = [k for k in ids if k in centres]
    if not ids:
        return []
    spacing = spacing_of(centres)
    shown: list[int] = []
    for k in range(min(ids), max(ids) + 1):
        if k in centres and (not shown or abs(centres[k] - centres[shown[-1]]) > 0.6 * spacing):
            shown.append(k)
    return shown


def lane_borders(centres: dict[int, float], shown: list[int]) -> list[tuple[float, bool]]:
    """``(position, outer)`` of each border: halfway between neighbouring centres, and half a
    lane outside the outer ones; one line between two lanes, never two."""
    if not shown:
        return []
    half = spacing_of(centres) / 2
    borders = [(centres[shown[0]] - half, True)]
    borders += [
        ((centres[a] + centres[b]) / 2, False) for a, b in zip(shown, shown[1:], strict=False)
    ]
    borders.append((centres[shown[-1]] + half, True))
    return borders


def draw_lanes(ax: Any, centres: dict[int, float], shown: list[int], fontsize: float) -> None:
    """Lane borders (solid outside, dashed between) and each lane's name at the right."""
    for y, outer in lane_borders(centres, shown):
        ax.axhline(
            y,
            color=LANE_COLOUR,
            linewidth=1.2 if outer else 0.8,
            linestyle="-" if outer else (0, (8, 6)),
            zorder=0,
        )
    for k in shown:
        ax.text(
            1.005,
            centres[k],
            f"lane {k}",
            transform=ax.get_yaxis_transform(),
            va="center",
            fontsize=fontsize,
            color=LANE_COLOUR,
        )


def lateral_limits(
    centres: dict[int, float], shown: list[int], extents: Iterable[tuple[float, float]]
) -> tuple[float, float]:
    """The lateral range of a panel: its lanes' outer borders, widened to hold every
    ``(low, high)`` extent given (the vehicles' boxes), so that nothing drawn is cut."""
    borders = [y for y, _ in lane_borders(centres, shown)]
    values = borders + [v for pair in extents for v in pair]
    return min(values), max(values)


def finish_panel(ax: Any, lo: float, hi: float, x_lo: float, x_hi: float, fontsize: float) -> None:
    """Limits (lane 1 on top), the stretch, the lateral label; no frame over the lane edges.

    The lateral range gets :data:`EDGE_PAD_FT` either side, so that the solid outer lane
    borders are drawn whole rather than half hidden at the panel's edge.
    """
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(hi + EDGE_PAD_FT, lo - EDGE_PAD_FT)
    ax.set_aspect(STRETCH)
    # the outer lane borders are the panel's edges: a spine beside them reads as a lane
    ax.spines["top"].set_visible(False)
    ax.spines["bottom"].set_visible(False)
    ax.set_ylabel(LATERAL_LABEL, fontsize=fontsize)
    ax.tick_params(labelsize=fontsize)


def scene_figure(
    plt: Any,
    lateral_ranges: list[tuple[float, float]],
    span_ft: float,
    width_in: float,
    axes_width_in: float,
    panel_pad_in: float,
) -> tuple[Any, Any]:
    """A figure of one panel per ``(low, high)`` lateral range, at one scale for all of them.

    Each panel is ``span_ft`` long; its height follows its lateral extent (stretched), so
    a lane is as tall in every panel. ``panel_pad_in`` leaves room for a title and ticks.
    """
    heights = [
        axes_width_in * STRETCH * (hi - lo) / span_ft + panel_pad_in for lo, hi in lateral_ranges
    ]
    fig, axes = plt.subplots(
        len(heights),
        1,
        figsize=(width_in, sum(heights) + 0.9),
        dpi=150,
        squeeze=False,
        layout="constrained",
        gridspec_kw={"height_ratios": heights},
    )
    return fig, axes[:, 0]


def draw_vehicle(
    ax: Any, front: float, centre: float, length: float, width: float, colour: str
) -> None:
    """A vehicle's box: ``local_y`` is its front, ``local_x`` its centre line (ft)."""
    from matplotlib.patches import Rectangle

    ax.add_patch(
        Rectangle(
            (front - length, centre - width / 2),
            length,
            width,
            facecolor=colour,
            edgecolor="black",
            linewidth=0.6,
            alpha=0.9,
            zorder=3,
        )
    )
