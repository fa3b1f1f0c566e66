"""`presets.resolve`: task and preset, `--set` text and typed values to one parameter set."""

from __future__ import annotations

import pytest

from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.params import PAPER_PRESET, PRESETS, BuildParams
from ngsim_pipeline.presets import resolve


def test_a_task_gets_its_own_preset_and_a_preset_its_task() -> None:
    assert resolve() == PAPER_PRESET
    assert resolve(task="mtp") == PRESETS["paper-mtp"] != PAPER_PRESET
    assert resolve(preset="cslstm").task == "cslstm"
    # a preset of one task built as another: the preset's rules, the asked task
    assert resolve(task="mtp", preset="paper") == PAPER_PRESET.replace(task="mtp")


def test_text_is_converted_by_field_type_and_typed_values_win() -> None:
    p = resolve(overrides={"seed": "7", "val_size": "0.25", "split": "vehicle"})
    assert (p.seed, p.val_size, p.split) == (7, 0.25, "vehicle")
    # a typed value replaces the same field's text, even text that would not parse
    p = resolve(overrides={"val_size": "lots", "seed": "3"}, val_size=500, seed=None)
    assert (p.val_size, p.seed) == (500.0, 3)
    assert isinstance(p.val_size, float)  # as `--set val_size=500` gives: the manifest agrees
    assert p == BuildParams().with_overrides({"val_size": "500", "seed": "3"})


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"task": "foo"}, "--task expects one of stp, mtp, cslstm, got 'foo'"),
        ({"preset": "foo"}, "unknown preset 'foo'; known: paper, paper-mtp, cslstm"),
        ({"overrides": {"task": "mtp"}}, "--set task=mtp: the task is chosen with --task"),
        ({"overrides": {"bogus": "1"}}, "unknown parameter 'bogus'"),
        ({"overrides": {"seed": "x"}}, "parameter seed expects int, got 'x'"),
        ({"seed": -1}, "seed must be >= 0"),
    ],
)
def test_bad_choices_are_named(kwargs: dict, message: str) -> None:
    with pytest.raises(NgsimError, match=message.replace("(", r"\(")):
        resolve(**kwargs)
