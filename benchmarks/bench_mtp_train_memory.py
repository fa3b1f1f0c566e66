"""Benchmark the memory of an MTP training epoch: shards read lazily vs. the whole build.

MTP samples are big (``hist`` alone is 33 x 16 x 2 float32, 4.2 kB), and the 15-minute
synthetic build has 981 k of them: 5.2 GB of arrays. ``model.mtp.data.MtpBuild`` keeps
about 30 bytes a sample in memory and reads row groups chunk by chunk, so an epoch should
need a chunk's memory plus the index, not the build's. Three fresh processes, on one MTP
build of a ``--minutes`` synthetic US-101 recording:

- **imports**: torch, torch-geometric, pyarrow and the model package, nothing read;
- **whole build**: ``MtpShards(build).data``, every array in memory (the old loader's way);
- **one epoch**: ``model.train.train(build, run, epochs=1)``: training and validation
  through the lazy loader, as ``ngsim train`` runs it.

The whole build is measured on the build and on its first half (the same rows, half of
them): the growth per sample is the difference of the peaks over the difference of the
samples. An epoch holds one chunk of each split, which grows with the build until a
split fills a chunk (``CHUNK_ROWS``, 32,768 samples; the 981 k build's splits do), so its
growth per sample is measured with chunks of one row group (8,192 samples, full in both
builds), and the extrapolation to the 981,329 samples of the 15-minute build is the
default-chunk peak on the build plus that growth (goal: an epoch under 4 GB).

    python benchmarks/bench_mtp_train_memory.py [--minutes 3] [--model gr]
                                                [--workdir bench-out/mtp-train]
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from _measure import in_child
from bench_build import make_inputs

#: Samples of the 15-minute synthetic MTP build (docs/models.md, Table II).
FULL_BUILD_SAMPLES = 981_329

IMPORTS = """
import time
started = time.perf_counter()
import pyarrow.parquet, torch, torch_geometric
import model.mtp.data, model.train
_result = {"seconds": time.perf_counter() - started}
"""

WHOLE = """
import time
import torch
torch.set_num_threads(1)
from model.mtp.data import MtpShards
started = time.perf_counter()
data = MtpShards({build!r}).data
_result = {{"seconds": time.perf_counter() - started, "samples": data.num_samples,
           "array_mb": sum(t.numel() * t.element_size() for t in (data.hist, data.fut,
           data.hist_mask, data.fut_mask, data.node_slots, data.node_ids)) / 2**20}}
"""

EPOCH = """
import time
import model.mtp.data
from model.train import train
if {chunk_rows}:
    model.mtp.data.CHUNK_ROWS = {chunk_rows}
started = time.perf_counter()
result = train({build!r}, {run!r}, model={model!r}, epochs=1, batch_size=32, threads=1)
row = result.history[-1]
_result = {{"seconds": time.perf_counter() - started, "samples_per_s": row["samples_per_s"],
           "val_rmse_5s": row["val_rmse_5s"]}}
"""


def make_mtp_build(workdir: Path, minutes: float) -> Path:
    """The MTP build of a synthetic recording, made once and cached under ``workdir``."""
    out = workdir / f"build-mtp-{minutes:g}min"
    if (out / "manifest.json").is_file():
        return out
    paths = make_inputs(workdir, minutes, 1)
    code = (
        "from ngsim_pipeline.build import build\n"
        "from ngsim_pipeline.params import PRESETS\n"
        f"build({paths!r}, {str(out)!r}, params=PRESETS['paper-mtp'], force=True, "
        "progress=True)\n_result = {'seconds': 0.0}\n"
    )
    in_child(code)
    return out


def first_half(build: Path, out: Path) -> Path:
    """A copy of ``build`` holding its first half of rows, written row group by row group."""
    import pyarrow.parquet as pq

    from model.shards import shard_files

    if (out / "manifest.json").is_file():
        return out
    (out / "shards").mkdir(parents=True, exist_ok=True)
    files = [pq.ParquetFile(p) for p in shard_files(build)]
    total = sum(f.metadata.num_rows for f in files)
    left = total // 2
    writer = None
    for f in files:
        for g in range(f.num_row_groups):
            if left <= 0:
                break
            table = f.read_row_group(g)
            table = table.slice(0, min(left, table.num_rows))
            left -= table.num_rows
            if writer is None:
                writer = pq.ParquetWriter(out / "shards" / "part-00000.parquet", table.schema)
            writer.write_table(table)
    if writer is not None:
        writer.close()
    shutil.copy(build / "manifest.json", out / "manifest.json")
    return out


def whole_build(build: Path) -> tuple[int, float]:
    """Samples and peak MB of reading every array of ``build`` into memory."""
    whole = in_child(WHOLE.format(build=str(build)))
    print(
        f"  {build.name}: {whole.result['samples']:,} samples (arrays "
        f"{whole.result['array_mb']:,.0f} MB): whole build in memory {whole.peak_rss_mb:,.0f} MB",
        flush=True,
    )
    return whole.result["samples"], whole.peak_rss_mb


def epoch(build: Path, run: Path, model: str, chunk_rows: int) -> float:
    """Peak MB of one training epoch (with validation) on ``build``."""
    shutil.rmtree(run, ignore_errors=True)
    m = in_child(EPOCH.format(build=str(build), run=str(run), model=model, chunk_rows=chunk_rows))
    shutil.rmtree(run, ignore_errors=True)
    print(
        f"  {build.name}, chunks of {chunk_rows or 'CHUNK_ROWS'}: epoch {m.peak_rss_mb:,.0f} MB "
        f"in {m.seconds:,.0f} s ({m.result['samples_per_s']:,.0f} samples/s)",
        flush=True,
    )
    return m.peak_rss_mb


def main() -> None:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=3.0)
    parser.add_argument("--model", default="gr")
    parser.add_argument("--workdir", type=Path, default=Path("bench-out/mtp-train"))
    args = parser.parse_args()
    args.workdir.mkdir(parents=True, exist_ok=True)
    build = make_mtp_build(args.workdir, args.minutes)
    half = first_half(build, args.workdir / f"{build.name}-half")
    run = args.workdir / "run"

    imports = in_child(IMPORTS)
    print(f"imports alone: {imports.peak_rss_mb:,.0f} MB")
    n1, whole1 = whole_build(half)
    n2, whole2 = whole_build(build)
    small1 = epoch(half, run, args.model, 8192)
    small2 = epoch(build, run, args.model, 8192)
    default2 = epoch(build, run, args.model, 0)
    print(f"{'':<28}{'B/sample':>10}{'at 981 k (MB)':>16}")
    rows = (
        ("whole build in memory", whole1, whole2, whole2),
        ("one epoch, lazy", small1, small2, default2),
    )
    for name, small, big, base in rows:
        slope = (big - small) * 2**20 / (n2 - n1)
        full = base + slope * (FULL_BUILD_SAMPLES - n2) / 2**20
        print(f"{name:<28}{slope:>10,.0f}{full:>16,.0f}")
    print(f"goal: one epoch of the 981 k-sample build under 4,096 MB; model {args.model}")


if __name__ == "__main__":
    main()
