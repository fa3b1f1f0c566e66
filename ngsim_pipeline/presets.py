"""A build's parameters from what a person chose: task, preset, `--set` text, typed values."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.params import PAPER_PRESET, TASKS, BuildParams
from ngsim_pipeline.tasks import all_presets, get_task, preset_params


def resolve(
    *,
    task: str | None = None,
    preset: str | None = None,
    overrides: Mapping[str, str] | None = None,
    **typed: Any,
) -> BuildParams:
    """The parameters of a build: a task and its preset, `--set` text, then typed values.

    ``task`` defaults to the preset's, ``preset`` to the task's own (the first it declares);
    ``overrides`` are field values as text (converted by field type); ``typed`` are field
    values already typed (None: not given), which win over ``overrides``.
    """
    if task is not None and task not in TASKS:
        raise NgsimError(f"--task expects one of {', '.join(TASKS)}, got {task!r}")
    if preset is None:
        preset = next(iter(get_task(task or PAPER_PRESET.task).presets))
    base = preset_params(preset)
    if base is None:
        known = ", ".join(all_presets())
        raise NgsimError(f"unknown preset {preset!r}; known: {known}")
    texts = dict(overrides or {})
    if "task" in texts:
        raise NgsimError(
            f"--set task={texts['task']}: the task is chosen with --task (and its preset)"
        )
    given = {name: value for name, value in typed.items() if value is not None}
    changes = base.parse_overrides({k: v for k, v in texts.items() if k not in given})
    for name, value in given.items():
        if name not in {f.name for f in dataclasses.fields(BuildParams)}:
            raise NgsimError(f"unknown parameter {name!r}")
        default = getattr(base, name)
        # as `--set` would: a whole number for a float field stays a float
        is_float = isinstance(default, float) and isinstance(value, int)
        changes[name] = float(value) if is_float and not isinstance(value, bool) else value
    return base.replace(**changes | {"task": task or base.task})
