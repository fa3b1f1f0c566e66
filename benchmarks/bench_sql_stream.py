"""`ngsim sql` of a large result: peak memory stays bounded, piped to `head` or written whole.

Builds a small synthetic build once, then runs, each in a fresh child process:

- ``ngsim sql BUILD "select range from range(N)" --format F | head -n 5`` for csv, json
  and table (N = ``--rows``, 10 M by default): the reader stops early, so must the query;
- the same query written whole to /dev/null as csv (every row streamed through);
Prints the seconds and the peak resident memory of the `ngsim` process of each (before
issue 22, 10 M rows to `head` took 5.8 GB and 37 s). ``--cli-from CHECKOUT`` runs the
`ngsim` of another checkout instead (``python -m cli.main`` with it first on the path), to
measure the code before a change on the same machine.
Run: ``python benchmarks/bench_sql_stream.py [--rows N] [--cli-from CHECKOUT]``.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _goals import GoalRow, load_average, save_rows  # noqa: E402
from _measure import in_child  # noqa: E402

PIPED = """
import resource, subprocess, time
started = time.perf_counter()
sql = subprocess.Popen({argv!r}, cwd={cwd!r}, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
head = subprocess.Popen({tail!r}, stdin=sql.stdout, stdout=subprocess.PIPE)
sql.stdout.close()  # head alone holds the pipe: its exit closes it for sql
shown = head.communicate()[0]
err = sql.stderr.read()
sql.wait()
_result = {{
    "seconds": time.perf_counter() - started,
    "sql_peak_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024,
    "exit": sql.returncode,
    "stderr": err.decode()[-300:],
    "lines": len(shown.splitlines()),
}}
"""


def _make_build(folder: Path) -> Path:
    from ngsim_pipeline import synth
    from ngsim_pipeline.build import build

    raw = folder / "raw" / "trajectories-0750am-0805am.txt"
    raw.parent.mkdir()
    synth.write_recording(synth.simulate(synth.SynthConfig(minutes=1.0, seed=1)), raw, fmt="txt")
    build([raw], folder / "b", progress=False)
    return folder / "b"


def main() -> None:
    """Run each case in a child; print seconds and the `ngsim` process's peak memory."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=10_000_000)
    parser.add_argument("--cli-from", type=Path, help="a checkout whose `ngsim` to run")
    args = parser.parse_args()
    cwd = None
    if args.cli_from is not None:  # run from there: `-m` puts the working folder first
        cwd = str(args.cli_from.resolve())
        ngsim = ["env", f"PYTHONPATH={cwd}", sys.executable, "-m", "cli.main"]
    else:
        ngsim = [shutil.which("ngsim") or sys.exit("`ngsim` is not on PATH: activate the venv")]
    query = f"select range from range({args.rows})"
    rows: list[GoalRow] = []
    print(f"load average {load_average()}")
    with tempfile.TemporaryDirectory(prefix="bench-sql-") as tmp:
        build = _make_build(Path(tmp))
        cases = [
            (f"{fmt} | head -n 5", [*ngsim, "sql", str(build), query, "--format", fmt], True)
            for fmt in ("csv", "json", "table")
        ]
        whole = [*ngsim, "sql", str(build), query, "--format", "csv"]
        cases.append(("csv > /dev/null", whole, False))
        for label, argv, piped in cases:
            tail = ["head", "-n", "5"] if piped else ["sh", "-c", "cat > /dev/null"]
            run = in_child(PIPED.format(argv=argv, tail=tail, cwd=cwd))
            peak = run.result["sql_peak_mb"]
            said = f", {run.result['stderr'].strip()}" if run.result["stderr"] else ""
            print(
                f"{args.rows:,} rows, {label:16s}: {run.seconds:7.2f} s,"
                f" ngsim peak {peak:7,.0f} MB (exit {run.result['exit']}{said})"
            )
            rows.append(
                GoalRow(
                    "sql", f"{args.rows:,} rows, {label}", None, run.seconds, peak,
                    "peak < 500 MB", peak < 500,
                )
            )  # fmt: skip
    save_rows("sql", rows, load_average())


if __name__ == "__main__":
    main()
