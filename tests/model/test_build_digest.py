"""A run records the digest of its build; evaluate and plot refuse another build under its path.

Rebuilt with another seed, the build at the run's recorded path has other validation samples
(some of them the run's training samples): scoring the run on it must be asked for.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli.main import app
from model.build_digest import build_digest, check_build_digest, short
from model.errors import ModelError
from model.evaluate import evaluate
from model.plots import plot
from model.train import train
from tests.support.shard_factory import write_build


@pytest.fixture
def trained(tmp_path: Path) -> tuple[Path, Path]:
    build = write_build(tmp_path / "build", num_targets=3, samples_per_target=12, seed=0)
    run = train(build, tmp_path / "run", "r", epochs=1, batch_size=16).run
    return build, run


def test_a_run_and_its_evaluation_record_the_build_digest(trained) -> None:
    build, run = trained
    digest = build_digest(build)
    # the shards' sha256 as files, and one sha256 over parameters and files
    files = sorted((build / "shards").glob("part-*.parquet"))
    assert [s["sha256"] for s in digest["shards"]] == [
        hashlib.sha256(p.read_bytes()).hexdigest() for p in files
    ]
    assert json.loads((run / "config.json").read_text())["build_digest"] == digest
    notes: list[str] = []
    ev = evaluate([run], note=notes.append)
    assert ev.as_dict()["build_digest"] == digest and notes == []
    # the same build written again: the same digest
    write_build(build, num_targets=3, samples_per_target=12, seed=0)
    assert build_digest(build) == digest


def test_a_build_rebuilt_with_another_seed_is_refused_unless_asked(trained, tmp_path) -> None:
    build, run = trained
    before = build_digest(build)
    write_build(build, num_targets=3, samples_per_target=12, seed=1)
    after = build_digest(build)
    assert after["sha256"] != before["sha256"]
    expected = f"trained on build {short(before)}, but {build} holds build {short(after)}"
    with pytest.raises(ModelError, match="--other-build") as refused:
        evaluate([run])
    assert expected in str(refused.value)
    with pytest.raises(ModelError, match="--other-build"):
        plot([run], tmp_path / "plots", kinds=["boxes"])

    # the command line: one line naming both digests and the way on, exit 1
    cli = CliRunner()
    result = cli.invoke(app, ["evaluate", str(run)])
    assert result.exit_code == 1
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and short(before) in lines[0] and short(after) in lines[0]
    assert "rebuild the same build" in lines[0]

    # asked for: it runs, says so once, and the evaluation names the build it used
    notes: list[str] = []
    ev = evaluate([run], other_build=True, note=notes.append)
    assert ev.build_digest == after and len(notes) == 1 and short(before) in notes[0]
    assert plot([run], tmp_path / "plots", kinds=["boxes"], other_build=True)
    result = cli.invoke(app, ["evaluate", str(run), "--other-build", "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["build_digest"] == after
    result = cli.invoke(app, ["plot", str(run), "--other-build", "--out", str(tmp_path / "p")])
    assert result.exit_code == 0, result.output


def test_an_old_run_folder_without_a_digest_still_evaluates(trained) -> None:
    build, run = trained
    config = json.loads((run / "config.json").read_text())
    del config["build_digest"]
    (run / "config.json").write_text(json.dumps(config))
    notes: list[str] = []
    ev = evaluate([run], note=notes.append)
    assert len(notes) == 1 and "records no build digest" in notes[0]
    assert ev.results[0].rmse_m == evaluate([run], other_build=True).results[0].rmse_m


def test_check_compares_the_whole_digest() -> None:
    a = {"sha256": "a" * 64, "params_sha256": "p", "shards": [], "tracks": []}
    b = {**a, "sha256": "b" * 64, "params_sha256": "q"}
    assert check_build_digest("run", a, a, "build") is None
    with pytest.raises(ModelError, match="its parameters differ"):
        check_build_digest("run", a, b, "build")
    assert "records no build digest" in check_build_digest("run", None, b, "build")
