"""Benchmark CS-LSTM(M) training throughput: the native loader against the released one.

One network, one training step (Adam 1e-3, masked MSE on the means plus the two manoeuvre
cross-entropies, gradient norm clipped at 10, batch 128), fed by two loaders in the same
run on the same machine:

- native: :class:`model.cslstm.data.CslstmSplit` (vectorised numpy over the build's files),
  its batch put in the released tensor layout, in the training process;
- released: a port of the released ``ngsimDataset.__getitem__`` and ``collate_fn`` over the
  exported ``TrainSet.mat`` (benchmarks/_ngsim_dataset_port.py), through
  ``DataLoader(num_workers=2, shuffle=True)``, as the released ``train.py`` reads.

It reports samples/s and the share of the epoch spent waiting for data (the time in
``next()`` and the layout; goal: under 5 % with the native loader), over the same
``--batches`` batches of each. The network is a parameter: ``--network module:factory``
names a zero-argument callable returning a module called as the released
``highwayNet(hist, nbrs, mask, lat_enc, lon_enc)`` that returns ``(fut_pred, lat_pred,
lon_pred)`` in training mode; by default this project's CS-LSTM(M)
(:class:`model.cslstm.networks.HighwayNet`, 194,954 parameters, checked) through an adapter
to the released tensor layout.

    python benchmarks/bench_cslstm_train.py [--minutes 1] [--batches 60] [--network M:F]
"""

from __future__ import annotations

import argparse
import importlib
import os
import resource
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np
import torch
from torch import nn

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from _goals import GoalRow, load_average, save_rows  # noqa: E402
from _ngsim_dataset_port import NgsimDatasetPort, native_tensors  # noqa: E402

GOAL_DATA_SHARE = 0.05  # issue 19, point 6
#: Parameters of CS-LSTM(M) at the released sizes.
CSLSTM_M_PARAMETERS = 194_954


class ReleasedLayout(nn.Module):
    """This project's CS-LSTM(M) (:class:`model.cslstm.networks.HighwayNet`) called as the
    released ``highwayNet``: time-major tensors in, ``(fut_pred, lat_pred, lon_pred)`` out."""

    def __init__(self) -> None:
        super().__init__()
        from model.cslstm.networks import HighwayNet

        self.net = HighwayNet("cslstm-m")

    def forward(self, hist, nbrs, mask, lat_enc, lon_enc):  # noqa: ANN001, ANN201
        """Training mode: the true manoeuvres condition the decoder."""
        cells = mask[..., 0].bool()  # the released mask repeats each cell over 64 channels
        out = self.net(hist.transpose(0, 1), nbrs.transpose(0, 1), cells, lat_enc, lon_enc)
        return out.mean[:, 0].transpose(0, 1), out.lat_pred, out.lon_pred


def load_network(spec: str | None) -> Callable[[], nn.Module]:
    """``module:factory`` as a callable (this project's CS-LSTM(M) when ``spec`` is None)."""
    if spec is None:
        return ReleasedLayout
    module, _, name = spec.partition(":")
    return getattr(importlib.import_module(module), name)


def step_loss(net: nn.Module, batch: tuple[torch.Tensor, ...]) -> torch.Tensor:
    """Masked MSE on the means plus the manoeuvre cross-entropies (released ``train.py``)."""
    hist, nbrs, mask, lat_enc, lon_enc, fut, op_mask = batch
    fut_pred, lat_pred, lon_pred = net(hist, nbrs, mask, lat_enc, lon_enc)
    d2 = (fut_pred[..., :2] - fut).square() * op_mask
    mse = d2.sum() / op_mask.sum().clamp(min=1)
    bce = nn.functional.binary_cross_entropy
    return mse + bce(lat_pred, lat_enc) + bce(lon_pred, lon_enc)


def time_epoch(net: nn.Module, batches: Iterable, device: torch.device, limit: int) -> dict:
    """Train over ``limit`` batches: samples/s and the share of the time spent on data."""
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    net.train()
    seen, data_s, steps = 0, 0.0, 0
    it = iter(batches)
    started = time.perf_counter()
    while steps < limit:
        t0 = time.perf_counter()
        try:
            batch = next(it)
        except StopIteration:
            break
        batch = tuple(t.to(device, non_blocking=True) for t in batch)
        data_s += time.perf_counter() - t0
        optimizer.zero_grad(set_to_none=True)
        loss = step_loss(net, batch)
        loss.backward()
        nn.utils.clip_grad_norm_(net.parameters(), 10.0)
        optimizer.step()
        float(loss.detach())  # the released loop reads the loss each step (and it syncs a GPU)
        seen += batch[0].shape[1]
        steps += 1
    total = time.perf_counter() - started
    return {"samples": seen, "seconds": total, "per_s": seen / total, "data_share": data_s / total}


def native_batches(split: object, batch_size: int, seed: int) -> Iterable:
    """Shuffled batches of the native loader, in the released layout."""
    rows = np.random.default_rng(seed).permutation(len(split))
    for start in range(0, len(rows), batch_size):
        yield native_tensors(split.batch(rows[start : start + batch_size]))


