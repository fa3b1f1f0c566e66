"""Time and peak memory of a piece of work, run in a fresh child process."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass

# Appended to every child: it reports its own peak resident memory (DuckDB's native
# allocations included, which tracemalloc would miss) and the CPU seconds it used (on a
# busy machine wall time mostly measures the wait for a core; CPU time the work).
_REPORT = """
import json as _json, resource as _resource
_usage = _resource.getrusage(_resource.RUSAGE_SELF)
_result["peak_rss_mb"] = _usage.ru_maxrss / 1024
_result["cpu_s"] = _usage.ru_utime + _usage.ru_stime
print(_json.dumps(_result))
"""


@dataclass(frozen=True)
class Measurement:
    """Wall seconds of the measured work, the child's peak resident memory and CPU seconds."""

    seconds: float
    peak_rss_mb: float
    result: dict

    @property
    def cpu_seconds(self) -> float:
        """CPU seconds of the whole child (its imports included), user and system."""
        return float(self.result["cpu_s"])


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
    result = _last_json_object(proc.stdout)
    return Measurement(result["seconds"], result["peak_rss_mb"], result)


def _last_json_object(text: str) -> dict:
    """The JSON object that ends the output (DuckDB may draw its progress bar on stdout
    first, without a line break; the object itself may hold nested objects)."""
    text = text.rstrip()
    decoder = json.JSONDecoder()
    start = text.rfind("{")
    while start >= 0:
        try:
            found, end = decoder.raw_decode(text, start)
        except json.JSONDecodeError:
            found, end = None, -1
        if isinstance(found, dict) and end == len(text):
            return found
        start = text.rfind("{", 0, start)
    raise RuntimeError(f"benchmark child printed no result:\n{text[-2000:]}")
