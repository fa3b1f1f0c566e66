"""Markdown tables of `ngsim evaluate --json` over several seeds: mean and std per model.

    python benchmarks/cslstm_table.py bench-out/cslstm-table/table.json

Rows of one label (e.g. three CS-LSTM(M) seeds) are pooled: ``mean ± std`` (sample std over
the seeds) with the seed count; one seed prints its figure alone. The published CS-LSTM
row of Deo & Trivedi (2018), on real NGSIM, is added to the RMSE table as a reference.
"""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path

HORIZONS = ("1s", "2s", "3s", "4s", "5s")
#: Deo & Trivedi 2018, CS-LSTM, RMSE (m) at 1-5 s on the real recordings.
PUBLISHED_CSLSTM = (0.61, 1.27, 2.09, 3.10, 4.37)
TITLES = {
    "rmse_m": "RMSE (m)",
    "nll_released": "NLL as the released code computes it (ft; not a density)",
    "nll_normal_m": "NLL of the bivariate normal (nats, per m²)",
    "ade_m": "ADE (m), mean displacement up to the horizon",
    "fde_m": "FDE (m), displacement at the horizon",
}


def _cell(values: list[float]) -> str:
    if len(values) == 1:
        return f"{values[0]:.2f}"
    return f"{statistics.mean(values):.2f} ± {statistics.stdev(values):.2f}"


def _name(row: dict) -> str:
    """The row's label, with its recipe when it is not this project's default."""
    if row["run"] is None:
        return row["label"]
    config = json.loads((Path(row["run"]) / "config.json").read_text(encoding="utf-8"))
    recipe = config.get("recipe", "paper")
    return row["label"] if recipe == "default" else f"{row['label']}, {recipe} recipe"


def tables(evaluation: dict) -> str:
    """The markdown of every metric's table."""
    by_label: dict[str, list[dict]] = {}
    for row in evaluation["results"]:
        by_label.setdefault(_name(row), []).append(row)
    out = [
        f"{evaluation['num_samples']:,} samples of the {evaluation['split']} split of "
        f"{Path(evaluation['data']).name}",
        "",
    ]
    for key, title in TITLES.items():
        heads = " | ".join(h[:-1] + " s" for h in HORIZONS)
        out += [f"**{title}**", "", f"| model | runs | {heads} |"]
        out.append("|---|---|" + "---:|" * len(HORIZONS))
        for label, rows in by_label.items():
            if rows[0][key] is None:
                cells = ["-"] * len(HORIZONS)
            else:
                cells = [_cell([r[key][h] for r in rows]) for h in HORIZONS]
            runs = "-" if rows[0]["run"] is None else str(len(rows))
            out.append(f"| {label} | {runs} | " + " | ".join(cells) + " |")
        if key == "rmse_m":
            published = " | ".join(f"{v:.2f}" for v in PUBLISHED_CSLSTM)
            out.append(f"| CS-LSTM, published (real NGSIM, a reference) | - | {published} |")
        out.append("")
    return "\n".join(out)


if __name__ == "__main__":
    print(tables(json.loads(Path(sys.argv[1]).read_text(encoding="utf-8"))))
