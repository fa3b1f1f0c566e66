"""Run folders find their build after a move: relative path first, absolute path second."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from model.errors import ModelError
from model.evaluate import evaluate
from model.train import train
from tests.support.shard_factory import (
    write_build,
)

pytestmark = pytest.mark.usefixtures("one_thread")


def test_config_records_the_build_relative_to_the_run(tmp_path: Path) -> None:
    build = write_build(tmp_path / "work" / "build", num_targets=2, samples_per_target=10)
    run = train(build, tmp_path / "work" / "runs" / "r", "r", epochs=1, batch_size=16).run
    config = json.loads((run / "config.json").read_text())
    assert config["data"] == "../../build"
    assert config["data_absolute"] == str(build.resolve())
    assert config["task"] == "stp"


def test_moving_a_run_folder(tmp_path: Path) -> None:
    work = tmp_path / "work"
    build = write_build(work / "build", num_targets=2, samples_per_target=10)
    run = train(build, work / "runs" / "r", "r", epochs=1, batch_size=16).run
    expected = evaluate([run]).results[0].rmse_m

    # the run alone moves: the absolute path still finds the build
    (tmp_path / "elsewhere").mkdir()
    alone = shutil.move(str(run), str(tmp_path / "elsewhere" / "r"))
    assert evaluate([alone]).results[0].rmse_m == pytest.approx(expected)

    # run and build move together: the relative path finds it, the old place is gone
    shutil.move(alone, str(run))
    moved = shutil.move(str(work), str(tmp_path / "moved"))
    ev = evaluate([Path(moved) / "runs" / "r"])
    assert ev.data == str((Path(moved) / "build").resolve())
    assert ev.results[0].rmse_m == pytest.approx(expected)

    # only the build moves: a one-line error that names --data, and --data works
    build_now = shutil.move(str(Path(moved) / "build"), str(tmp_path / "b2"))
    with pytest.raises(ModelError, match="its build is not at .*; give it with --data DIR"):
        evaluate([Path(moved) / "runs" / "r"])
    ev = evaluate([Path(moved) / "runs" / "r"], build_now)
    assert ev.results[0].rmse_m == pytest.approx(expected)

    # and training resumes the moved run on the moved build (same manifest, same build)
    resumed = train(build_now, Path(moved) / "runs" / "r", "r", epochs=2, batch_size=16)
    assert resumed.resumed_from == 1 and resumed.epochs_done == 2
    config = json.loads((Path(moved) / "runs" / "r" / "config.json").read_text())
    assert config["data"] == "../../../b2"
