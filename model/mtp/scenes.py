"""MTP scenes like the paper's Fig. 4: the ego, its targets and their futures."""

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
from model.mtp.data import NUM_CENTRES, MtpTensors
from model.plotstyle import TRUTH_COLOUR, colour_of, line_style, pyplot, save_png
from model.typing import StrPath

EGO_COLOUR = colour_of("gr")
#: How far a target must move sideways in 5 s to count as changing lane (half a lane), ft.
LANE_CHANGE_FT = 6.0


def mtp_lane_centres(data: MtpTensors) -> dict[int, float]:
    """Median absolute lateral position (ft) of the nodes in each lane at ``t``, by lane id."""
    if data.origin is None or data.node_lane is None:
        raise ModelError("the shards have no origin/node_lane columns, which scenes need")
    x = data.origin[:, :1] + data.hist[:, :, -1, 0].double()  # (B, N)
    return lane_centres(x, data.node_lane.long(), data.hist_mask)


def pick_mtp_scenes(data: MtpTensors, index: Tensor, num: int) -> list[int]:
    """Rows with many targets, alternately with a lane-changing target and without.

    Among the samples with the most targets (then fewer, when too few), even panels want
    a target that moves at least half a lane (6 ft) sideways in 5 s, odd ones none that
    moves 2 ft; of those, the most compact scene (the shortest stretch of road holding the
    ego, the targets and their futures), so that the panels stay readable.
    """
    if index.numel() == 0 or num < 1:
        return []
    fm = data.fut_mask[index]
    m = fm.sum(1)
    lateral = (data.fut[index, :, -1, 0] - data.hist[index, 1:NUM_CENTRES, -1, 0]).abs()
    lateral = torch.where(fm, lateral, torch.zeros_like(lateral)).amax(1)
    extent = _extent(data, index)
    rows: list[int] = []
    egos: set[tuple[int, int]] = set()
    key = [(int(s), int(e)) for s, e in zip(data.segment[index], data.ego_id[index], strict=True)]
    for i in range(num):
        wanted = lateral >= LANE_CHANGE_FT if i % 2 == 0 else lateral < 2.0
        chosen = None
        for count in sorted(set(m.tolist()), reverse=True):
            k = torch.nonzero((m == count) & wanted).flatten().tolist()
            # another ego than the panels before when there is one
            k = [j for j in k if int(index[j]) not in rows]
            k = [j for j in k if key[j] not in egos] or k
            if k:
                chosen = int(index[min(k, key=lambda j: (float(extent[j]), j))])
                break
        if chosen is None:  # no sample of that kind left: any unused one
            left = [int(r) for r in index.tolist() if int(r) not in rows]
            if not left:
                break
            chosen = left[0]
        rows.append(chosen)
        egos.add(key[int(torch.nonzero(index == chosen)[0])])
    return rows


def _extent(data: MtpTensors, index: Tensor) -> Tensor:
    """Longitudinal length (ft) of the ego, the targets at ``t`` and their futures, per row."""
    ys = torch.cat([data.hist[index, :NUM_CENTRES, -1, 1], data.fut[index, :, :, 1].flatten(1)], 1)
    fm = data.fut_mask[index]
    keep = torch.cat(
        [torch.ones_like(fm[:, :1]), fm, fm.repeat_interleave(data.future_points, dim=1)], 1
    )
    big = torch.finfo(ys.dtype).max
    hi = torch.where(keep, ys, torch.full_like(ys, -big)).amax(1)
    lo = torch.where(keep, ys, torch.full_like(ys, big)).amin(1)
    return hi - lo


