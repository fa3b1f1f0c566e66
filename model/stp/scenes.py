"""STP scenes like the paper's Fig. 3: vehicles as boxes on their lanes, histories, futures."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import torch
from torch import Tensor

from model.errors import ModelError
from model.plotstyle import TRUTH_COLOUR, colour_of, line_style, pyplot, save_png
from model.stp.data import ShardTensors
from model.typing import StrPath


def lane_centres(data: ShardTensors) -> dict[int, float]:
    """Median absolute lateral position (ft) of the vehicles in each lane at ``t``, by lane id."""
    if data.origin is None or data.slot_lane is None:
        raise ModelError("the shards have no origin/slot_lane columns, which scenes need")
    x = data.origin[:, :1] + data.hist[:, :, -1, 0].double()  # (N, S)
    lanes = data.slot_lane.long()
    centres = {}
    for lane in torch.unique(lanes[data.hist_mask]).tolist():
        if lane > 0:
            centres[int(lane)] = float(x[(lanes == lane) & data.hist_mask].median())
    return centres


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

    Args:
        data: The build's samples (with ``origin``, ``slot_lane``, ``slot_size``).
        rows: Row numbers of the samples to draw, one panel each.
        predictions: ``label -> (model, pred)`` with ``pred`` :math:`(N, T_f, 2)` indexed by
            row number.
        path: The PNG file to write.
    """
    plt = pyplot()
    from matplotlib.patches import Rectangle

    if data.slot_size is None:
        raise ModelError("the shards have no slot_size column, which scenes need")
    centres = lane_centres(data)
    lane_ids = sorted(centres)
    spacing = (
        float(
            torch.tensor(
                [centres[b] - centres[a] for a, b in zip(lane_ids, lane_ids[1:], strict=False)]
            ).median()
        )
        if len(lane_ids) > 1
        else 12.0
    )
    windows = [_scene_window(data, row, predictions) for row in rows]
    # one scale for every panel, wide enough for each target's history and futures plus
    # 100 ft either side; neighbours further away are cut off
    span = max(hi - lo for lo, hi in windows) + 200.0
    # lateral distances drawn 2x: a 600 ft stretch of three 12 ft lanes is otherwise a sliver
    exaggeration = 2.0
    panel_in = 8.6 * exaggeration * (3 * spacing + 2) / span + 0.6
    fig, axes = plt.subplots(
        len(rows),
        1,
        figsize=(10, panel_in * len(rows) + 0.9),
        dpi=150,
        squeeze=False,
        layout="constrained",
    )
    for ax, row, (y_lo, y_hi) in zip(axes[:, 0], rows, windows, strict=True):
        ox, oy = (float(v) for v in data.origin[row])
        mask = data.hist_mask[row]
        hist = data.hist[row].double()
        fut = data.fut[row].double()
        # lanes: the target's and the two beside it (where every slot and a lane change
        # lie), borders halfway between neighbouring centres; one height for every panel
        lane = int(data.slot_lane[row, 0]) or min(centres, key=lambda k: abs(centres[k] - ox))
        shown = [k for k in (lane - 1, lane, lane + 1) if k in centres]
        # a lane that overlaps its neighbour (a ramp merging) would draw a double border
        shown = [
            k
            for i, k in enumerate(shown)
            if i == 0 or abs(centres[k] - centres[shown[i - 1]]) > 0.6 * spacing
        ]
        for k in shown:
            for b, edge in (
                (centres[k] - spacing / 2, k - 1 not in shown),
                (centres[k] + spacing / 2, k + 1 not in shown),
            ):
                ax.axhline(
                    b,
                    color="#555555",
                    linewidth=1.2 if edge else 0.8,
                    linestyle="-" if edge else (0, (8, 6)),
                    zorder=0,
                )
            ax.text(
                1.005,
                centres[k],
                f"lane {k}",
                transform=ax.get_yaxis_transform(),
                va="center",
                fontsize=7,
                color="#555555",
            )
        centre = centres.get(lane, ox)
        for s in torch.nonzero(mask).flatten().tolist():
            hx, hy = hist[s, :, 0] + ox, hist[s, :, 1] + oy
            length, width = (float(v) for v in data.slot_size[row, s])
            x_t, y_t = float(hx[-1]), float(hy[-1])
            colour = colour_of("gr") if s == 0 else "#9e9e9e"
            ax.plot(hy, hx, color="#9e9e9e" if s else "#5b7fa6", linewidth=1.2, zorder=2)
            # local_y is the front of the vehicle, local_x its centre line
            ax.add_patch(
                Rectangle(
                    (y_t - length, x_t - width / 2),
                    length,
                    width,
                    facecolor=colour,
                    edgecolor="black",
                    linewidth=0.6,
                    alpha=0.9,
                    zorder=3,
                )
            )
        fx, fy = fut[:, 0] + ox, fut[:, 1] + oy
        ax.plot(
            fy,
            fx,
            color=TRUTH_COLOUR,
            linewidth=2.0,
            marker="o",
            markersize=2.5,
            label="ground truth",
            zorder=4,
        )
        for label, (model, pred) in predictions.items():
            p = pred[row].double()
            ax.plot(
                p[:, 1] + oy,
                p[:, 0] + ox,
                **line_style(model),
                linewidth=1.4,
                markersize=3,
                label=label,
                zorder=5,
            )
        middle = (y_lo + y_hi) / 2
        ax.set_xlim(middle - span / 2, middle + span / 2)
        ax.set_ylim(centre + 1.5 * spacing + 1, centre - 1.5 * spacing - 1)  # lane 1 on top
        ax.set_aspect(exaggeration)
        m = int(mask[1:].sum())
        seg = data.segment_names[int(data.segment[row])]
        ax.set_title(
            f"{seg}  vehicle {int(data.target_id[row])}  frame {int(data.frame[row])}  "
            f"({m} neighbour{'s' if m != 1 else ''})",
            fontsize=8,
            loc="left",
        )
        ax.set_ylabel("local x (ft, ×2)", fontsize=7)
        ax.tick_params(labelsize=7)
    axes[-1, 0].set_xlabel("local y (ft), travel to the right")
    handles, labels = axes[0, 0].get_legend_handles_labels()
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
