"""Print the speed goal table that the benchmarks saved under bench-out/goals/.

python benchmarks/goal_table.py
"""

from __future__ import annotations

from _goals import format_table, saved_rows


def main() -> None:
    """Print every saved row, then the load each benchmark ran at."""
    rows, loads = saved_rows()
    if not rows:
        print("no saved goal rows: run the benchmarks first (benchmarks/run_all.sh)")
        return
    print(format_table(rows))
    print("; ".join(loads))


if __name__ == "__main__":
    main()
