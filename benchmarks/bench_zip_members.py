"""Ingest of a zip with many small members: the member count must cost linear time.

Makes zips of N/4, N/2 and N members (N = ``--members``, 20,000 by default) of one kind:

- ``other``: N small text files that are no NGSIM file (notes, as NGSIM's zips hold
  documents and photos beside the data), plus one small NGSIM recording: each member is
  sniffed from its stream and skipped, never extracted;
- ``ngsim``: N small NGSIM recordings (one vehicle, three frames each, in folders of their
  own): each is extracted and read by DuckDB, one statement per file.

and times ``ingest`` of each in a fresh child process. Prints the wall and CPU seconds and
the CPU seconds per 1,000 members (CPU time: on a shared machine wall time mostly measures
the wait for a core): linear when that stays flat as N grows (before issue 22 the scratch
folder was listed once per member, and 20,000 members took 519 s).
Run: ``python benchmarks/bench_zip_members.py [--members N] [--kind other|ngsim|both]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))
from _goals import GoalRow, load_average, save_rows  # noqa: E402
from _measure import in_child  # noqa: E402

from tests.support.ingest_fixtures import make_rows, txt_line  # noqa: E402

STEM = "trajectories-0750am-0805am"
INGEST = """
import time
from ngsim_pipeline.ingest import ingest
started, cpu = time.perf_counter(), time.process_time()
found = ingest([{archive!r}], {db!r})
_result = {{
    "seconds": time.perf_counter() - started,
    "ingest_cpu_s": time.process_time() - cpu,
    "files": len(found.files),
    "skipped": len(found.skipped),
}}
"""


def make_zip(path: Path, members: int, kind: str) -> Path:
    """A zip of ``members`` small members of ``kind`` ("other" or "ngsim")."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for i in range(members):
            if kind == "ngsim":
                rows = make_rows(1, 3, first_vehicle=i + 1)
                zf.writestr(f"us-101/{i:05d}/{STEM}.txt", "".join(txt_line(r) + "\n" for r in rows))
            else:
                zf.writestr(f"docs/{i:05d}.md", f"note {i}: no trajectories here\n")
        if kind == "other":
            text = "".join(txt_line(r) + "\n" for r in make_rows(3, 4))
            zf.writestr(f"us-101/{STEM}.txt", text)
    return path


def main() -> None:
    """Time ingest of zips of N/4, N/2 and N members; print seconds per 1,000 members."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--members", type=int, default=20_000)
    parser.add_argument("--kind", choices=("other", "ngsim", "both"), default="both")
    args = parser.parse_args()
    kinds = ("other", "ngsim") if args.kind == "both" else (args.kind,)
    rows: list[GoalRow] = []
    print(f"load average {load_average()}")
    with tempfile.TemporaryDirectory(prefix="bench-zip-") as tmp:
        folder = Path(tmp)
        for kind in kinds:
            per_1000 = []
            for n in (args.members // 4, args.members // 2, args.members):
                archive = make_zip(folder / f"{kind}-{n}.zip", n, kind)
                run = in_child(INGEST.format(archive=str(archive), db=str(folder / "out.duckdb")))
                cpu_s = run.result["ingest_cpu_s"]
                per_1000.append(cpu_s / n * 1000)
                print(
                    f"{kind:5s} {n:7,} members: {run.seconds:8.2f} s, CPU {cpu_s:8.2f} s"
                    f" ({per_1000[-1]:.3f} CPU s per 1,000; {run.result['files']:,} read,"
                    f" {run.result['skipped']:,} skipped), peak {run.peak_rss_mb:,.0f} MB"
                )
                archive.unlink()
            growth = per_1000[-1] / per_1000[0]
            print(f"{kind:5s} seconds per member at N over at N/4: {growth:.2f} (linear: about 1)")
            rows.append(
                GoalRow(
                    "zip", f"{kind}: {args.members:,} members", None, run.seconds,
                    run.peak_rss_mb, "linear: CPU s/member within 1.5x", growth <= 1.5,
                )
            )  # fmt: skip
    save_rows("zip", rows, load_average())


if __name__ == "__main__":
    main()
