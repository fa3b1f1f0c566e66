"""The torch device a user names (``--device``), checked once for every task."""

from __future__ import annotations

import torch

from model.errors import ModelError


def resolve_device(device: str) -> torch.device:
    """The torch device named by ``--device``, or a ModelError when it cannot be used."""
    if device == "cpu":
        return torch.device("cpu")
    if device == "cuda" or device.startswith("cuda:"):
        if not torch.cuda.is_available():
            build = (
                "a CPU-only build" if torch.version.cuda is None else f"CUDA {torch.version.cuda}"
            )
            raise ModelError(
                f"--device {device}: CUDA is not available (torch {torch.__version__}, {build}); "
                "use --device cpu"
            )
        return torch.device(device)
    raise ModelError(f"--device {device!r}: expected cpu or cuda")
