"""Time and peak memory of a piece of work, run in a fresh child process."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass

# Appended to every child: it reports its own peak resident memory (DuckDB's native
# allocations included, which tracemalloc would miss).
_REPORT = """
import json as _json, resource as _resource
_result["peak_rss_mb"] = _resource.getrusage(_resource.RUSAGE_SELF).ru_maxrss / 1024
print(_json.dumps(_result))
"""


@dataclass(frozen=True)
class Measurement:
    """Wall seconds of the measured work and the child's peak resident memory."""

    seconds: float
    peak_rss_mb: float
    result: dict


def in_child(code: str) -> Measurement:
    """Run `code` in a new interpreter; it must leave a dict `_result` with `seconds`."""
    env = dict(os.environ, PYTHONHASHSEED="0")
    proc = subprocess.run(
        [sys.executable, "-c", code + _REPORT],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    if proc.returncode:
        raise RuntimeError(f"benchmark child failed:\n{proc.stderr[-2000:]}")
    # the last JSON line: DuckDB may draw its progress bar on stdout before it
    lines = [line.strip() for line in proc.stdout.splitlines()]
    result = json.loads(next(line for line in reversed(lines) if line.startswith("{")))
    return Measurement(result["seconds"], result["peak_rss_mb"], result)
