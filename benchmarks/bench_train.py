"""Benchmark GR training throughput: shard tensors vs. the released code's per-sample files.

One epoch of GR on the CPU over the same training samples, two ways:

- **shards**: this project's loader, ``model.stp.data.StarGraphLoader`` (whole-build tensors,
  one vectorised gather and ``edge_index`` per batch);
- **per-sample files**: the released code's way, one ``torch.save`` file per sample read
  by a ``torch_geometric.data.Dataset`` through ``torch_geometric.loader.DataLoader``
  (which builds a ``Data`` per sample and collates them with ``Batch.from_data_list``).

Both feed the same network, optimiser and loss, so the difference is the data path. It
prints samples/s and the share of the epoch spent waiting for batches (goal: under 5 %
for the shards). The build is a synthetic 15-minute US-101 recording built by
``ngsim build`` (cached in the workdir), or ``--data DIR``.

    python benchmarks/bench_train.py [--data DIR] [--samples 20000] [--batch-size 32]
                                     [--workers 0] [--threads 1] [--workdir bench-out/train]
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

import torch

from model.metrics import weighted_mse
from model.networks import GNNRNN
from model.stp.data import StarGraphLoader, StarGraphShards


def make_build(workdir: Path, minutes: float) -> Path:
    """A synthetic recording and its build, made once and cached under ``workdir``."""
    from ngsim_pipeline.build import build
    from ngsim_pipeline.synth import SynthConfig, simulate, write_recording

    out = workdir / f"build-{minutes:g}min"
    if (out / "manifest.json").is_file():
        return out
    raw = workdir / f"raw-{minutes:g}min" / "trajectories-0750am-0805am.csv"
    raw.parent.mkdir(parents=True, exist_ok=True)
    if not raw.exists():
        write_recording(simulate(SynthConfig(minutes=minutes)), raw, fmt="csv")
    build([raw], out, force=True, progress=False)
    return out


def write_sample_files(shards: StarGraphShards, index: torch.Tensor, folder: Path) -> float:
    """One ``torch.save`` file per sample, as the released preprocessing writes them."""
    from torch_geometric.data import Data

    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    started = time.perf_counter()
    for i, row in enumerate(index.tolist()):
        d = shards[row]
        torch.save(Data(node_feature=d.x, edge_index=d.edge_index, y=d.y), folder / f"stp_{i}.pt")
    return time.perf_counter() - started


def released_loader(folder: Path, batch_size: int, workers: int, seed: int):
    """The released ``STP_GR_Dataset`` + PyG ``DataLoader``: one ``torch.load`` per sample."""
    from torch_geometric.data import Dataset
    from torch_geometric.loader import DataLoader

    class PerSampleFiles(Dataset):
        def __init__(self, root: Path) -> None:
            self.names = sorted(p.name for p in root.glob("stp_*.pt"))
            self.folder = root
            super().__init__()

        def len(self) -> int:
            return len(self.names)

        def get(self, idx: int):
            item = torch.load(self.folder / self.names[idx], weights_only=False)
            item.x = item.node_feature.float()
            item.y = item.y.float()
            return item

    g = torch.Generator().manual_seed(seed)
    return DataLoader(
        PerSampleFiles(folder),
        batch_size=batch_size,
        shuffle=True,
        num_workers=workers,
        generator=g,
    )


def one_epoch(batches, num_batches: int, to_inputs) -> dict[str, float]:
    """Train GR for one pass over ``batches``; time spent getting batches vs. in total."""
    torch.manual_seed(0)
    net = GNNRNN("gr")
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    it = iter(batches)
    data_s, seen = 0.0, 0
    started = time.perf_counter()
    for _ in range(num_batches):
        t = time.perf_counter()
        x, edge_index, target, y = to_inputs(next(it))
        data_s += time.perf_counter() - t
        opt.zero_grad(set_to_none=True)
        loss = weighted_mse(net(x, edge_index, target), y)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
        opt.step()
        seen += y.shape[0]
    total = time.perf_counter() - started
    return {"samples": seen, "seconds": total, "data_s": data_s, "rate": seen / total}


def main() -> None:
    """Run the benchmark and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, help="a build folder (default: synthesise one)")
    parser.add_argument("--minutes", type=float, default=15.0)
    parser.add_argument("--samples", type=int, default=20_000, help="samples per epoch")
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--workers", type=int, default=0, help="DataLoader workers (released)")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads (as train)")
    parser.add_argument("--workdir", type=Path, default=Path("bench-out/train"))
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    data_dir = args.data or make_build(args.workdir, args.minutes)
    started = time.perf_counter()
    shards = StarGraphShards(data_dir)
    load_s = time.perf_counter() - started
    data = shards.data
    # a data-path benchmark: every split's samples will do, as many as asked for
    index = torch.arange(data.num_samples)[: args.samples]
    n = int(index.numel())
    print(
        f"build {data_dir}: {data.num_samples:,} samples read in {load_s:.2f} s; "
        f"training on {n:,}, batch {args.batch_size}, {torch.get_num_threads()} threads"
    )

    loader = StarGraphLoader(
        data, index, args.batch_size, shuffle=True, generator=torch.Generator().manual_seed(0)
    )
    ours = one_epoch(loader, len(loader), lambda b: (b.x, b.edge_index, b.target_index, b.y))

    files = args.workdir / "per-sample-files"
    write_s = write_sample_files(shards, index, files)
    released = released_loader(files, args.batch_size, args.workers, seed=0)

    def pyg_inputs(b):
        return b.x, b.edge_index, b.ptr[:-1], b.y.view(-1, data.future_points, 2)

    theirs = one_epoch(released, len(released), pyg_inputs)

    print(
        f"per-sample files: {n:,} written in {write_s:.1f} s "
        f"({sum(p.stat().st_size for p in files.iterdir()) / 2**20:.0f} MiB)"
    )
    print(f"{'loader':<32}{'samples/s':>12}{'epoch s':>10}{'data s':>9}{'data share':>12}")
    for name, r in (
        ("shards (StarGraphLoader)", ours),
        (f"per-sample files (workers={args.workers})", theirs),
    ):
        print(
            f"{name:<32}{r['rate']:>12,.0f}{r['seconds']:>10.1f}{r['data_s']:>9.2f}"
            f"{100 * r['data_s'] / r['seconds']:>11.1f}%"
        )
    print(
        f"speed-up of the epoch: {theirs['seconds'] / ours['seconds']:.2f}x; "
        f"data time: {theirs['data_s'] / max(ours['data_s'], 1e-9):.0f}x less"
    )
    shutil.rmtree(files)  # tens of thousands of small files are not worth keeping


if __name__ == "__main__":
    main()
