"""The paper's pictures as PNG files: box plots (Fig. 2), scenes (Fig. 3), training curves."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from model.data import ShardTensors, StarGraphShards
from model.errors import ModelError
from model.evaluate import Evaluation, evaluate, is_mtp_task
from model.typing import StrPath

#: One colour per model, as in the paper's Fig. 2 (R red, G green, GR blue) plus the baseline.
COLOURS = {"r": "#d62728", "g": "#2ca02c", "gr": "#1f77b4", "cv": "#7f7f7f"}
KINDS = ("boxes", "scenes", "curves")


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")  # files only, no display
    import matplotlib.pyplot as plt

    return plt


def plot_boxes(evaluation: Evaluation, path: StrPath) -> Path:
    """Per-sample displacement error at each horizon, one box per model (the paper's Fig. 2)."""
    plt = _pyplot()
    results = evaluation.results
    horizons = evaluation.horizons_s
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=150)
    width = 0.8 / len(results)
    for i, r in enumerate(results):
        positions = [h + (i - (len(results) - 1) / 2) * width for h in horizons]
        colour = COLOURS.get(r.model, "#333333")
        ax.boxplot(
            [r.displacement_m[:, k].numpy() for k in range(len(horizons))],
            positions=positions,
            widths=width * 0.85,
            showfliers=False,
            showmeans=True,
            patch_artist=True,
            boxprops={"facecolor": colour, "alpha": 0.35, "edgecolor": colour},
            medianprops={"color": colour, "linewidth": 1.5},
            whiskerprops={"color": colour},
            capprops={"color": colour},
            meanprops={
                "marker": "^",
                "markerfacecolor": colour,
                "markeredgecolor": "black",
                "markersize": 5,
            },
        )
        ax.plot([], [], color=colour, linewidth=6, alpha=0.5, label=r.label)
    ax.set_xticks(list(horizons), [f"{h} s" for h in horizons])
    ax.set_xlim(horizons[0] - 0.6, horizons[-1] + 0.6)
    ax.set_xlabel("prediction horizon")
    ax.set_ylabel("displacement error (m)")
    ax.set_ylim(bottom=0)
    ax.set_title(
        f"Displacement error per sample, {evaluation.split} split "
        f"({evaluation.num_samples:,} samples; ▲ mean, outliers hidden)",
        fontsize=10,
    )
    ax.grid(axis="y", alpha=0.3)
    ax.legend(loc="upper left", frameon=False)
    fig.tight_layout()
    return _save(fig, plt, path)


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
    plt = _pyplot()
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
            colour = COLOURS["gr"] if s == 0 else "#9e9e9e"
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
            color="black",
            linewidth=1.6,
            marker="o",
            markersize=2.5,
            label="ground truth",
            zorder=4,
        )
        for label, (model, pred) in predictions.items():
            p = pred[row].double()
            style = "-" if model == "gr" else "--" if model in ("g", "r") else ":"
            ax.plot(
                p[:, 1] + oy,
                p[:, 0] + ox,
                color=COLOURS.get(model, "#333333"),
                linestyle=style,
                linewidth=1.6,
                marker="o",
                markersize=2,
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
    return _save(fig, plt, path)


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


def read_metrics(run: StrPath) -> list[dict[str, float]]:
    """The rows of a run's ``metrics.csv`` as numbers."""
    path = Path(run) / "metrics.csv"
    if not path.is_file():
        raise ModelError(f"{run}: no metrics.csv (not a run folder, or no epoch finished yet)")
    with path.open(encoding="utf-8") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def plot_curves(runs: Sequence[StrPath], path: StrPath) -> Path:
    """Training loss and validation RMSE at 5 s per epoch, one line per run."""
    import json

    plt = _pyplot()
    fig, (ax_loss, ax_rmse) = plt.subplots(1, 2, figsize=(10, 4), dpi=150)
    for run in runs:
        rows = read_metrics(run)
        model = json.loads((Path(run) / "config.json").read_text(encoding="utf-8"))["model"]
        colour = COLOURS.get(model, "#333333")
        name = Path(run).name
        label = model.upper() if name.lower() == model else f"{model.upper()} ({name})"
        epochs = [r["epoch"] for r in rows]
        ax_loss.plot(
            epochs,
            [r["train_loss"] for r in rows],
            color=colour,
            marker="o",
            markersize=3,
            label=f"{label} train",
        )
        ax_loss.plot(
            epochs,
            [r["val_loss"] for r in rows],
            color=colour,
            linestyle="--",
            label=f"{label} val",
        )
        ax_rmse.plot(
            epochs,
            [r["val_rmse_5s"] for r in rows],
            color=colour,
            marker="o",
            markersize=3,
            label=f"{label} 5 s",
        )
        ax_rmse.plot(
            epochs,
            [r["val_rmse_1s"] for r in rows],
            color=colour,
            linestyle=":",
            label=f"{label} 1 s",
        )
        best = min(range(len(rows)), key=lambda i: rows[i]["val_rmse_5s"])
        ax_rmse.scatter(
            [epochs[best]],
            [rows[best]["val_rmse_5s"]],
            color=colour,
            marker="*",
            s=120,
            zorder=5,
            edgecolor="black",
            linewidth=0.5,
        )
    ax_loss.set_yscale("log")
    ax_loss.set_title("loss 20 dx² + 0.5 dy² (ft²)", fontsize=10)
    ax_rmse.set_title("validation RMSE (m); ★ best epoch", fontsize=10)
    for ax in (ax_loss, ax_rmse):
        ax.set_xlabel("epoch")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, frameon=False)
        ax.xaxis.get_major_locator().set_params(integer=True)
    ax_rmse.set_ylim(bottom=0)
    fig.tight_layout()
    return _save(fig, plt, path)


