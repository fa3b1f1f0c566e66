"""The GNN-RNN of Mo, Xing & Lv (ITSC 2021) over `ngsim build` shards (docs/selection.md §5-§6).

Reads shard files only (no ``ngsim_pipeline`` import). ``import model`` does not import torch
(so ``model.errors`` stays cheap). One core serves every task; the entry points are:

- :func:`model.train.train` - train a task's network into a run folder (resumable);
- :func:`model.evaluate.evaluate` - the task's table of runs beside its baseline;
- :func:`model.plots.plot` - box plots, scenes and training curves as PNG files.

A task (``stp``, ``mtp``, ...) is a leaf folder implementing :class:`model.task.Task`,
named in :data:`model.registry.TASKS`; ``model/README.md`` says how to add one.
"""

from __future__ import annotations

from model.errors import ModelError
from model.tempfiles import keep_clean

# before anything imports torch: its cache folder and PyG's generated files leave no trace
keep_clean()

__all__ = ["ModelError"]
