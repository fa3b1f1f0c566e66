"""The shape of sql/: one relation per file, in order, every parameter from BuildParams."""

from __future__ import annotations

import dataclasses
import re

import pytest

from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.sql_files import pipeline_relations

RELATIONS = pipeline_relations()
INPUT_TABLES = {"tracks", "ingest_report"}
_READS = re.compile(r"\b(?:from|join)\s+([a-z_][a-z0-9_]*)", re.IGNORECASE)
_CTE = re.compile(r"^([a-z_][a-z0-9_]*) as \($", re.MULTILINE)
_COMMENT = re.compile(r"--[^\n]*")


def test_the_pipeline_has_its_layers_in_order() -> None:
    layers = [r.layer for r in RELATIONS]
    assert layers == sorted(layers, key=["staging", "intermediate", "marts"].index)
    assert RELATIONS[-1].name == "shard_samples"


def test_relation_names_are_unique() -> None:
    names = [r.name for r in RELATIONS]
    assert len(names) == len(set(names))


@pytest.mark.parametrize("relation", RELATIONS, ids=lambda r: r.name)
def test_header_names_the_relation_its_grain_and_parameters(relation) -> None:
    header = relation.header
    assert header.startswith(f"{relation.name}:"), relation.path
    assert "one row" in header
    declared = set(re.findall(r"\$([a-z_][a-z0-9_]*)", header.split("parameters:")[-1]))
    assert declared == set(relation.parameters), relation.path


@pytest.mark.parametrize("relation", RELATIONS, ids=lambda r: r.name)
def test_parameters_are_fields_of_build_params(relation) -> None:
    fields = {f.name for f in dataclasses.fields(BuildParams)}
    assert set(relation.parameters) <= fields


@pytest.mark.parametrize("index", range(len(RELATIONS)), ids=[r.name for r in RELATIONS])
def test_each_file_reads_only_earlier_relations(index: int) -> None:
    relation = RELATIONS[index]
    code = _COMMENT.sub("", relation.text)
    earlier = {r.name for r in RELATIONS[:index]} | INPUT_TABLES
    ctes = set(_CTE.findall(code))
    reads = {name for name in _READS.findall(code)} - ctes - {"range", "unnest"}
    assert reads <= earlier, f"{relation.path.name} reads {reads - earlier}"
    # import CTEs are named after the relation they read (dbt habit)
    for name in ctes & (earlier | {relation.name}):
        assert re.search(rf"^{name} as \(\n    select \* from {name}\n\)", code, re.M), name


def test_no_threshold_is_written_into_the_sql() -> None:
    # the paper's thresholds live in BuildParams only
    for relation in RELATIONS:
        code = _COMMENT.sub("", relation.text)
        for magic in ("1000", "1900", "300", "130", "60", "50", "30"):
            assert not re.search(rf"(?<![\w$.]){magic}(?![\w.])", code), (relation.name, magic)
