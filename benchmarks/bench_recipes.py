"""Benchmark the training recipes: the README's recipe comparison, Table I and the MTP table.

Everything on synthetic recordings made by ``ngsim synth`` (cached in the workdir):

- **recipes**: GR after ``--epochs`` epochs on a 15-minute STP build (random split), the
  paper's recipe, the default, and the default with one ingredient changed at a time;
- **table1**: R, G, GR and CV (RMSE in m at 1-5 s) as mean ± std over ``--seeds`` seeds,
  for ``--recipe default`` and ``--recipe paper``, on the paper's ``--split random`` (val,
  10,000 samples) and on ``--split vehicle`` (held-out test vehicles: no leak);
- **mtp**: GR against CV after ``--mtp-epochs`` epochs on an MTP build of a 5-minute
  recording (an ego every ``--mtp-frame-step`` frames, 10 s), both recipes.

Each training runs in its own process (one torch thread, ``nice``), ``--workers`` at a
time; a run folder that is already finished is not trained again, so the command can be
stopped and run again. Results go to ``WORKDIR/results.jsonl``; the tables are printed
from it at the end (``--report`` prints them without training).

    python benchmarks/bench_recipes.py [--workdir bench-out/recipes] [--epochs 5] [--seeds 3]
        [--models r,g,gr] [--parts recipes,table1,mtp] [--workers 2] [--report]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, replace
from pathlib import Path

from model.recipe import RECIPES

#: The default recipe with one ingredient changed: what each ingredient is worth.
VARIANTS = {
    "default, constant lr 1e-3": {"schedule": "constant", "lr": 1e-3},
    "default, the task's loss (20 dx² + 0.5 dy², ft)": {"loss": "task"},
    "default, not offset from CV": {"offset_baseline": False},
    "offset from CV only (raw ft, constant 1e-3, task loss)": {
        "standardise": False,
        "schedule": "constant",
        "lr": 1e-3,
        "loss": "task",
    },
}


def make_builds(workdir: Path, mtp_frame_step: int) -> dict[str, Path]:
    """The 15-minute STP builds (both splits) and the 5-minute MTP build, made once."""
    from ngsim_pipeline.build import build
    from ngsim_pipeline.params import PRESETS
    from ngsim_pipeline.synth import synthesize

    builds = {
        "random": workdir / "b15",
        "vehicle": workdir / "b15v",
        "mtp": workdir / f"m5-step{mtp_frame_step}",
    }
    raw15, raw5 = workdir / "s15", workdir / "s5"
    if not all((b / "manifest.json").is_file() for b in builds.values()):
        for raw, minutes in ((raw15, 15.0), (raw5, 5.0)):
            if not any(raw.glob("*.txt")):
                raw.mkdir(parents=True, exist_ok=True)
                synthesize(raw, minutes=minutes, seed=0, fmt="txt")
    paper = PRESETS["paper"]
    plans = {
        "random": ([raw15], paper),
        # held-out vehicles: validation picks the best epoch, the test split is the table's
        "vehicle": ([raw15], paper.replace(split="vehicle", val_size=5000, test_size=5000)),
        "mtp": ([raw5], PRESETS["paper-mtp"].replace(mtp_frame_step=mtp_frame_step)),
    }
    for name, (inputs, params) in plans.items():
        if not (builds[name] / "manifest.json").is_file():
            print(f"building {builds[name]}", flush=True)
            files = sorted(p for d in inputs for p in d.glob("*.txt"))
            build(files, builds[name], params=params, force=True, progress=False)
    return builds


def plan(args: argparse.Namespace, builds: dict[str, Path]) -> list[dict]:
    """Every training of the chosen parts, the most informative first."""
    runs = Path(args.workdir) / "runs"
    parts = args.parts.split(",")
    models = args.models.split(",")

    def job(part: str, split: str, recipe: str, model: str, seed: int, name: str) -> dict:
        build = builds["mtp" if part == "mtp" else split]
        epochs = args.mtp_epochs if part == "mtp" else args.epochs
        return {
            "part": part,
            "build": str(build),
            "split": split,
            "recipe": recipe,
            "model": model,
            "seed": seed,
            "epochs": epochs,
            "run": str(runs / name),
        }

    def table1(model: str, seed: int) -> list[dict]:
        return [
            job("table1", split, recipe, model, seed, f"{split}-{recipe}-{model}-s{seed}")
            for split in ("random", "vehicle")
            for recipe in ("default", "paper")
        ]

    jobs: list[dict] = []
    mtp = builds["mtp"].name
    if "mtp" in parts:
        jobs.append(job("mtp", "random", "default", "gr", 0, f"{mtp}-default-gr-s0"))
    if "table1" in parts and "gr" in models:
        jobs += [j for seed in range(args.seeds) for j in table1("gr", seed)]
    elif "recipes" in parts:
        jobs += [j for j in table1("gr", 0) if j["split"] == "random"]
    if "mtp" in parts:
        jobs.append(job("mtp", "random", "paper", "gr", 0, f"{mtp}-paper-gr-s0"))
    if "recipes" in parts:
        for i, (label, change) in enumerate(VARIANTS.items()):
            variant = job("recipes", "random", label, "gr", 0, f"variant-{i}")
            fields = replace(RECIPES["default"], name=f"variant-{i}", **change)
            jobs.append({**variant, "recipe_fields": asdict(fields)})
    if "table1" in parts:
        for model in (m for m in models if m != "gr"):
            jobs += [j for seed in range(args.seeds) for j in table1(model, seed)]
    return jobs


# One training and its evaluation, in a fresh process (one thread): prints one JSON line.
_CHILD = """
import json, sys, time
import torch
torch.set_num_threads(1)
from model.evaluate import evaluate
from model.recipe import Recipe
from model.train import train
job = json.loads(sys.argv[1])
recipe = Recipe(**job["recipe_fields"]) if "recipe_fields" in job else job["recipe"]
t0 = time.perf_counter()
result = train(job["build"], job["run"], model=job["model"], epochs=job["epochs"],
               seed=job["seed"], recipe=recipe)
