"""What checking a build's files against the manifest's sha256 adds to an epoch, an
evaluation and (``--preset cslstm``) an export.

Usage: ``python benchmarks/bench_verify.py [--minutes 15] [--preset stp|cslstm] [--recordings 1]
[--export-only]``.
Makes a synthetic build under ``bench-out/verify/`` (kept for a rerun), then times, in this
process: the check alone (``model.shards.verify_files`` over every shard and tracks file,
page cache warm as it is when a build is opened), one training epoch of GR and one
evaluation, each of which opens the build and so pays the check once; for a CS-LSTM build
also export's own check (``ngsim_pipeline.verify.verify_build_files``) and one
``cslstm-mat`` export, which pays it once.
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

import model.shards as shards
from ngsim_pipeline.build import build
from ngsim_pipeline.params import CSLSTM_PRESET, BuildParams
from ngsim_pipeline.synth import synthesize

OUT = Path("bench-out/verify")
SITES = (
    ("us-101", "trajectories-0750am-0805am.txt"),
    ("us-101", "trajectories-0805am-0820am.txt"),
    ("us-101", "trajectories-0820am-0835am.txt"),
    ("i-80", "trajectories-0400-0415.txt"),
    ("i-80", "trajectories-0500-0515.txt"),
    ("i-80", "trajectories-0515-0530.txt"),
)


def make_build(preset: str, minutes: float, recordings: int) -> Path:
    """The synthetic build (made once, reused when its folder is there)."""
    out = OUT / f"{preset}-{recordings}x{minutes:g}min"
    if (out / "manifest.json").is_file():
        return out
    raw = OUT / f"raw-{recordings}x{minutes:g}min"
    shutil.rmtree(raw, ignore_errors=True)
    raw.mkdir(parents=True)
    for seed, (site, name) in enumerate(SITES[:recordings]):
        synthesize(raw / name, location=site, minutes=minutes, seed=seed)
    params = CSLSTM_PRESET if preset == "cslstm" else BuildParams()
    build([raw], out, params=params, progress=False)
    return out


def check_seconds(root: Path) -> tuple[float, int]:
    """Seconds to verify every file of the build once (nothing cached), and its bytes."""
    shards._VERIFIED.clear()
    t0 = time.perf_counter()
    files = shards.shard_files(root)
    if (root / "tracks").is_dir():
        files += shards.track_files(root)
    return time.perf_counter() - t0, sum(f.stat().st_size for f in files)


def main() -> None:
    """Print the check's cost beside an epoch's and an evaluation's."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--preset", default="stp", choices=("stp", "cslstm"))
    parser.add_argument("--minutes", type=float, default=15.0)
    parser.add_argument("--recordings", type=int, default=1)
    parser.add_argument(
        "--export-only", action="store_true", help="time the check and the export, no epoch"
    )
    args = parser.parse_args()
    if args.export_only and args.preset != "cslstm":
        parser.error("--export-only needs --preset cslstm")
    root = make_build(args.preset, args.minutes, args.recordings)
    check_seconds(root)  # warm the page cache, as a build just written or read is
    checks = sorted(check_seconds(root)[0] for _ in range(5))
    check_s, size = checks[2], check_seconds(root)[1]
    print(f"build {root}: {size / 1e6:.1f} MB of shards and tracks")
    print(f"check (median of 5): {check_s:.3f} s ({size / 1e6 / check_s:.0f} MB/s)")
    if not args.export_only:
        from model.evaluate import evaluate
        from model.train import train

        run = OUT / f"run-{root.name}"
        shutil.rmtree(run, ignore_errors=True)
        shards._VERIFIED.clear()
        t0 = time.perf_counter()
        train(root, run, "gr", epochs=1, batch_size=64)
        epoch_s = time.perf_counter() - t0
        shards._VERIFIED.clear()
        t0 = time.perf_counter()
        evaluate([run], split="val")
        evaluate_s = time.perf_counter() - t0
        share, of_evaluate = 100 * check_s / epoch_s, 100 * check_s / evaluate_s
        print(f"train, one epoch:    {epoch_s:.2f} s, the check {share:.1f}% of it")
        print(f"evaluate:            {evaluate_s:.2f} s, the check {of_evaluate:.1f}%")
    if args.preset == "cslstm":
        from ngsim_pipeline.export import export
        from ngsim_pipeline.verify import verify_build_files

        def export_check_s() -> float:
            t0 = time.perf_counter()
            verify_build_files(root)
            return time.perf_counter() - t0

        verify_s = sorted(export_check_s() for _ in range(5))[2]
        t0 = time.perf_counter()
        export(root, OUT / f"export-{root.name}", "cslstm-mat", force=True)
        export_s = time.perf_counter() - t0
        print(f"export's check (median of 5): {verify_s:.3f} s")
        print(f"export:              {export_s:.2f} s, the check {100 * verify_s / export_s:.1f}%")


if __name__ == "__main__":
    main()
