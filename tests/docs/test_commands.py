"""Every `ngsim` command the README and the docs show is one the CLI accepts, and the worked
examples run as shown."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli.main import app
from cli.reference import commands
from tests.docs.pages import DOCS, ROOT, blocks, command_lines, ngsim_commands, shown_commands

SHOWN = shown_commands()


def _collapsed(text: str) -> str:
    return " ".join(text.split())


def test_the_pages_show_commands_of_every_kind() -> None:
    # guards the extraction itself: a parser that found nothing would pass the test below
    shown = {argv[0] for _, argv in SHOWN}
    assert shown >= {"demo", "download", "synth", "build", "explain", "sql", "train"}
    assert shown >= {"evaluate", "plot", "export"}
    assert ngsim_commands("for m in a; do ngsim train b --model $m; done") == [
        ["train", "b", "--model", "$m"]
    ]


@pytest.mark.parametrize(("page", "argv"), SHOWN, ids=[f"{p}:{' '.join(a)}" for p, a in SHOWN])
def test_every_shown_command_parses(page: str, argv: list[str]) -> None:
    command = commands().get(argv[0])
    assert command is not None, f"{page}: `ngsim {argv[0]}` is no command"
    command.make_context(argv[0], list(argv[1:]))  # raises on an unknown option or bad value


def test_an_unknown_option_is_caught() -> None:
    with pytest.raises(Exception, match="No such option"):
        commands()["build"].make_context("build", ["raw", "--out", "b", "--no-such-option"])


def _console_runs(page: Path) -> list[tuple[list[str], str]]:
    """The `$ ngsim ...` commands of a page's console blocks, each with the output shown."""
    runs = []
    for block in blocks(page, "console"):
        command, shown = None, []
        for line in [*block.splitlines(), "$ "]:
            if line.startswith("$ "):
                if command is not None:
                    runs.append((command, "\n".join(shown)))
                argvs = ngsim_commands(line[2:])
                command, shown = (argvs[0] if argvs else None), []
            else:
                shown.append(line)
    return runs


def test_the_real_rows_example_runs_as_shown(tmp_path: Path, monkeypatch) -> None:
    runs = _console_runs(DOCS / "data.md")
    assert [argv[0] for argv, _ in runs] == ["build", "explain", "sql"]
    monkeypatch.chdir(tmp_path)
    real = str(ROOT / "tests" / "data" / "real") + "/"
    runner = CliRunner()
    for argv, shown in runs:
        argv = [a.replace("tests/data/real/", real) for a in argv]
        result = runner.invoke(app, argv)
        assert result.exit_code == 0, result.output
        got = _collapsed(result.output)
        for part in shown.split("..."):  # "..." stands for lines left out
            assert _collapsed(part) in got, f"`ngsim {' '.join(argv)}` no longer prints:\n{part}"


@pytest.mark.slow
def test_getting_started_runs_on_a_short_recording(tmp_path: Path, monkeypatch) -> None:
    """The first build, step by step, on 1 minute instead of 15 and 1 epoch instead of 5."""
    page = DOCS / "getting-started.md"
    steps = blocks(page, "bash")[1]
    argvs = [a for line in command_lines(steps, console=False) for a in ngsim_commands(line)]
    assert [a[0] for a in argvs] == [
        "synth", "build", "explain", "sql", "train", "evaluate", "plot"
    ]  # fmt: skip
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    for argv in argvs:
        argv = ["1" if a == "15" else a for a in argv]  # --minutes 15
        argv = ["1" if a == "5" and argv[argv.index(a) - 1] == "--epochs" else a for a in argv]
        if argv[0] == "explain":  # a vehicle of this recording: its first target
            targets = runner.invoke(
                app,
                ["sql", "b15", "select vehicle_id from int_targets_selected where is_target"
                 " order by 1 limit 1", "--format", "json"],
            )  # fmt: skip
            argv[argv.index("--vehicle") + 1] = str(json.loads(targets.output)[0]["vehicle_id"])
        result = runner.invoke(app, argv)
        assert result.exit_code == 0, f"ngsim {' '.join(argv)}:\n{result.output}"
    assert (tmp_path / "b15" / "manifest.json").is_file()
    assert (tmp_path / "runs" / "gr" / "metrics.csv").is_file()
    assert {p.name for p in (tmp_path / "plots").iterdir()} >= {"boxes.png", "curves.png"}
