"""Predictions and tables, the same for every task: what evaluation returns and plots read.

Data only: running a task's network over a split is :func:`model.predict.predict`'s, so the
task interface (:mod:`model.task`) can name these types without a circle."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from model.errors import ModelError
from model.metrics import Mixture, RmseAccumulator, displacement_m

#: How the tables and the plots name each model.
LABELS = {"gr": "GR", "g": "G", "r": "R", "cv": "CV"}


def label_of(model: str) -> str:
    """How the tables and the plots name ``model``."""
    return LABELS.get(model, model.upper())


@dataclass(frozen=True)
class Predictions:
    r"""A model's predictions of ``M`` targets, in ft, in sample order then target order.

    Shapes: ``pred``, ``fut`` :math:`(M, T_f, 2)`; ``mask`` :math:`(M, T_f)` or :obj:`None`
    (every step present); ``rows`` :math:`(M,)` each target's sample (row number in the
    build); ``slot`` :math:`(M,)` its place in the sample (0 in STP, 1-8 in MTP).
    ``loss`` is the task's loss over these targets. A model that predicts a distribution
    has per-step NLLs :math:`(T_f,)` (``nll_released``, ``nll_normal_m``: the two of
    :mod:`model.metrics`) and, when asked for, the distribution itself (``mixture``).
    """

    pred: Tensor
    fut: Tensor
    rows: Tensor
    slot: Tensor
    mask: Tensor | None = None
    loss: float = float("nan")
    nll_released: Tensor | None = None
    nll_normal_m: Tensor | None = None
    mixture: Mixture | None = None

    @property
    def num_targets(self) -> int:
        """Targets ``M``."""
        return int(self.pred.shape[0])

    def rmse_m(self) -> Tensor:
        """RMSE per future step, metres, :math:`(T_f,)`."""
        acc = RmseAccumulator(self.pred.shape[1])
        acc.update(self.pred, self.fut, self.mask)
        return acc.compute()

    def displacement_m(self, steps: list[int]) -> Tensor:
        """Per-target displacement (m) at future steps ``steps``, :math:`(M, H)`; NaN if absent."""
        disp = displacement_m(self.pred.double(), self.fut.double())
        if self.mask is not None:
            disp = torch.where(self.mask, disp, torch.full_like(disp, float("nan")))
        return disp[:, steps]


@dataclass(frozen=True)
class ModelResult:
    r"""One row of a table.

    ``displacement_m`` is the per-target displacement :math:`(M, H)` at the ``H`` horizons,
    for box plots; ``rmse_m`` the RMSE at each horizon; ``ade_m``, ``fde_m`` the average and
    final displacement up to each; ``nll_released``, ``nll_normal_m`` the two NLLs of
    :mod:`model.metrics` at each (:obj:`None` for a model without a distribution).
    """

    label: str
    model: str
    run: str | None
    epoch: int | None
    rmse_m: list[float]
    displacement_m: Tensor = field(repr=False)
    predictions: Predictions = field(repr=False)
    ade_m: list[float] | None = None
    fde_m: list[float] | None = None
    nll_released: list[float] | None = None
    nll_normal_m: list[float] | None = None

    def metrics(self) -> dict[str, list[float] | None]:
        """Every per-horizon figure of the row, by its JSON key."""
        return {
            "rmse_m": self.rmse_m,
            "ade_m": self.ade_m,
            "fde_m": self.fde_m,
            "nll_released": self.nll_released,
            "nll_normal_m": self.nll_normal_m,
        }


#: The table's sections: JSON key -> what the table calls it.
METRIC_TITLES = {
    "rmse_m": "RMSE (m)",
    "ade_m": "ADE (m)",
    "fde_m": "FDE (m)",
    "nll_released": "NLL released",
    "nll_normal_m": "NLL normal (m)",
}
#: What the two NLLs are, under a table that has them.
NLL_NOTE = (
    "NLL released: the released evaluation's Q - log(sX sY ohr) in ft, not a density; "
    "NLL normal (m): the bivariate normal's negative log density per m², nats"
)


@dataclass(frozen=True)
class Evaluation:
    """A table over one split of one build: a row per run, plus the baseline."""

    task: str
    data: str
    split: str
    num_samples: int
    num_targets: int
    horizons_s: tuple[int, ...]
    results: list[ModelResult]
    build_digest: dict[str, Any] | None = None  # model.build_digest.build_digest of the build

    def as_dict(self) -> dict[str, Any]:
        """A JSON-able summary (no per-target arrays)."""
        return {
            "task": self.task,
            "data": self.data,
            "split": self.split,
            "num_samples": self.num_samples,
            "num_targets": self.num_targets,
            "horizons_s": list(self.horizons_s),
            "unit": "m",
            "build_digest": self.build_digest,
            "results": [
                {
                    "label": r.label,
                    "model": r.model,
                    "run": r.run,
                    "epoch": r.epoch,
                    **{
                        key: None
                        if values is None
                        else {
                            f"{h}s": round(v, 4)
                            for h, v in zip(self.horizons_s, values, strict=True)
                        }
                        for key, values in r.metrics().items()
                    },
                }
                for r in self.results
            ],
        }

    def horizons_not_below(self, label: str, baseline: str = LABELS["cv"]) -> list[int]:
        """The horizons (s) at which row ``label`` is not below row ``baseline``."""
        rows = {r.label: r.rmse_m for r in self.results}
        if label not in rows or baseline not in rows:
            raise ModelError(f"the table has no {label!r} or no {baseline!r} row")
        return [
            h
            for h, a, b in zip(self.horizons_s, rows[label], rows[baseline], strict=True)
            if not a < b
        ]

    def title(self) -> str:
        """What the table is over, in one line."""
        task = "" if self.task == "stp" else f"{self.task.upper()} "
        if self.num_targets == self.num_samples:
            over = f"{self.num_samples:,} samples"
        else:
            over = f"{self.num_targets:,} targets of {self.num_samples:,} samples"
        what = "RMSE (m)" if len(self.sections()) == 1 else "errors"
        return f"{task}{what} on {self.split} ({over}) of {self.data}"

    def sections(self) -> list[str]:
        """The metrics some row has (RMSE always), in table order."""
        return [
            key
            for key in METRIC_TITLES
            if key == "rmse_m" or any(r.metrics()[key] is not None for r in self.results)
        ]

    def to_rich(self) -> Any:
        """The table as a ``rich.table.Table``."""
        from rich.table import Table

        sections = self.sections()
        note = NLL_NOTE if "nll_released" in sections else None
        table = Table(title=self.title(), title_justify="left", caption=note)
        if len(sections) > 1:
            table.add_column("metric")
        table.add_column("model")
        table.add_column("run")
        for h in self.horizons_s:
            table.add_column(f"{h} s", justify="right")
        names = [Path(r.run).name for r in self.results if r.run is not None]
        short = len(set(names)) == len(names)  # folder names alone when they tell runs apart
        for n, key in enumerate(sections):
            if n:
                table.add_section()
            for k, r in enumerate(self.results):
                if r.run is None:
                    run = "-"
                else:
                    run = f"{Path(r.run).name if short else r.run} (epoch {r.epoch})"
                values = r.metrics()[key]
                if values is None:
                    cells = ["-"] * len(self.horizons_s)
                else:
                    cells = [f"{v:.2f}" for v in values]
                head = [METRIC_TITLES[key] if k == 0 else ""] if len(sections) > 1 else []
                table.add_row(*head, r.label, run, *cells)
        return table
