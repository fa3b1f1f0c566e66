"""The GNN-RNN of Mo, Xing & Lv (ITSC 2021) over `ngsim build` shards (SPEC §5-§6).

Reads shard files only (no ``ngsim_pipeline`` import). ``import model`` does not import torch
(so ``model.errors`` stays cheap); the entry points are:

- :func:`model.train.train` - train R, G or GR into a run folder (resumable);
- :func:`model.evaluate.evaluate` - Table I of runs and the constant-velocity baseline;
- :func:`model.plots.plot` - box plots, scenes and training curves as PNG files.
"""

from __future__ import annotations

from model.errors import ModelError

__all__ = ["ModelError"]
