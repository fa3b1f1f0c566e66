"""The shape of sql/: one relation per file, in order, every parameter from BuildParams."""

from __future__ import annotations

import dataclasses
import re

import pytest

from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.sql_files import TASKS, pipeline_relations

RELATIONS = pipeline_relations()
INPUT_TABLES = {"tracks", "ingest_report"}
_READS = re.compile(r"\b(?:from|join)\s+([a-z_][a-z0-9_]*)", re.IGNORECASE)
_CTE = re.compile(r"^([a-z_][a-z0-9_]*) as \($", re.MULTILINE)
_COMMENT = re.compile(r"--[^\n]*")
LAYERS = [
    "staging",
    "smoothing",
    "intermediate",
    "samples_stp",
    "samples_mtp",
    "samples_cslstm",
    "split",
    "marts",
    "quality",
]


def test_the_pipeline_has_its_layers_in_order() -> None:
    layers = [r.layer for r in RELATIONS]
    assert set(layers) <= set(LAYERS)
    parallel = ("samples_mtp", "samples_cslstm")  # beside samples_stp, in name order
    order = [layer for layer in dict.fromkeys(layers) if layer not in parallel]
    assert order == [layer for layer in LAYERS if layer in order]
    assert [r for r in pipeline_relations("stp") if r.layer == "marts"][-1].name == "shard_samples"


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
    # a streamed relation also takes the window it is run for
    fields = {f.name for f in dataclasses.fields(BuildParams)} | set(relation.streamed_by)
    assert set(relation.parameters) <= fields


def _reads_only_earlier(relations, index: int) -> None:
    relation = relations[index]
    code = _COMMENT.sub("", relation.text)
    earlier = {r.name for r in relations[:index]} | INPUT_TABLES
    ctes = set(_CTE.findall(code))
    reads = set(_READS.findall(code)) - ctes - {"range", "unnest"}
    assert reads <= earlier, f"{relation.path.name} reads {reads - earlier}"
    # import CTEs are named after the relation they read (dbt habit)
    for name in ctes & (earlier | {relation.name}):
        assert re.search(rf"^{name} as \(\n    select \* from {name}\n\)", code, re.M), name


@pytest.mark.parametrize("task", TASKS)
def test_each_file_reads_only_relations_built_before_it(task: str) -> None:
    relations = pipeline_relations(task)
    for index in range(len(relations)):
        _reads_only_earlier(relations, index)


def test_no_threshold_is_written_into_the_sql() -> None:
    # the paper's thresholds live in BuildParams only
    for relation in RELATIONS:
        code = _COMMENT.sub("", relation.text)
        for magic in ("1000", "1900", "300", "130", "60", "50", "30", "24", "10000"):
            assert not re.search(rf"(?<![\w$.]){magic}(?![\w.])", code), (relation.name, magic)
