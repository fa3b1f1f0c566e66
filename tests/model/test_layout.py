"""The floor plan of ``model/``: no import cycle (not even at the type level), the core never
imports a leaf, a leaf never imports another leaf nor the core's entry points; old run folders
still resume and evaluate."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import torch

import model
from model.evaluate import evaluate
from model.plots import plot
from model.registry import TASKS, get_task, leaf_folder
from model.train import train
from tests.support.layout import find_cycle
from tests.support.layout import import_graph as package_import_graph
from tests.support.shard_factory import (
    write_build,
)

ROOT = Path(model.__file__).parent
ENTRY_POINTS = {"model.train", "model.evaluate", "model.plots"}


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """module -> the ``model`` modules it imports, for every module under ``root``."""
    return package_import_graph(root, type_checking=True)  # no circle even for the type checker


def _leaves() -> dict[str, str]:
    """leaf package (``model.stp``) -> task name."""
    return {f"model.{leaf_folder(name).name}": name for name in TASKS}


def _leaf_of(module: str) -> str | None:
    return next(
        (leaf for leaf in _leaves() if module == leaf or module.startswith(leaf + ".")), None
    )


def test_the_cycle_finder_finds_cycles() -> None:
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"b"}}) is None


def test_no_import_cycle_inside_model() -> None:
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_the_core_never_imports_a_leaf() -> None:
    bad = {
        (module, imported)
        for module, imports in import_graph().items()
        if _leaf_of(module) is None
        for imported in imports
        if _leaf_of(imported) is not None
    }
    assert not bad, f"core modules importing a leaf: {sorted(bad)}"


def leaf_to_leaf(graph: dict[str, set[str]]) -> set[tuple[str, str]]:
    """The (module, import) pairs of ``graph`` where a leaf imports another leaf."""
    return {
        (module, imported)
        for module, imports in graph.items()
        if (leaf := _leaf_of(module)) is not None
        for imported in imports
        if _leaf_of(imported) not in (None, leaf)
    }


def test_a_leaf_never_imports_another_leaf() -> None:
    bad = leaf_to_leaf(import_graph())
    assert not bad, f"leaves importing another leaf: {sorted(bad)}"


def test_a_leaf_never_imports_the_entry_points() -> None:
    bad = {
        (module, imported)
        for module, imports in import_graph().items()
        if _leaf_of(module) is not None
        for imported in imports & ENTRY_POINTS
    }
    assert not bad, f"leaves importing train/evaluate/plots: {sorted(bad)}"


def test_the_layout_test_sees_a_planted_violation(tmp_path: Path) -> None:
    # the same checks on a copy of model/ with a leaf that imports model.train
    import shutil

    copy = tmp_path / "model"
    shutil.copytree(ROOT, copy, ignore=shutil.ignore_patterns("__pycache__"))
    (copy / "stp" / "bad.py").write_text("from model.train import train\n")
    (copy / "shards.py").write_text(
        (copy / "shards.py").read_text() + "\nfrom model.stp.task import StpTask\n"
    )
    # a leaf-to-leaf import and a circle that exists only for the type checker
    (copy / "cslstm" / "bad.py").write_text("from model.mtp.graph import MtpBatch\n")
    (copy / "metrics.py").write_text(
        (copy / "metrics.py").read_text()
        + "\nfrom typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
        + "    from model.results import Predictions\n"
    )
    graph = import_graph(copy)
    assert "model.train" in graph["model.stp.bad"]
    assert leaf_to_leaf(graph) == {("model.cslstm.bad", "model.mtp.graph")}
    assert "model.results" in graph["model.metrics"]
    assert find_cycle(graph) is not None  # shards -> stp.task -> ... -> shards
    del graph["model.shards"]
    assert find_cycle(graph) is not None  # metrics -> results -> metrics, type level only


def test_every_registered_task_loads_and_names_itself() -> None:
    for name in TASKS:
        assert get_task(name).name == name
        assert (leaf_folder(name) / "task.py").is_file()


# ------------------------------------------------------------------- old STP run folders

#: The keys of an STP config.json written before tasks had names (commit 52c8205).
_OLD_KEYS = (
    "batch_size",
    "data",
    "data_manifest_sha256",
    "device",
    "epochs",
    "future_points",
    "grad_clip",
    "lr",
    "model",
    "parameters",
    "seed",
    "train_samples",
    "val_samples",
)


def _make_old(run: Path, build: Path) -> None:
    """Rewrite a fresh run folder as the previous layout wrote it: no task, absolute data."""
    config = json.loads((run / "config.json").read_text())
    old = {k: config[k] for k in _OLD_KEYS} | {"data": str(build.resolve())}
    (run / "config.json").write_text(json.dumps(old, indent=2, sort_keys=True) + "\n")
    for name in ("last.pt", "best.pt"):
        state = torch.load(run / name, weights_only=True)
        state["config"] = old
        del state["digest"]  # written before checkpoints carried one
        for row in state.get("history", []):
            row.pop("targets_per_s", None)
        torch.save(state, run / name)
    with (run / "metrics.csv").open() as f:
        rows = list(csv.DictReader(f))
    with (run / "metrics.csv").open("w", newline="") as f:
        fields = [k for k in rows[0] if k != "targets_per_s"]
        writer = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore", lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)


@pytest.mark.usefixtures("one_thread")
def test_an_old_stp_run_folder_resumes_evaluates_and_plots(tmp_path: Path) -> None:
    build = write_build(tmp_path / "build", num_targets=3, samples_per_target=10, seed=4)
    # old run folders were trained with what is now the paper recipe
    straight = train(build, tmp_path / "straight", "r", epochs=2, batch_size=16, recipe="paper")
    run = tmp_path / "old"
    train(build, run, "r", epochs=1, batch_size=16, recipe="paper")
    _make_old(run, build)
    assert "task" not in json.loads((run / "config.json").read_text())
    resumed = train(build, run, "r", epochs=2, batch_size=16, recipe="paper")
    assert resumed.resumed_from == 1 and resumed.epochs_done == 2
    keys = ("train_loss", "val_loss", "val_rmse_5s")
    assert [[r[k] for k in keys] for r in resumed.history] == [
        [r[k] for k in keys] for r in straight.history
    ]
    _make_old(run, build)  # evaluate and plot a run folder left as the old code wrote it
    ev = evaluate([run])
    assert ev.task == "stp" and [r.label for r in ev.results] == ["R", "CV"]
    assert ev.results[0].rmse_m[-1] == pytest.approx(resumed.best_val_rmse_m, rel=1e-5)
    written = plot([run], tmp_path / "plots", kinds=["curves", "boxes"])
    assert sorted(p.name for p in written) == ["boxes.png", "curves.png"]
