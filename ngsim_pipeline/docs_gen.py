"""The generated parts of the docs: shard and tracks schemas, Parquet metadata, SQL relations.

Each page keeps its generated tables between ``<!-- generated: NAME -->`` and
``<!-- end generated -->``; ``python docs/generate.py`` rewrites them and
``tests/docs/test_generated.py`` fails when a page and the code disagree.
"""

from __future__ import annotations

import re

import pyarrow as pa

from ngsim_pipeline import shards as schemas
from ngsim_pipeline.params import PRESETS, BuildParams
from ngsim_pipeline.sql_files import pipeline_relations
from ngsim_pipeline.tasks import DocumentedFile, all_tasks

_BLOCK = re.compile(r"(<!-- generated: ([a-z0-9-]+) -->\n)(.*?)(<!-- end generated -->)", re.S)


# Meaning of each key-value metadata entry every shard file carries.
METADATA: dict[str, str] = {
    "ngsim.schema_version": "version of the shard columns and the manifest",
    "ngsim.task": "`stp`, `mtp` or `cslstm`",
    "ngsim.units": "unit of every position and size",
    "ngsim.source_rate_hz": "rows per second of the source (frames are 0.1 s apart)",
    "ngsim.history_frames": "`history_frames`: the history spans `t - this .. t`",
    "ngsim.history_step_frames": "`history_step_frames`: one history point every this many",
    "ngsim.history_points": "history points per vehicle",
    "ngsim.future_frames": "`future_frames`: the future spans `t + 1 .. t + this`",
    "ngsim.future_step_frames": "`future_step_frames`: one future point every this many",
    "ngsim.future_points": "future points per vehicle",
    "ngsim.params_sha256": "sha256 of the build's parameters, as the manifest's `params_sha256`",
}


def documented_files() -> dict[str, DocumentedFile]:
    """Every file kind a build writes (`stp`, `mtp`, `cslstm`, `cslstm-tracks`), from the tasks."""
    return {kind: file for task in all_tasks() for kind, file in task.documented_files.items()}


def default_preset(kind: str) -> str:
    """The preset a file kind's page shows: the first of the task that writes it."""
    for task in all_tasks():
        if kind in task.documented_files:
            return next(iter(task.presets))
    raise ValueError(f"unknown file kind {kind!r}")


def schema_of(kind: str, params: BuildParams) -> pa.Schema:
    """The Arrow schema of one file kind (`stp`, `mtp`, `cslstm`, `cslstm-tracks`)."""
    files = documented_files()
    if kind not in files:
        raise ValueError(f"unknown file kind {kind!r}")
    return files[kind].schema(params)


def type_text(kind: pa.DataType) -> str:
    """An Arrow type as the docs write it: `float32[288]`, `list<int32>`, `string`."""
    if pa.types.is_fixed_size_list(kind):
        return f"{type_text(kind.value_type)}[{kind.list_size}]"
    if pa.types.is_list(kind):
        return f"list<{type_text(kind.value_type)}>"
    return {"float": "float32", "double": "float64", "halffloat": "float16"}.get(
        str(kind), str(kind)
    )


def _table(header: tuple[str, ...], rows: list[tuple[str, ...]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def schema_table(kind: str, preset: str | BuildParams) -> str:
    """One file kind's columns at a preset (a name or parameters): name, type, unit, meaning."""
    schema = schema_of(kind, PRESETS[preset] if isinstance(preset, str) else preset)
    described = documented_files()[kind].columns
    rows = []
    for field in schema:
        unit, meaning = described[field.name]
        rows.append((f"`{field.name}`", f"`{type_text(field.type)}`", unit, meaning))
    return _table(("column", "type", "unit", "meaning"), rows)


def metadata_table() -> str:
    """The Parquet key-value metadata of every shard, with the paper preset's values."""
    values = schemas.shard_metadata(PRESETS["paper"])
    rows = []
    for key, value in values.items():
        shown = "(64 hex digits)" if key.endswith("sha256") else f"`{value}`"
        rows.append((f"`{key}`", shown, METADATA[key]))
    return _table(("key", "paper preset", "meaning"), rows)


def _grain(header: str) -> str:
    """What one row is, from a SQL header's `one row per ...` sentence (joined where it wraps)."""
    lines = header.splitlines()
    for k, line in enumerate(lines):
        at = line.find("one row")
        if at < 0:
            continue
        text = line[at:]
        for more in lines[k + 1 :]:  # a sentence wrapped over the next lines
            if re.search(r"[.;:]\s*$|; ", text) or not more or more[0].isupper():
                break
            text += " " + more
        text = re.split(r"; |: |\.\s|\.$", text, maxsplit=1)[0]
        return text.removeprefix("one row per ").removeprefix("one row").strip() or "(one row)"
    return ""


def _kind(relation) -> str:
    if relation.streamed_by:
        return "streamed by " + ", ".join(f"`${p}`" for p in relation.streamed_by)
    if relation.is_view:
        return "view"
    if relation.is_inspected_as_view:
        return "table (a view in `inspect.duckdb`)"
    return "table"


def relations_table() -> str:
    """Every relation of `sql/`, in run order: file, tasks, grain, parameters, how it is kept."""
    rows = []
    for relation in pipeline_relations():
        params = ", ".join(f"`{p}`" for p in relation.parameters) or "none"
        rows.append(
            (
                f"`{relation.name}`",
                f"`{relation.path.parent.name}/{relation.path.name}`",
                ", ".join(relation.tasks),
                _grain(relation.header),
                params,
                _kind(relation),
            )
        )
    return _table(("relation", "file", "tasks", "one row per", "parameters", "kept as"), rows)


def generated_blocks() -> dict[str, str]:
    """Every generated block of the docs (except the CLI's), by name."""
    return {
        **{
            f"{kind}-schema": schema_table(kind, default_preset(kind))
            for kind in documented_files()
        },
        "shard-metadata": metadata_table(),
        "relations": relations_table(),
    }


def fill(text: str, blocks: dict[str, str]) -> str:
    """A page with each of its generated blocks replaced by the current content."""

    def one(match: re.Match) -> str:
        name = match.group(2)
        content = blocks.get(name, match.group(3))
        return f"{match.group(1)}{content}{match.group(4)}"

    return _BLOCK.sub(one, text)


def block_names(text: str) -> list[str]:
    """The names of a page's generated blocks, in order."""
    return [match.group(2) for match in _BLOCK.finditer(text)]
