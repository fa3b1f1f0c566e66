"""Multi-trajectory prediction (MTP, paper §IV-B) over ``ngsim build --task mtp`` shards.

The shard columns are docs/mtp.md's. Entry points:

- :func:`model.mtp.train.train_mtp` - train the GR network on every present target;
- :func:`model.mtp.evaluate.evaluate_mtp` - the paper's Table II beside constant velocity;
- :func:`model.mtp.plots.plot_mtp` - scenes like the paper's Fig. 4 as PNG files;
- :func:`model.mtp.data.is_mtp_build` - whether a build folder holds MTP shards.

``import model.mtp`` does not import torch.
"""

from __future__ import annotations
