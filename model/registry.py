"""Which leaf implements which task: one line per task, looked up by name.

The core imports a leaf only through :func:`get_task`, by its module name, so that no core
module depends on a leaf at import time (``tests/model/test_layout.py`` checks it).
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from model.errors import ModelError
from model.shards import DEFAULT_TASK, manifest_task, read_manifest
from model.task import Task
from model.typing import StrPath

#: task name (a manifest's ``task``) -> "module:class" of its leaf
TASKS: dict[str, str] = {
    "stp": "model.stp.task:StpTask",
    "mtp": "model.mtp.task:MtpTask",
    "cslstm": "model.cslstm.task:CslstmTask",
}


def get_task(name: str) -> Task:
    """The leaf implementing task ``name`` (a ModelError for a name not in :data:`TASKS`)."""
    if name not in TASKS:
        raise ModelError(f"unknown task {name!r}; expected one of {', '.join(TASKS)}")
    module, cls = TASKS[name].split(":")
    task = getattr(importlib.import_module(module), cls)()
    if task.name != name:
        raise ModelError(f"{TASKS[name]} says its task is {task.name!r}, not {name!r}")
    return task


def task_of_build(data_dir: StrPath) -> Task:
    """The task the build's ``manifest.json`` names (``stp`` when it names none)."""
    return get_task(manifest_task(read_manifest(data_dir)))


def task_of_config(config: dict[str, Any]) -> Task:
    """The task of a run's ``config.json`` (``stp`` for runs made before tasks were named)."""
    return get_task(str(config.get("task", DEFAULT_TASK)))


def task_names() -> tuple[str, ...]:
    """The names of every registered task."""
    return tuple(TASKS)


def leaf_folder(name: str) -> Path:
    """The folder of a task's leaf package (for the layout test)."""
    return Path(__file__).parent / TASKS[name].split(":")[0].split(".")[1]
