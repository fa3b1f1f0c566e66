"""Multi-trajectory prediction (MTP, paper §IV-B) over ``ngsim build --task mtp`` shards.

The leaf of :mod:`model.registry`'s ``mtp``: :class:`model.mtp.task.MtpTask` reads the
shards of docs/mtp.md (:mod:`model.mtp.data`), batches them as MTP graphs
(:mod:`model.mtp.graph`), predicts every target with :class:`model.mtp.network.MtpGNNRNN`
and draws scenes like the paper's Fig. 4 (:mod:`model.mtp.scenes`).
``import model.mtp`` does not import torch.
"""

from __future__ import annotations
