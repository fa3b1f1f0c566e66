"""What the STP and MTP copies of the model package did differently, now one behaviour.

Each test failed on the code before the Task interface (commit 52c8205).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli.main import app
from model.evaluate import evaluate
from model.train import train
from tests.support.shard_factory import (
    write_build,
)

pytestmark = pytest.mark.usefixtures("one_thread")


@pytest.fixture(scope="module")
def mtp(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A tiny real MTP build (20 s of synthetic US-101, an ego every 4 s) and a G run on it."""
    from ngsim_pipeline.build import build as ngsim_build
    from ngsim_pipeline.params import PRESETS
    from ngsim_pipeline.synth import SynthConfig, simulate, write_recording

    root = tmp_path_factory.mktemp("mtp")
    raw = root / "trajectories-0750am-0805am.txt"
    write_recording(simulate(SynthConfig(minutes=0.5, seed=3)), raw, fmt="txt")
    out = root / "build"
    ngsim_build([raw], out, params=PRESETS["paper-mtp"].replace(mtp_frame_step=40), progress=False)
    run = train(out, root / "g", "g", epochs=1, batch_size=16).run
    return out, run


@pytest.fixture(scope="module")
def stp(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Path]]:
    root = tmp_path_factory.mktemp("stp")
    build = write_build(root / "build", num_targets=4, samples_per_target=10, seed=5)
    runs = [train(build, root / m, m, epochs=1, batch_size=16).run for m in ("r", "g", "gr")]
    return build, runs


def test_mtp_evaluation_honours_baseline_false(mtp: tuple[Path, Path]) -> None:
    build, run = mtp
    assert [r.label for r in evaluate([run], baseline=False).results] == ["G"]
    assert [r.label for r in evaluate([run]).results] == ["G", "CV"]
    # and the batch size does not change the numbers
    a, b = evaluate([run], batch_size=3), evaluate([run], batch_size=64)
    assert a.results[0].rmse_m == pytest.approx(b.results[0].rmse_m, rel=1e-5)


def test_plot_kind_boxes_on_mtp_draws_boxes_only(mtp: tuple[Path, Path], tmp_path: Path) -> None:
    _, run = mtp
    out = tmp_path / "plots"
    result = CliRunner().invoke(app, ["plot", str(run), "--out", str(out), "--kind", "boxes"])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == ["mtp-boxes.png"]


@pytest.mark.parametrize("task", ["stp", "mtp"])
def test_plot_kind_nonsense_is_refused(
    task: str, mtp: tuple[Path, Path], stp: tuple[Path, list[Path]], tmp_path: Path
) -> None:
    run = mtp[1] if task == "mtp" else stp[1][0]
    out = tmp_path / "plots"
    result = CliRunner().invoke(app, ["plot", str(run), "--out", str(out), "--kind", "nonsense"])
    assert result.exit_code == 1
    assert "unknown plot 'nonsense'; expected one of boxes, scenes, curves" in result.output
    assert not out.exists()


@pytest.mark.parametrize("command", ["evaluate", "plot"])
def test_a_broken_stp_config_is_one_line(
    command: str, stp: tuple[Path, list[Path]], tmp_path: Path
) -> None:
    import shutil

    run = tmp_path / "run"
    shutil.copytree(stp[1][0], run)
    (run / "config.json").write_text('{"model": "r",\n  "future_points": 10,,\n}')
    args = [command, str(run)] + (["--out", str(tmp_path / "p")] if command == "plot" else [])
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 1
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "config.json, line 2: not valid JSON" in lines[0], result.output


def _scene_lines(figures: list) -> dict[str, tuple[str, object, str]]:
    """label -> (colour, linestyle, marker) of the legend entries of the scene figures."""
    from matplotlib.colors import to_hex

    found = {}
    for fig in figures:
        legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
        for legend in legends:
            for handle, text in zip(legend.legend_handles, legend.get_texts(), strict=True):
                if hasattr(handle, "get_linestyle") and hasattr(handle, "get_marker"):
                    label = text.get_text().replace(" prediction", "").split(" (")[0]
                    found[label] = (
                        to_hex(handle.get_color()),
                        handle.get_linestyle(),
                        handle.get_marker(),
                    )
    return found


def _draw(monkeypatch: pytest.MonkeyPatch, runs: list[Path], out: Path) -> dict:
    return _scene_lines([_scene_figure(monkeypatch, runs, out, 1)])


