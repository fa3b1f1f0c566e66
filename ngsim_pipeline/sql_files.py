"""Finds the pipeline's SQL files and tells what each one builds and binds."""

from __future__ import annotations

import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ngsim_pipeline.tasks import get_task, task_names

_PARAMETER = re.compile(r"\$([a-z_][a-z0-9_]*)")
_LINE_COMMENT = re.compile(r"--[^\n]*")
_PREFIX = re.compile(r"^\d+_")
_TASK_LINE = re.compile(r"^-- task: ([a-z, ]+)$", re.MULTILINE)
_STREAMED_LINE = re.compile(r"^-- streamed: ([a-z_, ]+)$", re.MULTILINE)
_VIEW_LINE = re.compile(r"^-- materialised as: view$", re.MULTILINE)
_INSPECTED_VIEW_LINE = re.compile(r"^-- inspected as: view$", re.MULTILINE)
TASKS = task_names()  # the table's names (ngsim_pipeline/tasks), for callers of this module


def unmarked_tasks() -> tuple[str, ...]:
    """The tasks that run a file without a `-- task:` line (the shared selection layers)."""
    return tuple(name for name in TASKS if get_task(name).runs_unmarked_sql)


@dataclass(frozen=True)
class SqlRelation:
    """One file of `sql/`: the relation it creates, its layer and its SQL text."""

    name: str
    layer: str
    path: Path
    text: str

    @property
    def parameters(self) -> tuple[str, ...]:
        """The `$names` the SQL binds (comments ignored), in order of first use."""
        code = _LINE_COMMENT.sub("", self.text)
        return tuple(dict.fromkeys(_PARAMETER.findall(code)))

    @property
    def tasks(self) -> tuple[str, ...]:
        """The tasks whose builds run this file (a `-- task:` header line, else the tasks that
        run unmarked files)."""
        found = _TASK_LINE.search(self.header_text)
        if found is None:
            return unmarked_tasks()
        return tuple(task.strip() for task in found.group(1).split(","))

    @property
    def is_view(self) -> bool:
        """True for a relation kept as a view (`-- materialised as: view`): no copy of its rows.

        Only a relation without parameters can be a view (DuckDB binds none in views).
        """
        return bool(_VIEW_LINE.search(self.header_text))

    @property
    def is_inspected_as_view(self) -> bool:
        """True for a table the build stores in `inspect.duckdb` as its SQL (a view).

        For a large relation without parameters that is cheap to recompute
        (`-- inspected as: view`): the build runs it as a table, the inspection database
        holds only its definition.
        """
        return bool(_INSPECTED_VIEW_LINE.search(self.header_text))

    @property
    def streamed_by(self) -> tuple[str, ...]:
        """Parameters a streamed relation takes per window (`-- streamed:`); () if materialised.

        A streamed relation is never a table: the shard writer runs it window by window.
        """
        found = _STREAMED_LINE.search(self.header_text)
        if found is None:
            return ()
        return tuple(name.strip() for name in found.group(1).split(","))

    @property
    def header_text(self) -> str:
        """The leading comment lines, verbatim."""
        lines = []
        for line in self.text.splitlines():
            if not line.startswith("--"):
                break
            lines.append(line)
        return "\n".join(lines)

    @property
    def header(self) -> str:
        """The leading comment block: what one row is, its key, its parameters."""
        lines = []
        for line in self.text.splitlines():
            if not line.startswith("--"):
                break
            lines.append(line[2:].strip())
        return "\n".join(lines)


def sql_root() -> Path:
    """The folder holding the pipeline SQL: packaged in the wheel, or the checkout's `sql/`."""
    packaged = resources.files("ngsim_pipeline") / "sql"
    if packaged.is_dir():
        return Path(str(packaged))
    checkout = Path(str(resources.files("ngsim_pipeline"))).parent / "sql"
    if checkout.is_dir():
        return checkout
    raise FileNotFoundError("the pipeline's sql/ folder is missing from this installation")


def pipeline_relations(task: str | None = None, root: Path | None = None) -> list[SqlRelation]:
    """The relations a task's build runs, in order (layer folder, then prefix); all if None."""
    root = root or sql_root()
    relations = []
    for path in sorted(root.glob("*/*.sql")):
        relation = SqlRelation(
            name=_PREFIX.sub("", path.stem),
            layer=_PREFIX.sub("", path.parent.name),
            path=path,
            text=path.read_text(encoding="utf-8"),
        )
        if task is None or task in relation.tasks:
            relations.append(relation)
    return relations
