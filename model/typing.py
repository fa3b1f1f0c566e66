"""Type aliases shared by the model package (as ``torch_geometric.typing`` does for PyG)."""

from __future__ import annotations

from os import PathLike
from typing import Literal, Union

from torch import Tensor

#: Which channels a network uses: dynamics + interaction, interaction only, dynamics only.
Channels = Literal["gr", "g", "r"]
#: A model a run folder or an evaluation can name; ``cv`` is the constant-velocity baseline.
ModelName = Literal["gr", "g", "r", "cv"]
#: A file or folder given by the user.
StrPath = Union[str, "PathLike[str]"]
#: ``[2, |E|]`` node indices, source row first (PyG's ``Adj`` without sparse tensors).
EdgeIndex = Tensor

__all__ = ["Channels", "EdgeIndex", "ModelName", "StrPath", "Tensor"]