def test_one_colour_per_model_and_g_is_not_the_truth_colour(
    monkeypatch: pytest.MonkeyPatch,
    mtp: tuple[Path, Path],
    stp: tuple[Path, list[Path]],
    tmp_path: Path,
) -> None:
    stp_lines = _draw(monkeypatch, stp[1], tmp_path / "stp")
    mtp_lines = _draw(monkeypatch, [mtp[1]], tmp_path / "mtp")
    assert stp_lines["G"][0] == mtp_lines["G"][0]
    truth = {v[0] for k, v in {**stp_lines, **mtp_lines}.items() if k.startswith("ground truth")}
    assert truth and stp_lines["G"][0] not in truth
    # three runs: every model's line differs in colour and in style or marker
    models = [stp_lines[k] for k in ("R", "G", "GR", "CV")]
    assert len({m[0] for m in models}) == 4
    assert len({(m[1], m[2]) for m in models}) == 4


_BLOCK_TORCH = """
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("torch", "torch_geometric"):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
sys.meta_path.insert(0, Block())
sys.argv = ["ngsim", *sys.argv[1:]]
from cli.main import app
app()
"""


@pytest.mark.parametrize("command", ["train", "evaluate", "plot"])
def test_missing_torch_is_a_one_line_hint(
    command: str, stp: tuple[Path, list[Path]], tmp_path: Path
) -> None:
    build, runs = stp
    args = {
        "train": [str(build), "--out", str(tmp_path / "run")],
        "evaluate": [str(runs[0])],
        "plot": [str(runs[0]), "--out", str(tmp_path / "plots")],
    }[command]
    result = subprocess.run(
        [sys.executable, "-c", _BLOCK_TORCH, command, *args],
        capture_output=True,
        text=True,
        cwd=Path(__file__).parents[2],
        timeout=120,
    )
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "needs torch" in lines[0] and ".[model]" in lines[0], lines
    assert not (tmp_path / "run").exists()


# ------------------------------------------------------------------------------ scenes


def _scene_figure(monkeypatch: pytest.MonkeyPatch, runs: list[Path], out: Path, num: int):
    import matplotlib.figure

    from model.plots import plot

    figures = []
    real = matplotlib.figure.Figure.savefig

    def keep(self, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
        figures.append(self)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    plot(runs, out, kinds=["scenes"], num_scenes=num)
    (fig,) = figures
    return fig


@pytest.mark.parametrize("task", ["stp", "mtp"])
def test_scene_panels_hold_what_they_draw(
    task: str,
    monkeypatch: pytest.MonkeyPatch,
    mtp: tuple[Path, Path],
    stp: tuple[Path, list[Path]],
    tmp_path: Path,
) -> None:
    from matplotlib.patches import Rectangle

    runs = [mtp[1]] if task == "mtp" else stp[1]
    fig = _scene_figure(monkeypatch, runs, tmp_path, 3)
    panels = [ax for ax in fig.axes if ax.get_title(loc="left")]
    assert len(panels) == 3
    for ax in panels:
        assert "stretched 2x sideways" in ax.get_ylabel()
        low, high = sorted(ax.get_ylim())
        # every vehicle's box lies inside the panel: none is cut at the top or the bottom
        boxes = [p for p in ax.patches if isinstance(p, Rectangle)]
        assert boxes
        for box in boxes:
            assert low - 1e-6 <= box.get_y() and box.get_y() + box.get_height() <= high + 1e-6
        # lines leaving the lanes are cut at the panel's edge
        assert all(line.get_clip_on() for line in ax.get_lines())
        # one border between two lanes: no two lane lines closer than half a lane
        borders = sorted(line.get_ydata()[0] for line in ax.get_lines() if _is_axhline(line))
        assert len(borders) >= 2
        gaps = [b - a for a, b in zip(borders, borders[1:], strict=False)]
        assert min(gaps) > 6.0, borders
        # the outer borders are the panel's edges: no frame line beside them
        assert not ax.spines["top"].get_visible() and not ax.spines["bottom"].get_visible()
        if task == "mtp":
            numbers = [t for t in ax.texts if t.get_text().isdigit()]
            assert numbers and all(t.get_fontsize() >= 7 for t in numbers)


def _is_axhline(line) -> bool:  # noqa: ANN001
    return list(line.get_xdata()) == [0, 1] and len(set(line.get_ydata())) == 1
