"""The floor plan of ``ngsim_pipeline/`` and ``cli/``: task knowledge lives in the task folders.

No module outside ``ngsim_pipeline/tasks/`` compares a task name or keys a dict by one; no
core module (nor ``cli/``) imports a task folder, which is reached only through the table
in ``ngsim_pipeline/tasks``; a task folder never imports another; no import cycle in
``ngsim_pipeline/``, ``model/`` or ``cli/``.
"""

from __future__ import annotations

import ast
import shutil
from pathlib import Path

import pytest

import cli
import model
import ngsim_pipeline
from ngsim_pipeline.tasks import TASKS, get_task
from tests.support.layout import find_cycle, import_graph, imports_of, package_files

PIPELINE = Path(ngsim_pipeline.__file__).parent
CLI = Path(cli.__file__).parent
MODEL = Path(model.__file__).parent
TASK_NAMES = frozenset(TASKS)


def _task_folder(module: str) -> str | None:
    """The task folder (``ngsim_pipeline.tasks.stp``) a module belongs to, or None."""
    return next(
        (
            folder
            for folder in TASKS.values()
            if module == folder or module.startswith(folder + ".")
        ),
        None,
    )


def _is_task_name(node: ast.AST) -> bool:
    return isinstance(node, ast.Constant) and node.value in TASK_NAMES


def _named_in(node: ast.AST) -> bool:
    """A task name itself, or a tuple, list or set literal holding one."""
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return any(_is_task_name(item) for item in node.elts)
    return _is_task_name(node)


def task_name_uses(source: str) -> list[str]:
    """Each comparison with a task name and each dict keyed by one in ``source``, as text."""
    found = []
    for node in ast.walk(ast.parse(source)):
        sides = (node.left, *node.comparators) if isinstance(node, ast.Compare) else ()
        keys = node.keys if isinstance(node, ast.Dict) else ()
        if any(_named_in(side) for side in sides):
            found.append(f"line {node.lineno}: {ast.unparse(node)}")
        if any(key is not None and _is_task_name(key) for key in keys):
            found.append(f"line {node.lineno}: a dict keyed by task names")
    return found


def _core_files() -> dict[str, Path]:
    """Every module of ngsim_pipeline/ outside the task folders, and every module of cli/."""
    files = package_files(PIPELINE) | package_files(CLI)
    return {
        name: path
        for name, path in files.items()
        if not name.startswith("ngsim_pipeline.tasks.") and name != "ngsim_pipeline.tasks"
    }


def folder_imports(files: dict[str, Path], modules: set[str]) -> set[tuple[str, str]]:
    """(module, task folder module it imports) for each of ``files`` outside a task folder."""
    bad = set()
    for name, path in files.items():
        for imported in imports_of(path, "ngsim_pipeline", modules):
            if _task_folder(imported) is not None and _task_folder(name) is None:
                bad.add((name, imported))
    return bad


def test_the_finders_see_planted_violations(tmp_path: Path) -> None:
    assert task_name_uses("if params.task == 'cslstm':\n    pass\n")
    assert task_name_uses("ok = task in ('stp', 'mtp')\n")
    assert task_name_uses("SORT = {'stp': 1, 'mtp': 2}\n")
    assert not task_name_uses("x = get_task(name).sort_keys\nd = {'task': 'stp'}\n")
    copy = tmp_path / "ngsim_pipeline"
    shutil.copytree(PIPELINE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    (copy / "bad.py").write_text("from ngsim_pipeline.tasks.stp.arrays import N_SLOTS\n")
    (copy / "shards.py").write_text(
        (copy / "shards.py").read_text() + "\nfrom ngsim_pipeline.build import build\n"
    )
    modules = set(package_files(copy))
    bad = folder_imports({"ngsim_pipeline.bad": copy / "bad.py"}, modules)
    assert bad == {("ngsim_pipeline.bad", "ngsim_pipeline.tasks.stp.arrays")}
    assert find_cycle(import_graph(copy)) is not None  # shards -> build -> ... -> shards


def test_no_task_name_is_compared_or_a_key_outside_the_task_folders() -> None:
    found = {
        name: uses
        for name, path in _core_files().items()
        if (uses := task_name_uses(path.read_text(encoding="utf-8")))
    }
    assert not found, f"task names outside ngsim_pipeline/tasks/: {found}"


def test_no_core_module_imports_a_task_folder() -> None:
    modules = set(package_files(PIPELINE))
    bad = folder_imports(_core_files(), modules)
    assert not bad, f"core modules importing a task folder (use ngsim_pipeline.tasks): {bad}"


def test_a_task_folder_never_imports_another() -> None:
    modules = set(package_files(PIPELINE))
    bad = {
        (name, imported)
        for name, path in package_files(PIPELINE).items()
        if (own := _task_folder(name)) is not None
        for imported in imports_of(path, "ngsim_pipeline", modules)
        if _task_folder(imported) not in (None, own)
    }
    assert not bad, f"task folders importing each other: {sorted(bad)}"


@pytest.mark.parametrize("root", [PIPELINE, MODEL, CLI], ids=lambda p: p.name)
def test_no_import_cycle(root: Path) -> None:
    cycle = find_cycle(import_graph(root))
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_every_task_of_the_table_loads_and_names_itself() -> None:
    for name, folder in TASKS.items():
        task = get_task(name)
        assert task.name == name
        assert (PIPELINE.parent / Path(*folder.split("."))).is_dir()
        assert task.presets, name  # a task has at least its own preset
