"""The generated parts of the docs (schemas, relations, CLI) are what the code says now."""

from __future__ import annotations

import dataclasses
import importlib.util

import pyarrow as pa
import pytest

from cli.reference import cli_reference, commands
from ngsim_pipeline import docs_gen
from ngsim_pipeline.docs_gen import METADATA, block_names, documented_files, fill, schema_of
from ngsim_pipeline.params import PRESETS
from ngsim_pipeline.sql_files import pipeline_relations
from ngsim_pipeline.tasks import DocumentedFile
from tests.docs.pages import DOCS


def all_blocks() -> dict[str, str]:
    """What `python docs/generate.py` writes (loaded from its file: docs/ is no package)."""
    spec = importlib.util.spec_from_file_location("docs_generate", DOCS / "generate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.all_blocks()


EXPECTED = {
    "output.md": [
        "stp-schema",
        "mtp-schema",
        "cslstm-schema",
        "cslstm-tracks-schema",
        "shard-metadata",
    ],
    "sql.md": ["relations"],
    "cli.md": ["cli"],
}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_each_generated_page_is_current(name: str) -> None:
    text = (DOCS / name).read_text(encoding="utf-8")
    assert block_names(text) == EXPECTED[name]
    assert fill(text, all_blocks()) == text, f"docs/{name} is stale: run python docs/generate.py"


def test_fill_replaces_a_stale_block() -> None:
    stale = "a\n<!-- generated: relations -->\nold\n<!-- end generated -->\nb\n"
    new = fill(stale, {"relations": "new\n"})
    assert new == "a\n<!-- generated: relations -->\nnew\n<!-- end generated -->\nb\n"


@pytest.mark.parametrize("kind", sorted(documented_files()))
def test_every_column_is_described(kind: str) -> None:
    for preset in PRESETS.values():
        assert [f.name for f in schema_of(kind, preset)] == list(documented_files()[kind].columns)


def test_a_column_without_a_description_fails(monkeypatch) -> None:
    real = docs_gen.documented_files()["stp"]

    def wider(params):
        return pa.schema([*real.schema(params), pa.field("extra", pa.int8())])

    monkeypatch.setattr(
        docs_gen, "documented_files", lambda: {"stp": DocumentedFile(wider, real.columns)}
    )
    with pytest.raises(KeyError, match="extra"):
        docs_gen.schema_table("stp", "paper")


def test_list_widths_follow_the_parameters() -> None:
    assert "| `hist` | `float32[288]` | ft |" in docs_gen.schema_table("stp", "paper")
    wider = PRESETS["paper"].replace(history_frames=40)  # 21 points: 9 x 21 x 2
    assert "| `hist` | `float32[378]` | ft |" in docs_gen.schema_table("stp", wider)
    assert docs_gen.type_text(pa.list_(pa.float64(), 2)) == "float64[2]"
    assert docs_gen.type_text(pa.list_(pa.int32())) == "list<int32>"


def test_every_shard_metadata_key_is_described() -> None:
    keys = set(docs_gen.schemas.shard_metadata(PRESETS["paper"]))
    assert keys == set(METADATA)


def test_every_relation_is_listed_with_its_grain_and_parameters() -> None:
    table = docs_gen.relations_table()
    relations = pipeline_relations()
    assert len(table.splitlines()) == 2 + len(relations)
    for relation, row in zip(relations, table.splitlines()[2:], strict=True):
        cells = [c.strip() for c in row.strip("|").split(" | ")]
        assert cells[0] == f"`{relation.name}`"
        assert cells[3], f"{relation.path}: its header says no 'one row per ...'"
        for name in relation.parameters:
            assert f"`{name}`" in cells[4]


def test_grain_reads_a_wrapped_header() -> None:
    header = "x: what it is.\none row per (segment, vehicle_id) of every\nrun that holds one; rest"
    assert docs_gen._grain(header) == "(segment, vehicle_id) of every run that holds one"
    assert docs_gen._grain("one row.\nMore.") == "(one row)"


def test_the_cli_page_names_every_command_and_option() -> None:
    text = cli_reference()
    for name, command in commands().items():
        assert f"## `ngsim {name}`" in text
        for param in command.params:
            for opt in param.opts if param.param_type_name == "option" else []:
                assert f"`{opt}`" in text


def test_build_params_defaults_named_in_the_selection_page() -> None:
    # every rule of the paper's tasks is on the selection page with its parameter name
    text = (DOCS / "selection.md").read_text(encoding="utf-8")
    stp_rules = [
        f.name
        for f in dataclasses.fields(PRESETS["paper"])
        if not f.name.startswith("cslstm_") and f.name != "task"
    ]
    missing = [name for name in stp_rules if f"`{name}`" not in text]
    assert not missing, f"docs/selection.md does not name: {missing}"
    cslstm = (DOCS / "cslstm.md").read_text(encoding="utf-8")
    missing = [
        f.name
        for f in dataclasses.fields(PRESETS["paper"])
        if f.name.startswith("cslstm_") and f"`{f.name}`" not in cslstm
    ]
    assert not missing, f"docs/cslstm.md does not name: {missing}"
