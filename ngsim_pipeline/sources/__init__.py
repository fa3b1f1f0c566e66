"""Finding and reading NGSIM input: shape detection, one reader per shape, segment names."""

from ngsim_pipeline.columns import COLUMNS, INTEGER_COLUMNS
from ngsim_pipeline.sources.detect import Shape, detect
from ngsim_pipeline.sources.segments import LOCATIONS, name_recordings, per_segment_name

__all__ = [
    "COLUMNS",
    "INTEGER_COLUMNS",
    "LOCATIONS",
    "Shape",
    "detect",
    "name_recordings",
    "per_segment_name",
]
