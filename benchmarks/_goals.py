"""The speed goal table: every benchmark adds its rows; `goal_table.py` prints them all.

Each row is one measured case beside its floor (the cheapest honest way to do the same
reading, run in the same benchmark run so that machine load hits both), the ratio, the
peak memory of the measured child and the goal. A benchmark saves its rows as JSON under
`bench-out/goals/` so that `run_all.sh` can print one table at the end; a new task adds a
script that calls `save_rows` with its own benchmark name.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

GOALS_DIR = Path("bench-out/goals")


@dataclass(frozen=True)
class GoalRow:
    """One measured case: floor and measured seconds, peak memory, the goal and its verdict."""

    benchmark: str
    case: str
    floor_s: float | None
    measured_s: float
    peak_mb: float
    goal: str
    met: bool

    @property
    def ratio(self) -> float | None:
        """Measured time over the floor's, when the case has a floor."""
        return self.measured_s / self.floor_s if self.floor_s else None


def load_average() -> str:
    """The machine's 1-minute load average, to print beside every timing."""
    return f"{os.getloadavg()[0]:.1f}" if hasattr(os, "getloadavg") else "n/a"


def format_table(rows: list[GoalRow]) -> str:
    """The rows as a fixed-width table."""
    header = (
        f"{'benchmark':12s} {'case':34s} {'floor s':>8s} {'measured s':>10s} {'ratio':>6s}"
        f" {'peak MB':>8s}  {'goal':28s} met"
    )
    lines = [header, "-" * len(header)]
    for row in rows:
        floor = f"{row.floor_s:8.2f}" if row.floor_s else f"{'-':>8s}"
        ratio = f"{row.ratio:6.2f}" if row.ratio else f"{'-':>6s}"
        lines.append(
            f"{row.benchmark:12s} {row.case:34s} {floor} {row.measured_s:10.2f} {ratio}"
            f" {row.peak_mb:8,.0f}  {row.goal:28s} {'yes' if row.met else 'NO'}"
        )
    return "\n".join(lines)


def save_rows(benchmark: str, rows: list[GoalRow], load: str) -> None:
    """Print the rows and keep them for `goal_table.py`."""
    print(format_table(rows))
    print(f"(1-minute load average at the end: {load})")
    GOALS_DIR.mkdir(parents=True, exist_ok=True)
    payload = {"load": load, "rows": [asdict(row) for row in rows]}
    (GOALS_DIR / f"{benchmark}.json").write_text(json.dumps(payload, indent=1))


def saved_rows() -> tuple[list[GoalRow], list[str]]:
    """Every benchmark's saved rows, and the load each was measured at."""
    rows, loads = [], []
    for path in sorted(GOALS_DIR.glob("*.json")):
        payload = json.loads(path.read_text())
        loads.append(f"{path.stem}: load {payload['load']}")
        rows.extend(GoalRow(**row) for row in payload["rows"])
    return rows, loads