seconds = time.perf_counter() - t0
ev = evaluate([job["run"]])
rows = {r.label: r.rmse_m for r in ev.results}
print(json.dumps({**job, "split_evaluated": ev.split, "samples": ev.num_samples,
                  "model_rmse": rows[next(iter(rows))], "cv_rmse": rows["CV"],
                  "best_epoch": result.best_epoch, "train_s": seconds}))
"""


def claim(run: Path) -> bool:
    """Take the run for this runner (False when a live process of another runner has it)."""
    lock = run.with_name(run.name + ".lock")
    lock.parent.mkdir(parents=True, exist_ok=True)
    try:
        holder = int(lock.read_text(encoding="utf-8").strip() or 0)
        os.kill(holder, 0)  # raises when that process is gone
        return False
    except (FileNotFoundError, ProcessLookupError, ValueError):
        pass
    lock.write_text(str(os.getpid()), encoding="utf-8")
    return True


def run_job(job: dict, results: Path) -> dict | None:
    """Train and evaluate one job in a child process; append its line to ``results``.

    Several runners may work through the same plan at once: each skips the runs another
    one holds (a lock file beside the run folder naming its process).
    """
    if not claim(Path(job["run"])):
        return None
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = ["nice", "-n", "10", sys.executable, "-c", _CHILD, json.dumps(job)]
    started = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    if proc.returncode:
        print(f"FAILED {job['run']}:\n{proc.stderr[-1500:]}", flush=True)
        return None
    line = proc.stdout.strip().splitlines()[-1]
    with results.open("a", encoding="utf-8") as f:
        f.write(line + "\n")
    row = json.loads(line)
    print(
        f"done {Path(job['run']).name}: {' '.join(f'{v:.2f}' for v in row['model_rmse'])} "
        f"(CV {' '.join(f'{v:.2f}' for v in row['cv_rmse'])}) "
        f"in {time.perf_counter() - started:.0f}s",
        flush=True,
    )
    return row


def load_results(results: Path) -> list[dict]:
    """The finished jobs (the last line of each run folder counts)."""
    rows: dict[str, dict] = {}
    if results.is_file():
        for line in results.read_text(encoding="utf-8").splitlines():
            if line.strip():
                row = json.loads(line)
                rows[row["run"]] = row
    return list(rows.values())


def _fmt(values: list[list[float]]) -> list[str]:
    """Mean ± std per horizon (std over seeds; just the value for one seed)."""
    cells = []
    for h in range(len(values[0])):
        column = [v[h] for v in values]
        if len(column) > 1:
            cells.append(f"{statistics.mean(column):.2f} ± {statistics.stdev(column):.2f}")
        else:
            cells.append(f"{column[0]:.2f}")
    return cells


def report(rows: list[dict]) -> str:
    """The three tables, in Markdown."""
    out = []
    head = "| {} | 1 s | 2 s | 3 s | 4 s | 5 s |\n| --- | --- | --- | --- | --- | --- |"
    by_run = {Path(r["run"]).name: r for r in rows}
    recipes = [r for r in rows if r["part"] == "recipes"]
    base = [by_run.get(f"random-{k}-gr-s0") for k in ("paper", "default")]
    if recipes or any(base):
        out.append("Recipe comparison: GR, seed 0, random split (val), RMSE (m)\n")
        out.append(head.format("recipe"))
        for r in [b for b in base if b] + recipes:
            cells = " | ".join(f"{v:.2f}" for v in r["model_rmse"])
            out.append(f"| {r['recipe']} (epoch {r['best_epoch']}/{r['epochs']}) | {cells} |")
        cv = (base[0] or base[1] or recipes[0])["cv_rmse"]
        out.append(f"| CV | {' | '.join(f'{v:.2f}' for v in cv)} |\n")
    table = [r for r in rows if r["part"] == "table1"]
    for split in ("random", "vehicle"):
        group = [r for r in table if r["split"] == split]
        if not group:
            continue
        first = group[0]
        out.append(
            f"Table I, --split {split} ({first['split_evaluated']}, {first['samples']:,} "
            f"samples), {first['epochs']} epochs, RMSE (m), mean ± std over seeds\n"
        )
        out.append(head.format("model (recipe, seeds)"))
        for recipe in ("default", "paper"):
            for model in ("r", "g", "gr"):
                cell = [r for r in group if r["recipe"] == recipe and r["model"] == model]
                if cell:
                    values = _fmt([r["model_rmse"] for r in cell])
                    out.append(
                        f"| {model.upper()} ({recipe}, {len(cell)}) | {' | '.join(values)} |"
                    )
        out.append(f"| CV | {' | '.join(f'{v:.2f}' for v in first['cv_rmse'])} |\n")
    mtp = [r for r in rows if r["part"] == "mtp"]
    if mtp:
        out.append(
            f"MTP: GR after {mtp[0]['epochs']} epochs ({mtp[0]['split_evaluated']}, "
            f"{mtp[0]['samples']:,} samples), RMSE (m) over targets\n"
        )
        out.append(head.format("model"))
        for r in mtp:
            cells = " | ".join(f"{v:.2f}" for v in r["model_rmse"])
            out.append(f"| GR ({r['recipe']}, epoch {r['best_epoch']}) | {cells} |")
        out.append(f"| CV | {' | '.join(f'{v:.2f}' for v in mtp[0]['cv_rmse'])} |\n")
    return "\n".join(out)


def main() -> None:
    """Parse the options, train what is not finished yet, print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--workdir", default="bench-out/recipes")
    parser.add_argument("--epochs", type=int, default=5)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--models", default="r,g,gr")
    parser.add_argument("--parts", default="recipes,table1,mtp")
    parser.add_argument("--mtp-epochs", type=int, default=20)
    parser.add_argument("--mtp-frame-step", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--start", type=int, default=0, help="skip the first jobs of the plan (a second runner)"
    )
    parser.add_argument("--report", action="store_true", help="only print the tables")
    args = parser.parse_args()
    workdir = Path(args.workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    results = workdir / "results.jsonl"
    if not args.report:
        builds = make_builds(workdir, args.mtp_frame_step)
        done = {r["run"] for r in load_results(results)}
        jobs = [j for j in plan(args, builds)[args.start :] if j["run"] not in done]
        print(f"{len(jobs)} trainings to run, {args.workers} at a time", flush=True)
        with ThreadPoolExecutor(args.workers) as pool:
            list(pool.map(lambda j: run_job(j, results), jobs))
    print(report(load_results(results)))


if __name__ == "__main__":
    main()
