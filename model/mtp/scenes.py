"""MTP scenes like the paper's Fig. 4: the ego, its targets and their futures."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import torch
from torch import Tensor

from model.errors import ModelError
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
    lanes = data.node_lane.long()
    present = data.hist_mask & (lanes > 0)
    return {
        int(lane): float(x[present & (lanes == lane)].median())
        for lane in torch.unique(lanes[present]).tolist()
    }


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
            as ``data.fut`` (:meth:`model.mtp.evaluate.MtpPredictions.dense`).
        path: The PNG file to write.
    """
    plt = pyplot()
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Rectangle

    if data.node_size is None or data.origin is None or data.node_lane is None:
        raise ModelError("the shards have no origin/node_lane/node_size columns, which scenes need")
    if not rows:
        raise ModelError("no samples to draw")
    centres = mtp_lane_centres(data)
    spacing = spacing_of(centres)
    exaggeration = 2.0  # lateral distances drawn 2x, as in model.plots' STP scenes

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
    # lanes shown: those any drawn node is in at t, one extent for every panel
    shown_lanes = [_lanes_of(data, row, predictions, centres) for row in rows]
    lane_counts = [len(k) or 1 for k in shown_lanes]
    height_ft = (max(lane_counts) + 0.4) * spacing
    panel_in = 9.0 * exaggeration * height_ft / span + 0.55
    fig, axes = plt.subplots(
        len(rows),
        1,
        figsize=(11, panel_in * len(rows) + 0.8),
        dpi=150,
        squeeze=False,
        layout="constrained",
    )
    for ax, row, (y_lo, y_hi), shown in zip(axes[:, 0], rows, windows, shown_lanes, strict=True):
        ox, oy = (float(v) for v in data.origin[row])
        mask = data.hist_mask[row]
        hist = data.hist[row].double()
        # outer edges half a lane out, borders halfway between neighbouring centres
        borders = [centres[shown[0]] - spacing / 2] if shown else []
        borders += [(centres[a] + centres[b]) / 2 for a, b in zip(shown, shown[1:], strict=False)]
        borders += [centres[shown[-1]] + spacing / 2] if shown else []
        for i, b in enumerate(borders):
            edge = i in (0, len(borders) - 1)
            ax.axhline(
                b,
                color="#555555",
                linewidth=1.2 if edge else 0.8,
                linestyle="-" if edge else (0, (8, 6)),
                zorder=0,
            )
        for k in shown:
            ax.text(
                1.004,
                centres[k],
                f"lane {k}",
                transform=ax.get_yaxis_transform(),
                va="center",
                fontsize=6.5,
                color="#555555",
            )
        for node in torch.nonzero(mask).flatten().tolist():
            x_t, y_t = float(hist[node, -1, 0]) + ox, float(hist[node, -1, 1]) + oy
            length, width = (float(v) for v in data.node_size[row, node])
            target = 1 <= node < NUM_CENTRES
            # local_y is the vehicle's front, local_x its centre line
            ax.add_patch(
                Rectangle(
                    (y_t - length, x_t - width / 2),
                    length,
                    width,
                    facecolor=EGO_COLOUR if node == 0 else "#8c8c8c" if target else "#cfcfcf",
                    edgecolor="black",
                    linewidth=0.6,
                    zorder=3,
                )
            )
            if target:
                ax.text(
                    y_t - length / 2,
                    x_t,
                    str(node),
                    ha="center",
                    va="center",
                    fontsize=5,
                    color="white",
                    zorder=6,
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
            for model, pred in predictions.values():
                p = torch.cat([start.unsqueeze(0), pred[row, j].double()])
                ax.plot(
                    p[:, 1] + oy,
                    p[:, 0] + ox,
                    **line_style(model),
                    markersize=2,
                    linewidth=1.2,
                    zorder=5,
                )
        middle = (y_lo + y_hi) / 2
        ax.set_xlim(middle - span / 2, middle + span / 2)
        centre = (centres[shown[0]] + centres[shown[-1]]) / 2 if shown else ox
        ax.set_ylim(centre + height_ft / 2, centre - height_ft / 2)  # lane 1 on top
        ax.set_aspect(exaggeration)
        m, n = int(data.fut_mask[row].sum()), int(mask.sum())
        seg = data.segment_names[int(data.segment[row])]
        ax.set_title(
            f"{seg}  ego {int(data.ego_id[row])}  frame {int(data.frame[row])}  "
            f"({m} target{'s' if m != 1 else ''}, {n - 1 - m} surrounding)",
            fontsize=8,
            loc="left",
        )
        ax.set_ylabel("local x (ft, ×2)", fontsize=7)
        ax.tick_params(labelsize=7)
    axes[-1, 0].set_xlabel("local y (ft), travel to the right")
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


def _lanes_of(
    data: MtpTensors, row: int, predictions: dict[str, tuple[str, Tensor]], centres: dict
) -> list[int]:
    """The lanes a panel shows: from the lowest to the highest lane of a node at ``t`` or
    of a point of a target's future (true or predicted, nearest lane centre)."""
    ox = float(data.origin[row, 0])
    lanes = data.node_lane[row][data.hist_mask[row]].long()
    ids = {int(k) for k in lanes.tolist() if k in centres}
    fm = data.fut_mask[row]
    xs = [data.fut[row, fm, :, 0].flatten()]
    xs += [pred[row, fm, :, 0].flatten() for _, pred in predictions.values()]
    for x in torch.cat(xs).double().tolist():
        ids.add(min(centres, key=lambda k: (abs(centres[k] - (x + ox)), k)))
    if not ids:
        return []
    shown = [k for k in range(min(ids), max(ids) + 1) if k in centres]
    # a lane overlapping its neighbour (a ramp merging) would draw a double border
    return [
        k
        for i, k in enumerate(shown)
        if i == 0 or abs(centres[k] - centres[shown[i - 1]]) > 0.6 * spacing_of(centres)
    ]


def spacing_of(centres: dict[int, float]) -> float:
    """The median distance (ft) between neighbouring lane centres (12 ft with one lane)."""
    ids = sorted(centres)
    gaps = [centres[b] - centres[a] for a, b in zip(ids, ids[1:], strict=False)]
    return float(torch.tensor(gaps).median()) if gaps else 12.0
