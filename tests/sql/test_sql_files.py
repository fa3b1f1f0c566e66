"""The shape of sql/: one relation per file, in order, every parameter from BuildParams."""

from __future__ import annotations

import dataclasses
import re

import pytest

from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.pipeline import bind_values
from ngsim_pipeline.sql_files import TASKS, pipeline_relations

RELATIONS = pipeline_relations()
INPUT_TABLES = {"tracks", "ingest_report"}
_READS = re.compile(r"\b(?:from|join)\s+([a-z_][a-z0-9_]*)", re.IGNORECASE)
_CTE = re.compile(r"^([a-z_][a-z0-9_]*) as (?:(?:not )?materialized )?\($", re.MULTILINE)
_COMMENT = re.compile(r"--[^\n]*")
LAYERS = [
    "staging",
    "intermediate",
    "samples_stp",
    "samples_mtp",
    "samples_cslstm",
    "split",
    "marts",
    "quality",
    "compat",
]


def test_the_pipeline_has_its_layers_in_order() -> None:
    layers = [r.layer for r in RELATIONS]
    assert set(layers) <= set(LAYERS)
    parallel = ("samples_mtp", "samples_cslstm")  # beside samples_stp, in name order
    order = [layer for layer in dict.fromkeys(layers) if layer not in parallel]
    assert order == [layer for layer in LAYERS if layer in order]
    marts = [r.name for r in pipeline_relations("stp") if r.layer == "marts"]
    assert marts == ["stp_shard_samples", "stp_counts"]


@pytest.mark.parametrize("task", TASKS)
def test_relation_names_are_unique_within_a_task(task: str) -> None:
    names = [r.name for r in pipeline_relations(task)]
    assert len(names) == len(set(names))


@pytest.mark.parametrize("relation", RELATIONS, ids=lambda r: r.path.stem)
def test_header_names_the_relation_its_grain_and_parameters(relation) -> None:
    header = relation.header
    assert header.startswith(f"{relation.name}:"), relation.path
    assert "one row" in header
    declared = set(re.findall(r"\$([a-z_][a-z0-9_]*)", header.split("parameters:")[-1]))
    assert declared == set(relation.parameters), relation.path
    assert set(relation.tasks) <= set(TASKS)


@pytest.mark.parametrize("relation", RELATIONS, ids=lambda r: r.path.stem)
def test_parameters_are_fields_of_build_params(relation) -> None:
    # a streamed relation also takes the window it is run for; a value BuildParams derives
    # (a property) is bound as computed there, never recomputed in SQL
    derived = {n for n in dir(BuildParams) if isinstance(getattr(BuildParams, n), property)}
    fields = {f.name for f in dataclasses.fields(BuildParams)} | set(relation.streamed_by)
    assert set(relation.parameters) <= fields | derived
    window = dict.fromkeys(relation.streamed_by, 0)
    assert set(bind_values(relation, BuildParams(), window)) == set(relation.parameters)


def _reads_only_earlier(relations, index: int) -> None:
    relation = relations[index]
    code = _COMMENT.sub("", relation.text)
    earlier = {r.name for r in relations[:index]} | INPUT_TABLES
    ctes = set(_CTE.findall(code))
    reads = set(_READS.findall(code)) - ctes - {"range", "unnest"}
    assert reads <= earlier, f"{relation.path.name} reads {reads - earlier}"
    # import CTEs are named after the relation they read (dbt habit), `not materialized`
    imports = ctes & (earlier | {relation.name})
    for name in imports:
        import_cte = rf"^{name} as not materialized \(\n    select \* from {name}\n\)"
        assert re.search(import_cte, code, re.M), (relation.path.name, name)
    return len(imports)


@pytest.mark.parametrize("task", TASKS)
def test_each_file_reads_only_relations_built_before_it(task: str) -> None:
    relations = pipeline_relations(task)
    for index in range(len(relations)):
        _reads_only_earlier(relations, index)


def test_the_import_cte_check_sees_every_import() -> None:
    # every file with a `with` clause reads its inputs through import CTEs
    checked = {}
    for task in TASKS:
        relations = pipeline_relations(task)
        for index, relation in enumerate(relations):
            checked[relation.path] = _reads_only_earlier(relations, index)
    with_clause = [p for p in checked if re.search(r"^with$", p.read_text(), re.M)]
    assert with_clause and all(checked[p] > 0 for p in with_clause)


def test_a_plain_import_cte_is_caught() -> None:
    relations = pipeline_relations("stp")
    index = next(i for i, r in enumerate(relations) if r.name == "int_lane_changes")
    plain = dataclasses.replace(
        relations[index], text=relations[index].text.replace(" as not materialized (", " as (")
    )
    with pytest.raises(AssertionError):
        _reads_only_earlier([*relations[:index], plain], index)


def test_no_threshold_is_written_into_the_sql() -> None:
    # the paper's thresholds live in BuildParams only
    for relation in RELATIONS:
        code = _COMMENT.sub("", relation.text)
        for magic in ("1000", "1900", "300", "130", "60", "50", "30", "24", "10000"):
            assert not re.search(rf"(?<![\w$.]){magic}(?![\w.])", code), (relation.name, magic)
