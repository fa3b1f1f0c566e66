"""NGSIM trajectories to trajectory-prediction datasets, with DuckDB SQL you can inspect."""

from ngsim_pipeline.errors import InputError, NgsimError
from ngsim_pipeline.params import PAPER_PRESET, BuildParams

__version__ = "0.1.0"

__all__ = ["BuildParams", "InputError", "NgsimError", "PAPER_PRESET", "__version__"]
