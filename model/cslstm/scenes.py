"""Pictures of a few CS-LSTM rows: history, future and every model's prediction (ft)."""

from __future__ import annotations

from pathlib import Path

from torch import Tensor

from model.cslstm.data import CslstmBatch
from model.plotstyle import TRUTH_COLOUR, line_style, pyplot, save_png


def plot_cslstm_scenes(rows: CslstmBatch, predictions: dict[str, list[Tensor]], path: Path) -> Path:
    """One panel per row: neighbours' histories grey, the target's history, future, predictions."""
    plt = pyplot()
    n = rows.hist.shape[0]
    fig, axes = plt.subplots(1, n, figsize=(2.2 * n, 6), squeeze=False)
    for k, ax in enumerate(axes[0]):
        for cell in range(rows.nbrs.shape[1]):
            if rows.nbrs_mask[k, cell]:
                ax.plot(rows.nbrs[k, cell, :, 0], rows.nbrs[k, cell, :, 1], color="0.7", lw=1)
        ax.plot(rows.hist[k, :, 0], rows.hist[k, :, 1], color="k", lw=1.5, label="history")
        present = rows.op_mask[k]
        fut = rows.fut[k][present]
        ax.plot(fut[:, 0], fut[:, 1], color=TRUTH_COLOUR, lw=1.5, label="future")
        for label, preds in predictions.items():
            pred = preds[k].numpy()[present]
            style = line_style(label.lower()) | {"markevery": 5, "markersize": 3}
            ax.plot(pred[:, 0], pred[:, 1], lw=1, label=label, **style)
        ax.set_xlim(-20, 20)
        ax.set_xlabel("x (ft)")
        if k == 0:
            ax.set_ylabel("y (ft), relative to the target at t")
    axes[0][0].legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.set_dpi(110)
    return save_png(fig, path)
