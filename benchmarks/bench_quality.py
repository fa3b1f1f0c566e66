"""Benchmark the plausibility report and the smoothing (issue 21) on a 15-minute recording.

The report runs in every build, so a build without it cannot be made from this tree;
instead, on one synthetic 15-minute US-101 recording (`ngsim synth`), each in a fresh
process and back to back:

- a default STP build: the report's share of it, from the relation timings the build
  reports (`sql/60_quality/*` and the empty smoothing relations `int_tracks_smoothed` and
  `int_tracks_positioned`, over the build's wall time);
- the same build with `smoothing=sema`: its time and peak memory over the default's, and
  the smoothing relation's own share.

Goals (issue 21): the report at most 10 % of a build, smoothing at most 25 %.

    python benchmarks/bench_quality.py [--minutes 15] [--task stp] [--repeat 1]
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from _goals import GoalRow, load_average, save_rows
from _measure import in_child
from bench_build import make_inputs

BUILD = """
import sys, time
sys.path.insert(0, {src!r})
from ngsim_pipeline.build import build
from ngsim_pipeline.params import PRESETS
from ngsim_pipeline.sql_files import pipeline_relations
params = PRESETS[{preset!r}].with_overrides({overrides!r})
smoothing = {{'int_smoothing_kernel', 'int_tracks_smoothed', 'int_tracks_positioned'}}
layers = {{r.name: 'smoothing' if r.name in smoothing else r.layer
          for r in pipeline_relations(params.task)}}
started = time.perf_counter()
result = build({paths!r}, {out!r}, params=params, force=True, progress=False)
_result = {{"seconds": time.perf_counter() - started,
           "phases": result.phase_seconds,
           "relations": [(r.name, layers[r.name], r.seconds) for r in result.relation_runs]}}
"""
PRESET_OF_TASK = {"stp": "paper", "mtp": "paper-mtp", "cslstm": "cslstm"}


def _layer_seconds(result: dict, layer: str) -> float:
    return sum(seconds for _, of, seconds in result["relations"] if of == layer)


def main() -> None:
    """Run the benchmark and print its figures and goal rows."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=15.0)
    parser.add_argument("--task", default="stp", choices=sorted(PRESET_OF_TASK))
    parser.add_argument("--repeat", type=int, default=1, help="builds of each kind")
    parser.add_argument("--workdir", type=Path, default=Path("bench-out/build"))
    args = parser.parse_args()
    here = str(Path(__file__).resolve().parent.parent)
    args.workdir.mkdir(parents=True, exist_ok=True)
    paths = make_inputs(args.workdir, args.minutes, 1)
    out = args.workdir / "build-quality"
    preset = PRESET_OF_TASK[args.task]
    runs: dict[str, list] = {"default": [], "sema": []}
    for _ in range(args.repeat):  # alternate, so that load changes hit both alike
        for kind, overrides in (("default", {}), ("sema", {"smoothing": "sema"})):
            code = BUILD.format(
                src=here, preset=preset, overrides=overrides, paths=paths, out=str(out)
            )
            runs[kind].append(in_child(code))
            shutil.rmtree(out, ignore_errors=True)
    default = min(runs["default"], key=lambda m: m.seconds)
    sema = min(runs["sema"], key=lambda m: m.seconds)
    report_s = _layer_seconds(default.result, "quality")
    idle_smoothing_s = _layer_seconds(default.result, "smoothing")
    smoothing_s = _layer_seconds(sema.result, "smoothing")
    report_share = (report_s + idle_smoothing_s) / default.seconds
    sema_ratio = sema.seconds / default.seconds
    print(f"{args.task}, 1 x {args.minutes:g} min, load {load_average()}")
    print(
        f"  default build {default.seconds:.2f} s (CPU {default.cpu_seconds:.2f} s),"
        f" peak {default.peak_rss_mb:,.0f} MB"
    )
    print(
        f"  report relations {report_s:.2f} s + empty smoothing relations"
        f" {idle_smoothing_s:.3f} s = {report_share:.1%} of the build"
    )
    print(
        f"  smoothing=sema build {sema.seconds:.2f} s (CPU {sema.cpu_seconds:.2f} s),"
        f" peak {sema.peak_rss_mb:,.0f} MB: {sema_ratio:.2f}x the default"
        f" (+{sema_ratio - 1:.1%}); int_tracks_smoothed {smoothing_s:.2f} s,"
        f" its report {_layer_seconds(sema.result, 'quality'):.2f} s"
    )
    for name, measured in (("default", default), ("sema", sema)):
        slowest = sorted(measured.result["relations"], key=lambda r: -r[2])[:5]
        print(f"  {name}, slowest (s): " + ", ".join(f"{n} {s:.2f}" for n, _, s in slowest))
    case = f"{args.task} 1 x {args.minutes:g} min"
    rows = [
        GoalRow(
            "quality report",
            case,
            default.seconds,
            report_s + idle_smoothing_s,
            default.peak_rss_mb,
            "<= 10 % of a build",
            report_share <= 0.10,
        ),
        GoalRow(
            "smoothing sema",
            case,
            default.seconds,
            sema.seconds,
            sema.peak_rss_mb,
            "<= 1.25x a default build",
            sema_ratio <= 1.25,
        ),
    ]
    save_rows(f"quality_{args.task}", rows, load_average())


if __name__ == "__main__":
    main()
