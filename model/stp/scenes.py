"""STP scenes like the paper's Fig. 3: vehicles as boxes on their lanes, histories, futures."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import torch
from torch import Tensor

from model.errors import ModelError
from model.lanes import (
    draw_lanes,
    draw_vehicle,
    finish_panel,
    lane_centres,
    lanes_between,
    lateral_limits,
    nearest_lane,
    scene_figure,
)
from model.plotstyle import TRUTH_COLOUR, colour_of, line_style, pyplot, save_png
from model.stp.data import ShardTensors
from model.typing import StrPath


def stp_lane_centres(data: ShardTensors) -> dict[int, float]:
    """Median absolute lateral position (ft) of the vehicles in each lane at ``t``, by lane id."""
    if data.origin is None or data.slot_lane is None:
        raise ModelError("the shards have no origin/slot_lane columns, which scenes need")
    x = data.origin[:, :1] + data.hist[:, :, -1, 0].double()  # (N, S)
    return lane_centres(x, data.slot_lane.long(), data.hist_mask)


def pick_scenes(data: ShardTensors, index: Tensor, num: int) -> list[int]:
    """Rows with different neighbour counts, alternately changing and keeping lane.

    For each count, among its samples whose target moves at least half a lane (6 ft)
    sideways in 5 s (even panels) or under 2 ft (odd panels), the one with the median
    distance travelled: typical traffic rather than its extremes.
    """
    m = data.hist_mask[index, 1:].sum(1)
    lateral = data.fut[index, -1, 0].abs()
    travel = data.fut[index, -1, 1]
    counts = sorted(set(m.tolist()), reverse=True)
    if len(counts) > num:  # spread the choice over the range of counts
        counts = [counts[round(i * (len(counts) - 1) / max(num - 1, 1))] for i in range(num)]
    rows: list[int] = []
    for i in range(num):
        c = counts[i % len(counts)]
        wanted = (lateral >= 6.0) if i % 2 == 0 else (lateral < 2.0)
        candidates = [
            k
            for k in torch.nonzero((m == c) & wanted).flatten().tolist()
            if int(index[k]) not in rows
        ]
        if not candidates:
            candidates = [
                k for k in torch.nonzero(m == c).flatten().tolist() if int(index[k]) not in rows
            ]
        if not candidates:
            continue
        candidates.sort(key=lambda k: (float(travel[k]), k))
        rows.append(int(index[candidates[len(candidates) // 2]]))
    return rows


def plot_scenes(
    data: ShardTensors,
    rows: Sequence[int],
    predictions: dict[str, tuple[str, Tensor]],
    path: StrPath,
) -> Path:
    """Scenes like the paper's Fig. 3: vehicles as boxes on their lanes, histories, futures.

    A panel shows every lane from the lowest to the highest that a vehicle or the target's
    true future is in, at one scale for every panel (lateral distances stretched 2x);
    predictions that leave those lanes are cut at the panel's edge.

    Args:
        data: The build's samples (with ``origin``, ``slot_lane``, ``slot_size``).
        rows: Row numbers of the samples to draw, one panel each.
        predictions: ``label -> (model, pred)`` with ``pred`` :math:`(N, T_f, 2)` indexed by
            row number.
        path: The PNG file to write.
    """
    plt = pyplot()
    if data.slot_size is None or data.origin is None or data.slot_lane is None:
        raise ModelError("the shards have no origin/slot_lane/slot_size columns, which scenes need")
    if not rows:
        raise ModelError("no samples to draw")
    centres = stp_lane_centres(data)
    windows = [_scene_window(data, row, predictions) for row in rows]
    # one scale for every panel, wide enough for each target's history and futures plus
    # 100 ft either side; neighbours further away are cut off
    span = max(hi - lo for lo, hi in windows) + 200.0
    panels = [_panel_lanes(data, row, centres) for row in rows]
    fig, axes = scene_figure(plt, [(lo, hi) for _, lo, hi in panels], span, 10, 8.6, 0.6)
    for ax, row, (y_lo, y_hi), (shown, lo, hi) in zip(axes, rows, windows, panels, strict=True):
        ox, oy = (float(v) for v in data.origin[row])
        mask = data.hist_mask[row]
        hist = data.hist[row].double()
        fut = data.fut[row].double()
        draw_lanes(ax, centres, shown, fontsize=7)
        for s in torch.nonzero(mask).flatten().tolist():
            hx, hy = hist[s, :, 0] + ox, hist[s, :, 1] + oy
            length, width = (float(v) for v in data.slot_size[row, s])
            x_t, y_t = float(hx[-1]), float(hy[-1])
            ax.plot(hy, hx, color="#9e9e9e" if s else "#5b7fa6", linewidth=1.2, zorder=2)
            draw_vehicle(ax, y_t, x_t, length, width, colour_of("gr") if s == 0 else "#9e9e9e")
        fx, fy = fut[:, 0] + ox, fut[:, 1] + oy
        ax.plot(
            fy,
            fx,
            color=TRUTH_COLOUR,
            linewidth=2.4,
            marker="o",
            markersize=3,
            label="ground truth",
            zorder=4,
        )
        for z, (label, (model, pred)) in enumerate(predictions.items()):
            p = pred[row].double()
            ax.plot(
                p[:, 1] + oy,
                p[:, 0] + ox,
                **line_style(model),
                linewidth=1.3,
                markersize=3.5,
                markerfacecolor="none",
                label=label,
                zorder=5 + z,
            )
        middle = (y_lo + y_hi) / 2
        finish_panel(ax, lo, hi, middle - span / 2, middle + span / 2, fontsize=7)
        m = int(mask[1:].sum())
        seg = data.segment_names[int(data.segment[row])]
        ax.set_title(
            f"{seg}  vehicle {int(data.target_id[row])}  frame {int(data.frame[row])}  "
            f"({m} neighbour{'s' if m != 1 else ''})",
            fontsize=8,
            loc="left",
        )
    axes[-1].set_xlabel("local y (ft), travel to the right")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(
        handles,
        labels,
        loc="outside upper center",
        ncol=len(labels),
        frameon=False,
        fontsize=8,
        title="target (blue box) and neighbours (gray boxes) with their "
        "3 s histories; 5 s futures:",
        title_fontsize=8,
    )
    return save_png(fig, path)


def _panel_lanes(
    data: ShardTensors, row: int, centres: dict[int, float]
) -> tuple[list[int], float, float]:
    """The lanes a panel shows and its lateral range (ft, absolute).

    The lanes: from the lowest to the highest lane of a vehicle at ``t`` or of a point of
    the target's true future (nearest lane centre). The range: their outer borders, wider
    where a vehicle's box sticks out of them.
    """
    assert data.origin is not None and data.slot_lane is not None and data.slot_size is not None
    ox = float(data.origin[row, 0])
    mask = data.hist_mask[row]
    x_t = data.hist[row, :, -1, 0].double() + ox
    ids = {int(k) for k in data.slot_lane[row][mask].tolist() if k in centres}
    ids |= {nearest_lane(centres, float(x) + ox) for x in data.fut[row, :, 0].tolist()}
    ids |= {nearest_lane(centres, float(x)) for x in x_t[mask].tolist()}
    shown = lanes_between(centres, ids)
    widths = data.slot_size[row, :, 1].double()
    boxes = [
        (float(x - w / 2), float(x + w / 2)) for x, w in zip(x_t[mask], widths[mask], strict=True)
    ]
    lo, hi = lateral_limits(centres, shown, boxes)
    return shown, lo, hi


def _scene_window(
    data: ShardTensors, row: int, predictions: dict[str, tuple[str, Tensor]]
) -> tuple[float, float]:
    """The longitudinal range (ft, absolute) of the target's history and of all its futures."""
    oy = float(data.origin[row, 1])
    ys = [data.hist[row, 0, :, 1].min(), data.fut[row, :, 1].max(), data.fut[row, :, 1].min()]
    ys += [pred[row, :, 1].max() for _, pred in predictions.values()]
    ys += [pred[row, :, 1].min() for _, pred in predictions.values()]
    ys = [float(v) + oy for v in ys]
    return min(ys) - float(data.slot_size[row, 0, 0]), max(ys)
