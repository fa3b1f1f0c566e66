"""One look for every plot of every task: a colour, a line style and a marker per model."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from model.typing import StrPath

#: One colour per model, as in the paper's Fig. 2 (R red, GR blue) plus the baseline; G is
#: purple because green is the ground truth in every scene.
COLOURS = {"r": "#d62728", "g": "#9467bd", "gr": "#1f77b4", "cv": "#7f7f7f"}
#: The ground truth's colour in every scene.
TRUTH_COLOUR = "#2ca02c"
#: Line style and marker per model, so that lines on top of each other stay apart.
LINE_STYLES: dict[str, tuple[Any, str]] = {
    "gr": ("-", "o"),
    "g": ((0, (5, 2)), "s"),
    "r": ((0, (1.5, 1.5)), "^"),
    "cv": ((0, (6, 2, 1, 2)), "x"),
}
#: For a model without an entry above.
OTHER_COLOUR = "#333333"


def colour_of(model: str) -> str:
    """The colour of ``model`` in every plot."""
    return COLOURS.get(model, OTHER_COLOUR)


def line_style(model: str) -> dict[str, Any]:
    """Matplotlib keyword arguments (colour, linestyle, marker) of ``model``'s lines."""
    style, marker = LINE_STYLES.get(model, ("-", "."))
    return {"color": colour_of(model), "linestyle": style, "marker": marker}


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the file-only Agg backend."""
    import matplotlib

    matplotlib.use("Agg")  # files only, no display
    import matplotlib.pyplot as plt

    return plt


def save_png(fig: Any, path: StrPath) -> Path:
    """Write ``fig`` to ``path`` (folders made) and close it; same inputs, same bytes."""
    plt = pyplot()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # no timestamp or software name in the PNG, so the same inputs give the same bytes
    # beside the target, then renamed: a full disk or a kill leaves the old PNG, not half a new one
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        fig.savefig(tmp, format="png", metadata={"Software": None})
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
        plt.close(fig)
    return path
