"""`ngsim export`: a build in another tool's file format, by the exporter of the format."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.manifest import MANIFEST_NAME
from ngsim_pipeline.tasks import Exporter, all_tasks
from ngsim_pipeline.verify import verify_build_files


def exporters() -> dict[str, Exporter]:
    """Every export format any task offers, by name."""
    return {fmt: e for task in all_tasks() for fmt, e in task.exporters.items()}


def export(
    build_dir: str | Path,
    out_dir: str | Path,
    fmt: str,
    *,
    force: bool = False,
    on_split: Callable[[str, int], None] | None = None,
) -> list[Path]:
    """Write a build as `fmt` into `out_dir` (atomically); the files written."""
    known = exporters()
    if fmt not in known:
        raise NgsimError(f"--format expects one of {', '.join(known)}, got {fmt!r}")
    exporter = known[fmt]
    if (Path(build_dir) / MANIFEST_NAME).is_file():
        verify_build_files(Path(build_dir))  # a damaged build is refused, never exported
    try:
        return exporter.write(Path(build_dir), Path(out_dir), force=force, on_split=on_split)
    except ImportError as exc:  # an optional dependency (an extra) is missing
        if not exporter.needs:
            raise
        raise NgsimError(f"{exporter.needs} ({exc})") from None
