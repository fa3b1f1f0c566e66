"""`ngsim quality`: the report of a real build, as a table, as JSON and as a picture."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from cli.main import app
from ngsim_pipeline.shards import shard_paths
from tests.support.quality_cases import SEGMENT, planted_recordings, tracks_frame
from tests.support.reference import quality_reference as ref
from tests.support.segment_files import write_segment_csv

runner = CliRunner()


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> tuple[dict[str, np.ndarray], Path]:
    rows = planted_recordings()
    keep = rows["segment"] == SEGMENT
    rows = {name: values[keep] for name, values in rows.items()}
    return rows, write_segment_csv(tracks_frame(rows), tmp_path_factory.mktemp("raw"))


@pytest.fixture(scope="module")
def builds(recording, tmp_path_factory) -> dict[str, Path]:
    _, csv = recording
    out = {}
    for name, extra in (("default", []), ("sema", ["--set", "smoothing=sema"])):
        folder = tmp_path_factory.mktemp(name) / "b"
        result = runner.invoke(app, ["build", str(csv), "--out", str(folder), "--quiet", *extra])
        assert result.exit_code == 0, result.output
        out[name] = folder
    return out


def _counts(report: dict, positions: str) -> dict[str, dict[str, tuple[int, int]]]:
    return {
        row["segment"]: {k: (v["count"], v["of"]) for k, v in row["counts"].items()}
        for row in report["recordings"]
        if row["positions"] == positions
    }


def test_json_report_equals_the_reference(recording, builds) -> None:
    rows, _ = recording
    result = runner.invoke(app, ["quality", str(builds["default"]), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["smoothing"] == {"method": "none"}
    assert _counts(report, "raw") == ref.checks(rows)
    assert _counts(report, "smoothed") == {}
    manifest = json.loads((builds["default"] / "manifest.json").read_text())
    assert manifest["quality"][SEGMENT]["lane_flicker"] == {"count": 1, "of": 3}


def test_a_smoothed_build_reports_both_and_says_so(recording, builds) -> None:
    rows, _ = recording
    result = runner.invoke(app, ["quality", str(builds["sema"]), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["smoothing"] == {"method": "sema", "window_s": 0.5}
    assert _counts(report, "raw") == ref.checks(rows)
    assert _counts(report, "smoothed") == ref.checks(rows | ref.smooth_tracks(rows, 0.5))
    metadata = pq.read_schema(shard_paths(builds["sema"])[0]).metadata
    assert metadata[b"ngsim.smoothing"] == b"sema"
    assert metadata[b"ngsim.smoothing_window_s"] == b"0.5"
    default = pq.read_schema(shard_paths(builds["default"])[0]).metadata
    assert b"ngsim.smoothing" not in default


def test_the_table_names_every_check(builds) -> None:
    result = runner.invoke(app, ["quality", str(builds["sema"])])
    assert result.exit_code == 0, result.output
    for words in ("hard acceleration", "backward motion", "speed disagreement", "overlap"):
        assert words in result.output
    assert "lane flicker" in result.output
    assert "smoothed: sema, T = 0.5 s" in result.output


def test_plot_writes_a_png(builds, tmp_path) -> None:
    pytest.importorskip("matplotlib")
    png = tmp_path / "acc.png"
    result = runner.invoke(app, ["quality", str(builds["sema"]), "--plot", str(png)])
    assert result.exit_code == 0, result.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_explain_says_the_build_is_smoothed(builds) -> None:
    args = ["explain", str(builds["sema"]), "--vehicle", "104"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert result.output.startswith("positions: smoothed (sema, T = 0.5 s)")
    plain = runner.invoke(app, ["explain", str(builds["default"]), "--vehicle", "104"])
    assert "smoothed" not in plain.output


def test_a_build_without_a_report_is_told_to_rebuild(builds, tmp_path) -> None:
    manifest = json.loads((builds["default"] / "manifest.json").read_text())
    old = tmp_path / "old"
    old.mkdir()
    del manifest["quality"]
    (old / "manifest.json").write_text(json.dumps(manifest))
    result = runner.invoke(app, ["quality", str(old)])
    assert result.exit_code == 1
    assert "no quality report" in result.output and "rebuild" in result.output


def test_the_manifest_keeps_its_params_and_gains_the_report(builds) -> None:
    default = json.loads((builds["default"] / "manifest.json").read_text())
    sema = json.loads((builds["sema"] / "manifest.json").read_text())
    # a default build lists the parameters it listed before; the thresholds are beside
    assert (
        "smoothing" not in default["params"] and "quality_flicker_frames" not in default["params"]
    )
    assert default["quality_params"] == {
        "quality_max_accel_mps2": 3.0,
        "quality_max_speed_gap_fps": 5.0,
        "quality_flicker_frames": 10,
    }
    assert sema["params"]["smoothing"] == "sema" and sema["params"]["smoothing_window_s"] == 0.5
    assert sema["smoothing"] == {"method": "sema", "window_s": 0.5}
    assert set(sema["quality_smoothed"]) == set(sema["quality"]) == {SEGMENT}
    for manifest in (default, sema):
        own = {
            k: v
            for k, v in manifest["params"].items()
            if k not in ("history_points", "future_points")
        }
        text = json.dumps(own, sort_keys=True, separators=(",", ":")).encode()
        assert manifest["params_sha256"] == hashlib.sha256(text).hexdigest()
    assert default["params_sha256"] != sema["params_sha256"]
