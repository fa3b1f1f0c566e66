"""Single-trajectory prediction (docs/selection.md §3-§6): the paper's Table I task.

The leaf of :mod:`model.registry`'s ``stp``: :class:`model.stp.task.StpTask` reads
``ngsim build`` shards (:mod:`model.stp.data`), batches them as star graphs
(the core's :mod:`model.graph`) and draws the paper's Fig. 3 (:mod:`model.stp.scenes`).
``import model.stp`` does not import torch.
"""

from __future__ import annotations
