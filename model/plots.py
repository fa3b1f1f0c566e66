"""The pictures as PNG files: box plots (the paper's Fig. 2), scenes, training curves.

Boxes and curves are the same for every task; scenes are the task's
(:meth:`model.task.Task.draw_scenes`). File names carry the task's prefix
(``boxes.png`` for STP, ``mtp-boxes.png`` for MTP).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Sequence
from pathlib import Path

from model.errors import ModelError, output_space
from model.evaluate import evaluate_with_data
from model.plotstyle import colour_of, line_style, pyplot, save_png
from model.registry import task_of_build, task_of_config
from model.results import Evaluation
from model.runs import read_config
from model.typing import StrPath

KINDS = ("boxes", "scenes", "curves")


def plot_boxes(evaluation: Evaluation, path: StrPath) -> Path:
    """Per-target displacement error at each horizon, one box per model (the paper's Fig. 2)."""
    plt = pyplot()
    results = evaluation.results
    horizons = evaluation.horizons_s
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=150)
    width = 0.8 / len(results)
    for i, r in enumerate(results):
        positions = [h + (i - (len(results) - 1) / 2) * width for h in horizons]
        colour = colour_of(r.model)
        columns = []
        for k in range(len(horizons)):
            column = r.displacement_m[:, k]
            columns.append(column[~column.isnan()].numpy())  # steps a future does not reach
        ax.boxplot(
            columns,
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
    if evaluation.num_targets == evaluation.num_samples:
        over = f"{evaluation.num_samples:,} samples"
    else:
        over = f"{evaluation.num_targets:,} targets of {evaluation.num_samples:,} samples"
    task = "" if evaluation.task == "stp" else f"{evaluation.task.upper()}: "
    ax.set_title(
        f"{task}displacement error per target, {evaluation.split} split "
        f"({over}; ▲ mean, outliers hidden)",
        fontsize=10,
    )
    ax.grid(axis="y", alpha=0.3)
    ax.legend(loc="upper left", frameon=False)
    fig.tight_layout()
    return save_png(fig, path)


def read_metrics(run: StrPath) -> list[dict[str, float]]:
    """The rows of a run's ``metrics.csv`` as numbers (a column a run did not record: NaN)."""
    path = Path(run) / "metrics.csv"
    if not path.is_file():
        raise ModelError(f"{run}: no metrics.csv (not a run folder, or no epoch finished yet)")
    with path.open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    try:
        return [{k: float(v) if v else math.nan for k, v in row.items()} for row in rows]
    except ValueError as exc:
        raise ModelError(f"{path}: not a number ({exc})") from None


def plot_curves(runs: Sequence[StrPath], path: StrPath) -> Path:
    """Training loss and validation RMSE at 1 s and 5 s per epoch, one line per run."""
    plt = pyplot()
    fig, (ax_loss, ax_rmse) = plt.subplots(1, 2, figsize=(10, 4), dpi=150)
    for run in runs:
        rows = read_metrics(run)
        model = read_config(Path(run))["model"]
        style = line_style(model)
        colour = style["color"]
        name = Path(run).name
        label = model.upper() if name.lower() == model else f"{model.upper()} ({name})"
        epochs = [r["epoch"] for r in rows]
        ax_loss.plot(
            epochs,
            [r["train_loss"] for r in rows],
            color=colour,
            marker=style["marker"],
            markersize=3,
            label=f"{label} train",
        )
        # hollow markers on the dashed and dotted lines too: runs that agree stay apart
        hollow = {"marker": style["marker"], "markersize": 4, "markerfacecolor": "none"}
        ax_loss.plot(
            epochs,
            [r["val_loss"] for r in rows],
            color=colour,
            linestyle="--",
            **hollow,
            label=f"{label} val",
        )
        ax_rmse.plot(
            epochs,
            [r["val_rmse_5s"] for r in rows],
            color=colour,
            marker=style["marker"],
            markersize=3,
            label=f"{label} 5 s",
        )
        ax_rmse.plot(
            epochs,
            [r["val_rmse_1s"] for r in rows],
            color=colour,
            linestyle=":",
            **hollow,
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
    return save_png(fig, path)


def plot(
    runs: Sequence[StrPath],
    out_dir: StrPath,
    data_dir: StrPath | None = None,
    kinds: Sequence[str] = KINDS,
    split: str | None = None,
    num_scenes: int = 4,
    device: str = "cpu",
    other_build: bool = False,
    note: Callable[[str], None] | None = None,
) -> list[Path]:
    """Write ``boxes.png``, ``scenes.png`` and ``curves.png`` (those in ``kinds``) to ``out_dir``.

    Args:
        runs: Run folders; the boxes and scenes also show the baseline (constant velocity).
        out_dir: Where the PNG files go (names prefixed by the task's, e.g. ``mtp-``).
        data_dir: The build; by default the one the runs were trained on.
        kinds: Any of ``boxes``, ``scenes``, ``curves``.
        split: The split to draw from (default: ``test`` if present, else ``val``).
        num_scenes: Panels in ``scenes.png``.
        device: ``cpu`` or ``cuda``.
        other_build: Draw from a build other than the runs' own on purpose
            (:func:`model.build_digest.check_build_digest`).
        note: Called once with each note on the builds.
    """
    kinds = list(dict.fromkeys(kinds))
    unknown = [k for k in kinds if k not in KINDS]
    if unknown:
        raise ModelError(f"unknown plot {unknown[0]!r}; expected one of {', '.join(KINDS)}")
    if not kinds:
        raise ModelError(f"no plot asked for; expected any of {', '.join(KINDS)}")
    if num_scenes < 1:
        raise ModelError(f"--scenes must be at least 1, got {num_scenes}")
    if not runs and data_dir is None:
        raise ModelError("give at least one run folder or --data DIR")
    if "curves" in kinds and not runs and kinds == ["curves"]:
        raise ModelError("curves need at least one run folder")
    if data_dir is not None:
        task = task_of_build(data_dir)
    else:
        task = task_of_config(read_config(Path(runs[0])))
    out = Path(out_dir)
    with output_space(out, tail="no file was left half-written"):
        written = []
        if "curves" in kinds and runs:
            written.append(plot_curves(runs, out / f"{task.plot_prefix}curves.png"))
        if "boxes" in kinds or "scenes" in kinds:
            ev, data, task = evaluate_with_data(
                list(runs), data_dir, split, device=device, other_build=other_build, note=note
            )
            if "boxes" in kinds:
                written.append(plot_boxes(ev, out / f"{task.plot_prefix}boxes.png"))
            if "scenes" in kinds:
                path = out / f"{task.plot_prefix}scenes.png"
                written.append(task.draw_scenes(data, ev, num_scenes, path))
        return written
