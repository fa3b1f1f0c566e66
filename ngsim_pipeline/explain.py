"""`ngsim explain`: the build's task explains one vehicle; helpers every explainer shares."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import polars as pl

from ngsim_pipeline import quality
from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.inspect import open_build
from ngsim_pipeline.report import Block, line
from ngsim_pipeline.tasks import all_tasks, get_task


class Explanation(Protocol):
    """What a task's explainer returns: its findings, and how to tell them."""

    def blocks(self) -> list[Block]:
        """The explanation as lines for a person."""
        ...


def one_vehicle(rows: pl.DataFrame, vehicle_id: int, segment: str | None) -> dict[str, Any]:
    """The one row (with a `segment` column) of a vehicle, or an error naming what is wrong."""
    if rows.height == 0:
        where = f" in segment {segment}" if segment else ""
        raise NgsimError(f"vehicle {vehicle_id} is not in the build{where}")
    if rows.height > 1:
        segments = ", ".join(rows["segment"].to_list())
        raise NgsimError(
            f"vehicle id {vehicle_id} exists in several segments ({segments}); "
            "choose one with --segment"
        )
    return rows.row(0, named=True)


@dataclass(frozen=True)
class _Prefaced:
    """A task's explanation after lines every explanation of the build begins with."""

    preface: tuple[Block, ...]
    explained: Explanation

    def blocks(self) -> list[Block]:
        """The preface, then the task's explanation."""
        return [*self.preface, *self.explained.blocks()]


def explain(build_dir: str | Path, vehicle_id: int, segment: str | None = None) -> Explanation:
    """What the build decided about one vehicle, by the explainer of the build's task."""
    with open_build(build_dir) as built:  # names what is wrong with the folder, if anything
        task = get_task(built.manifest["task"])
        params = built.params
    if task.explain is None:
        explained = ", ".join(t.name for t in all_tasks() if t.explain is not None)
        raise NgsimError(
            f"{build_dir}: a {task.name} build; `ngsim explain` explains {explained} builds"
        )
    explained = task.explain(build_dir, vehicle_id, segment)
    if quality.is_smoothed(params):  # a smoothed build says so first
        return _Prefaced((line(quality.describe_positions(params), highlight=False),), explained)
    return explained
