"""Checkpoints carry the digest of what they hold and are checked on load, in one line."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import torch

from model.checkpoints import DIGEST_KEY, load_checkpoint, payload_digest, save_checkpoint
from model.errors import ModelError, ModelNote
from model.runs import read_config
from model.standardisation import Standardisation

#: Weights with bytes easy to find in the file.
WEIGHT = torch.arange(256, dtype=torch.float32) * 3.25


def _state(**extra: object) -> dict:
    return {"model": {"w": WEIGHT.clone()}, "epoch": 3, "config": {"task": "stp"}, **extra}


def test_a_saved_checkpoint_loads_as_it_was_saved(tmp_path: Path) -> None:
    path = tmp_path / "best.pt"
    save_checkpoint(_state(history=[{"epoch": 1, "val_loss": 0.5}]), path)
    state = load_checkpoint(path)
    assert torch.equal(state["model"]["w"], WEIGHT)
    assert state["history"] == [{"epoch": 1, "val_loss": 0.5}] and DIGEST_KEY not in state
    assert not (tmp_path / "best.pt.tmp").exists()


def test_the_digest_sees_values_keys_and_types() -> None:
    base = payload_digest(_state())
    assert payload_digest(_state()) == base  # deterministic
    changed = _state()
    changed["model"]["w"][7] += 1e-6
    assert payload_digest(changed) != base
    assert payload_digest({**_state(), "epoch": 3.0}) != base
    assert payload_digest({**_state(), "config": {"task": "mtp"}}) != base


def test_one_flipped_byte_in_the_weights_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "last.pt"
    save_checkpoint(_state(), path)
    data = bytearray(path.read_bytes())
    at = data.find(WEIGHT.numpy().tobytes())
    assert at > 0
    data[at + 500] ^= 0x01  # a low mantissa bit: torch.load alone reads it happily
    path.write_bytes(bytes(data))
    assert torch.load(path, weights_only=True)["model"]["w"][125] != WEIGHT[125]
    with pytest.raises(ModelError, match=r"last\.pt: its bytes do not match the digest"):
        load_checkpoint(path)


def test_cut_short_text_and_foreign_pickles_are_one_line(tmp_path: Path) -> None:
    path = tmp_path / "best.pt"
    save_checkpoint(_state(), path)
    path.write_bytes(path.read_bytes()[:-300])
    with pytest.raises(ModelError, match=r"best\.pt: cannot load \(cut short or damaged: "):
        load_checkpoint(path)
    path.write_text("weights\n")
    with pytest.raises(ModelError, match=r"best\.pt: not a checkpoint written by `ngsim train`"):
        load_checkpoint(path)
    marker = tmp_path / "ran"

    class Payload:
        def __reduce__(self):
            return (os.mkdir, (str(marker),))

    torch.save({"model": {"w": Payload()}, "epoch": 1}, path)
    with pytest.raises(ModelError, match=r"best\.pt: refused: it holds objects other than"):
        load_checkpoint(path)
    assert not marker.exists()


def test_nan_weights_and_another_runs_checkpoint_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "best.pt"
    state = _state()
    state["model"]["w"][3] = float("inf")
    save_checkpoint(state, path)
    with pytest.raises(ModelError, match=r"weight 'w' holds NaN or infinite values"):
        load_checkpoint(path)
    save_checkpoint({**_state(), "config": {"task": "mtp", "model": "gr"}}, path)
    with pytest.raises(ModelError, match=r"written by a run with task='mtp'.* says task='stp'"):
        load_checkpoint(path, expect={"task": "stp", "model": "gr"})
    assert load_checkpoint(path, expect={"task": "mtp", "model": "gr"})["epoch"] == 3


def test_a_checkpoint_without_a_digest_loads_with_a_note(tmp_path: Path) -> None:
    path = tmp_path / "best.pt"
    torch.save(_state(), path)  # as written before checkpoints carried a digest
    with pytest.warns(ModelNote, match=r"best\.pt: written before checkpoints carried a digest"):
        state = load_checkpoint(path)
    assert torch.equal(state["model"]["w"], WEIGHT)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"future_points": "ten"}, r"future_points must be a whole number, got 'ten'"),
        ({"future_points": True}, r"future_points must be a whole number, got True"),
        ({"future_points": 0}, r"future_points must be at least 1, got 0"),
        ({"model": 3}, r"model must be a string, got 3"),
        ({"model": "xyz"}, r"model 'xyz' is not one of "),
        ({"task": "abc"}, r"unknown task 'abc'"),
        ({"lr": "fast"}, r"lr must be a finite number, got 'fast'"),
        ({"task": "mtp", "residual": "yes"}, r"residual must be bool, got 'yes'"),
        ({"recipe_fields": {"name": "x"}}, r"recipe_fields\.\w+ is missing, unknown or mistyped"),
    ],
)
def test_config_types_are_checked(tmp_path: Path, change: dict, message: str) -> None:
    config = {"task": "stp", "model": "gr", "future_points": 10, "lr": 0.003, **change}
    (tmp_path / "config.json").write_text(json.dumps(config))
    with pytest.raises(ModelError, match=rf"config\.json: {message}"):
        read_config(tmp_path)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"input_mean": "ab"}, r"input_mean must be a list of two numbers \(x, y\), got 'ab'"),
        ({"input_std": [1.0, 0.0]}, r"input_std\[1\] must be a finite number above 0, got 0\.0"),
        ({"output_scale": [1.0, None]}, r"output_scale\[1\] must be a finite number above 0"),
        ({"input_mean": [1.0, "2"]}, r"input_mean\[1\] must be a finite number, got '2'"),
        ({"future_step_s": -0.5}, r"future_step_s must be a finite number above 0, got -0\.5"),
        ({"offset_baseline": "no"}, r"offset_baseline must be true or false"),
    ],
)
def test_statistics_are_checked(tmp_path: Path, change: dict, message: str) -> None:
    path = tmp_path / "standardisation.json"
    Standardisation((1.0, -2.0), (3.0, 4.0), (0.5, 0.5), True, 0.2, 0.5, samples=9).save(path)
    assert Standardisation.load(path).input_std == (3.0, 4.0)
    raw = json.loads(path.read_text())
    path.write_text(json.dumps({**raw, **change}))
    with pytest.raises(ModelError, match=rf"standardisation\.json: {message}"):
        Standardisation.load(path)