def plot_mtp_scenes(
    data: MtpTensors,
    rows: Sequence[int],
    predictions: dict[str, tuple[str, Tensor]],
    path: StrPath,
) -> Path:
    """Scenes like the paper's Fig. 4: the ego a blue box, the others gray, the targets' futures.

    Args:
        data: The build's samples (with ``origin``, ``node_lane``, ``node_size``).
        rows: Row numbers of the samples to draw, one panel each.
        predictions: ``label -> (model, pred)`` with ``pred`` :math:`(B, 8, T_f, 2)` laid out
            as ``data.fut`` (:func:`model.mtp.task.dense_predictions`).
        path: The PNG file to write.
    """
    plt = pyplot()
    from matplotlib import patheffects
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    if data.node_size is None or data.origin is None or data.node_lane is None:
        raise ModelError("the shards have no origin/node_lane/node_size columns, which scenes need")
    if not rows:
        raise ModelError("no samples to draw")
    centres = mtp_lane_centres(data)

    windows = []
    for row in rows:
        # the ego, the targets and their futures; surrounding vehicles beyond are cut off
        fm = data.fut_mask[row]
        centre_mask = torch.cat([torch.ones(1, dtype=torch.bool), fm])
        ys = [data.hist[row, :NUM_CENTRES][centre_mask, -1, 1].min()]
        ys += [data.hist[row, :NUM_CENTRES][centre_mask, -1, 1].max()]
        if bool(fm.any()):
            ys += [data.fut[row, fm, :, 1].min(), data.fut[row, fm, :, 1].max()]
            for _, pred in predictions.values():
                ys += [pred[row, fm, :, 1].min(), pred[row, fm, :, 1].max()]
        oy = float(data.origin[row, 1])
        windows.append((min(float(v) for v in ys) + oy - 20.0, max(float(v) for v in ys) + oy))
    span = max(hi - lo for lo, hi in windows) + 60.0
    panels = [_panel_lanes(data, row, centres) for row in rows]
    fig, axes = scene_figure(plt, [(lo, hi) for _, lo, hi in panels], span, 11, 9.0, 0.55)
    for ax, row, (y_lo, y_hi), (shown, lo, hi) in zip(axes, rows, windows, panels, strict=True):
        ox, oy = (float(v) for v in data.origin[row])
        mask = data.hist_mask[row]
        hist = data.hist[row].double()
        draw_lanes(ax, centres, shown, fontsize=6.5)
        for node in torch.nonzero(mask).flatten().tolist():
            x_t, y_t = float(hist[node, -1, 0]) + ox, float(hist[node, -1, 1]) + oy
            length, width = (float(v) for v in data.node_size[row, node])
            target = 1 <= node < NUM_CENTRES
            colour = EGO_COLOUR if node == 0 else "#8c8c8c" if target else "#cfcfcf"
            draw_vehicle(ax, y_t, x_t, length, width, colour)
            if target:
                ax.text(
                    y_t - length / 2,
                    x_t,
                    str(node),
                    ha="center",
                    va="center",
                    fontsize=8,
                    fontweight="bold",
                    color="white",
                    path_effects=[patheffects.withStroke(linewidth=2, foreground="black")],
                    zorder=7,
                )
        for j in torch.nonzero(data.fut_mask[row]).flatten().tolist():
            start = hist[j + 1, -1]  # the target's position at t, where its future begins
            truth = torch.cat([start.unsqueeze(0), data.fut[row, j].double()])
            ax.plot(
                truth[:, 1] + oy,
                truth[:, 0] + ox,
                color=TRUTH_COLOUR,
                linewidth=2.0,
                zorder=4,
            )
            for z, (model, pred) in enumerate(predictions.values()):
                p = torch.cat([start.unsqueeze(0), pred[row, j].double()])
                ax.plot(
                    p[:, 1] + oy,
                    p[:, 0] + ox,
                    **line_style(model),
                    markersize=2.5,
                    markerfacecolor="none",
                    markevery=(1, 1),
                    linewidth=1.1,
                    zorder=5 + z,
                )
        middle = (y_lo + y_hi) / 2
        finish_panel(ax, lo, hi, middle - span / 2, middle + span / 2, fontsize=7)
        m, n = int(data.fut_mask[row].sum()), int(mask.sum())
        seg = data.segment_names[int(data.segment[row])]
        ax.set_title(
            f"{seg}  ego {int(data.ego_id[row])}  frame {int(data.frame[row])}  "
            f"({m} target{'s' if m != 1 else ''}, {n - 1 - m} surrounding)",
            fontsize=8,
            loc="left",
        )
    axes[-1].set_xlabel("local y (ft), travel to the right")
    handles = [
        Patch(facecolor=EGO_COLOUR, edgecolor="black", label="ego"),
        Patch(facecolor="#8c8c8c", edgecolor="black", label="target (position 1-8)"),
        Patch(facecolor="#cfcfcf", edgecolor="black", label="surrounding"),
        Line2D([], [], color=TRUTH_COLOUR, linewidth=1.5, label="ground truth (5 s)"),
    ]
    for label, (model, _) in predictions.items():
        handles.append(
            Line2D([], [], **line_style(model), linewidth=1.4, label=f"{label} prediction")
        )
    fig.legend(
        handles=handles,
        loc="outside upper center",
        ncol=len(handles),
        frameon=False,
        fontsize=7.5,
    )
    return save_png(fig, path)


def _panel_lanes(
    data: MtpTensors, row: int, centres: dict[int, float]
) -> tuple[list[int], float, float]:
    """The lanes a panel shows and its lateral range (ft, absolute).

    The lanes: from the lowest to the highest lane of a node at ``t`` or of a point of a
    target's true future (nearest lane centre); predictions leaving them are cut at the
    panel's edge. The range: their outer borders, wider where a box sticks out of them.
    """
    assert data.origin is not None and data.node_lane is not None and data.node_size is not None
    ox = float(data.origin[row, 0])
    mask = data.hist_mask[row]
    x_t = data.hist[row, :, -1, 0].double() + ox
    ids = {int(k) for k in data.node_lane[row][mask].tolist() if k in centres}
    ids |= {nearest_lane(centres, float(x)) for x in x_t[mask].tolist()}
    fm = data.fut_mask[row]
    ids |= {
        nearest_lane(centres, float(x) + ox) for x in data.fut[row, fm, :, 0].flatten().tolist()
    }
    shown = lanes_between(centres, ids)
    widths = data.node_size[row, :, 1].double()
    boxes = [
        (float(x - w / 2), float(x + w / 2)) for x, w in zip(x_t[mask], widths[mask], strict=True)
    ]
    lo, hi = lateral_limits(centres, shown, boxes)
    return shown, lo, hi