def make_build(workdir: Path, minutes: float) -> tuple[Path, Path]:
    """A CS-LSTM build of two synthetic recordings and its `.mat` export (cached)."""
    from ngsim_pipeline.build import build
    from ngsim_pipeline.params import CSLSTM_PRESET
    from ngsim_pipeline.synth import synthesize
    from ngsim_pipeline.tasks.cslstm.export import export_cslstm_mat

    out, mats = workdir / f"build-{minutes:g}min", workdir / f"mat-{minutes:g}min"
    if not (out / "manifest.json").is_file():
        raw = workdir / f"raw-{minutes:g}min"
        raw.mkdir(parents=True, exist_ok=True)
        synthesize(raw / "trajectories-0805am-0820am.txt", location="us-101", minutes=minutes)
        synthesize(raw / "trajectories-0500-0515.txt", location="i-80", minutes=minutes, seed=1)
        build([raw], out, params=CSLSTM_PRESET, force=True, progress=False)
    if not (mats / "TrainSet.mat").is_file():
        export_cslstm_mat(out, mats, force=True)
    return out, mats


def check_same_batch(split: object, port: NgsimDatasetPort) -> None:
    """The two loaders give the same tensors for the same rows (so the race is fair)."""
    rows = np.arange(min(64, len(split)))
    native = native_tensors(split.batch(rows))
    released = NgsimDatasetPort.collate([port[int(r)] for r in rows])
    names = ("hist", "nbrs", "mask", "lat_enc", "lon_enc", "fut", "op_mask")
    for name, a, b in zip(names, native, released, strict=True):
        if a.shape != b.shape or not torch.allclose(a.float(), b.float(), atol=1e-4):
            raise SystemExit(f"native and released loaders differ on {name}")


def main() -> None:
    """Run both loaders through the same training steps and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=1.0)
    parser.add_argument("--workdir", type=Path, default=Path("bench-out/cslstm-train"))
    parser.add_argument("--build", type=Path, help="a --preset cslstm build (default: made)")
    parser.add_argument("--mat", type=Path, help="its exported TrainSet.mat")
    parser.add_argument("--batches", type=int, default=60, help="batches timed per loader")
    parser.add_argument("--batch-size", type=int, default=128)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (0: default)")
    parser.add_argument(
        "--network", help="module:factory of the network (default: this project's CS-LSTM(M))"
    )
    args = parser.parse_args()

    from torch.utils.data import DataLoader

    from model.cslstm.data import CslstmSplit

    if args.threads:
        torch.set_num_threads(args.threads)
    device = torch.device(args.device)
    if args.build is None:
        args.workdir.mkdir(parents=True, exist_ok=True)
        args.build, mats = make_build(args.workdir, args.minutes)
        args.mat = args.mat or mats / "TrainSet.mat"
    if args.mat is None:
        raise SystemExit("--build needs --mat (its exported TrainSet.mat)")
    split = CslstmSplit(args.build, "train")
    port = NgsimDatasetPort(args.mat)
    check_same_batch(split, port)
    factory = load_network(args.network)
    torch.manual_seed(0)
    net = factory().to(device)
    parameters = sum(p.numel() for p in net.parameters())
    if args.network is None and parameters != CSLSTM_M_PARAMETERS:
        raise SystemExit(f"CS-LSTM(M) has {parameters:,} parameters, not {CSLSTM_M_PARAMETERS:,}")
    initial = {k: v.clone() for k, v in net.state_dict().items()}

    loader = DataLoader(
        port,
        batch_size=args.batch_size,
        shuffle=True,
        num_workers=args.workers,
        collate_fn=NgsimDatasetPort.collate,
        generator=torch.Generator().manual_seed(0),
    )
    figures = {}
    for name, batches in (
        ("native", native_batches(split, args.batch_size, 0)),
        (f"released, {args.workers} workers", loader),
    ):
        net.load_state_dict(initial)
        figures[name] = time_epoch(net, batches, device, args.batches)
    native = figures["native"]

    print(
        f"CS-LSTM(M) {'(model.cslstm)' if args.network is None else args.network} "
        f"({parameters:,} parameters), batch {args.batch_size}, {device}, "
        f"{torch.get_num_threads()} torch thread(s), {os.cpu_count()} CPUs; "
        f"{len(split):,} training samples, {args.batches} batches timed per loader"
    )
    print(f"{'loader':24s}{'samples/s':>12s}{'data share':>12s}{'seconds':>10s}")
    for name, f in figures.items():
        print(f"{name:24s}{f['per_s']:>12,.0f}{100 * f['data_share']:>11.1f}%{f['seconds']:>10.1f}")
    released = figures[f"released, {args.workers} workers"]
    print(f"native / released throughput: {native['per_s'] / released['per_s']:.2f}x")
    epoch_s = len(split) / native["per_s"]
    save_rows(
        "cslstm-train",
        [
            GoalRow(
                benchmark="cslstm train",
                case=f"CS-LSTM(M) epoch ({len(split):,} samples)",
                floor_s=len(split) / released["per_s"],
                measured_s=epoch_s,
                peak_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                goal=f"data < {100 * GOAL_DATA_SHARE:g} % of the epoch",
                met=native["data_share"] < GOAL_DATA_SHARE,
            )
        ],
        load_average(),
    )


if __name__ == "__main__":
    main()