def _save(fig: Any, plt: Any, path: StrPath) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # no timestamp or software name in the PNG, so the same inputs give the same bytes
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)
    return path


def plot(
    runs: Sequence[StrPath],
    out_dir: StrPath,
    data_dir: StrPath | None = None,
    kinds: Sequence[str] = KINDS,
    split: str | None = None,
    num_scenes: int = 4,
    device: str = "cpu",
) -> list[Path]:
    """Write ``boxes.png``, ``scenes.png`` and ``curves.png`` (those in ``kinds``) to ``out_dir``.

    Args:
        runs: Run folders; the boxes and scenes also show the constant-velocity baseline.
        out_dir: Where the PNG files go.
        data_dir: The build; by default the one the runs were trained on.
        kinds: Any of ``boxes``, ``scenes``, ``curves``.
        split: The split to draw from (default: ``test`` if present, else ``val``).
        num_scenes: Panels in ``scenes.png``.
        device: ``cpu`` or ``cuda``.
    """
    if is_mtp_task(runs, data_dir):
        from model.mtp.plots import plot_mtp

        return plot_mtp(runs, out_dir, data_dir, num_scenes=num_scenes, device=device, split=split)
    unknown = [k for k in kinds if k not in KINDS]
    if unknown:
        raise ModelError(f"unknown plot {unknown[0]!r}; expected one of {', '.join(KINDS)}")
    if not runs and kinds != ["scenes"] and data_dir is None:
        raise ModelError("give at least one run folder")
    out = Path(out_dir)
    written = []
    if "curves" in kinds and runs:
        written.append(plot_curves(runs, out / "curves.png"))
    if "boxes" in kinds or "scenes" in kinds:
        ev = evaluate(list(runs), data_dir, split, device=device)
        if "boxes" in kinds:
            written.append(plot_boxes(ev, out / "boxes.png"))
        if "scenes" in kinds:
            data = StarGraphShards(ev.data).data
            index = data.split_index(ev.split)
            rows = pick_scenes(data, index, num_scenes)
            predictions = {}
            for r in ev.results:
                full = torch.zeros_like(data.fut)
                full[r.predictions.rows] = r.predictions.pred
                predictions[r.label] = (r.model, full)
            written.append(plot_scenes(data, rows, predictions, out / "scenes.png"))
    return written
