"""`ngsim download` against a local stand-in of the portal: interrupted, resumed, verified."""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli.main import app
from ngsim_pipeline.synth import synthesize
from tests.support.portal_server import PortalData, portal

runner = CliRunner()
PAGE = 10_000


@pytest.fixture(scope="module")
def combined(tmp_path_factory) -> tuple[Path, Path]:
    """Two combined CSVs from the generator: 2 minutes of US-101, 1 of I-80."""
    folder = tmp_path_factory.mktemp("synth")
    us = synthesize(folder / "us.csv", location="us-101", minutes=2, fmt="combined").path
    i80 = synthesize(folder / "i80.csv", location="i-80", minutes=1, fmt="combined").path
    return us, i80


@pytest.fixture(scope="module")
def served(combined) -> tuple[list[list[str]], bytes]:
    """The portal's rows (both sites) and a US-101 zip, read once."""
    us, i80 = combined
    rows = PortalData.from_combined_csv(us).rows + PortalData.from_combined_csv(i80).rows
    zipped = io.BytesIO()
    with zipfile.ZipFile(zipped, "w") as archive:
        archive.write(us, "us-101-vehicle-trajectory-data/all.csv")
    return rows, zipped.getvalue()


@pytest.fixture()
def data(served) -> PortalData:
    rows, zipped = served
    return PortalData(rows=rows, attachments={"US-101-LosAngeles-CA.zip": zipped})


def fetch(url: str, out: Path, *args: str):
    return runner.invoke(
        app,
        ["download", "--out", str(out), "--base-url", url, "--page-size", str(PAGE), "--quiet"]
        + list(args),
    )


def test_interrupted_download_resumes_to_the_same_bytes(data, tmp_path) -> None:
    us_rows = sum(1 for r in data.rows if r[-1] == "us-101")
    assert us_rows > 3 * PAGE  # several pages, so the drop falls in the middle
    with portal(data) as url:
        whole = fetch(url, tmp_path / "whole")
        assert whole.exit_code == 0, whole.output
        data.requests.clear()
        data.drop_request = 4  # the count, pages 1 and 2, then page 3 breaks off
        cut = fetch(url, tmp_path / "cut", "--retries", "0")
        assert cut.exit_code == 1
        assert "run the same command again to resume" in cut.output
        assert (tmp_path / "cut" / "ngsim-us-101.csv.part").exists()
        assert not (tmp_path / "cut" / "ngsim-us-101.csv").exists()
        data.drop_request, data.requests[:] = None, []
        resumed = fetch(url, tmp_path / "cut")
        assert resumed.exit_code == 0, resumed.output
        assert "(resumed)" in resumed.output
    pages = [r for r in data.requests if "%24offset=" in r]
    assert "%24offset=0" not in pages[0] and f"%24offset={2 * PAGE}" in pages[0]
    got = (tmp_path / "cut" / "ngsim-us-101.csv").read_bytes()
    assert got == (tmp_path / "whole" / "ngsim-us-101.csv").read_bytes()
    assert got.count(b"\n") == us_rows + 1  # the header, then every row once
    assert not list((tmp_path / "cut").glob(".*checkpoint*"))
    record = json.loads((tmp_path / "cut" / "download.json").read_text())
    entry = record["files"]["ngsim-us-101.csv"]
    assert record["dataset"] == "8ect-6jqj"
    assert entry["rows"] == entry["api_rows"] == us_rows
    assert entry["sha256"] == hashlib.sha256(got).hexdigest() and entry["size"] == len(got)

    with portal(data) as url:
        again = fetch(url, tmp_path / "cut")
    assert again.exit_code == 0 and "(already there)" in again.output
    assert not [r for r in data.requests if "%24offset=" in r][len(pages) :]  # nothing fetched

    built = runner.invoke(app, ["build", str(tmp_path / "cut"), "--out", str(tmp_path / "b")])
    assert built.exit_code == 0, built.output
    assert "skipped cut/download.json" in built.output
    manifest = json.loads((tmp_path / "b" / "manifest.json").read_text())
    assert manifest["counts"]["samples"] > 0
    assert [s["segment"] for s in manifest["segments"]] == ["us-101/0750am-0805am"]


def test_a_dropped_page_is_retried_within_one_run(data, tmp_path) -> None:
    with portal(data) as url:
        assert fetch(url, tmp_path / "whole", "--location", "i-80").exit_code == 0
        data.drop_request = 3
        again = fetch(url, tmp_path / "retried", "--location", "i-80")
    assert again.exit_code == 0, again.output
    name = "ngsim-i-80.csv"
    assert (tmp_path / "retried" / name).read_bytes() == (tmp_path / "whole" / name).read_bytes()


def test_several_locations_in_one_call(data, tmp_path) -> None:
    with portal(data) as url:
        result = fetch(url, tmp_path, "--location", "us-101", "i-80")
    assert result.exit_code == 0, result.output
    record = json.loads((tmp_path / "download.json").read_text())
    assert sorted(record["files"]) == ["ngsim-i-80.csv", "ngsim-us-101.csv"]
    for name, entry in record["files"].items():
        rows = sum(1 for r in data.rows if r[-1] == entry["location"])
        assert entry["rows"] == rows and (tmp_path / name).exists()


def test_zip_download_resumes_with_a_range(data, tmp_path) -> None:
    with portal(data) as url:
        data.drop_request = 2  # the metadata, then the file breaks off halfway
        cut = fetch(url, tmp_path, "--zips", "--retries", "0")
        assert cut.exit_code == 1
        data.drop_request = None
        resumed = fetch(url, tmp_path, "--zips")
    assert resumed.exit_code == 0, resumed.output
    body = data.attachments["US-101-LosAngeles-CA.zip"]
    assert any("[bytes=" in r for r in data.requests)  # the rest was asked for, not all
    assert (tmp_path / "US-101-LosAngeles-CA.zip").read_bytes() == body
    entry = json.loads((tmp_path / "download.json").read_text())["files"]
    assert entry["US-101-LosAngeles-CA.zip"]["sha256"] == hashlib.sha256(body).hexdigest()


def test_unknown_location_is_one_clear_line(tmp_path) -> None:
    result = fetch("http://127.0.0.1:9", tmp_path, "--location", "i-405")
    assert result.exit_code == 1
    assert "unknown location 'i-405'; known: us-101, i-80, lankershim, peachtree" in result.output


def test_progress_reports_rows_of_the_api_count_per_page(data, tmp_path) -> None:
    from ngsim_pipeline.download import DownloadOptions, download

    us_rows = sum(1 for r in data.rows if r[-1] == "us-101")
    calls: list[tuple] = []
    with portal(data) as url:
        download(
            tmp_path,
            ["us-101"],
            options=DownloadOptions(base_url=url, page_size=PAGE),
            on_progress=lambda *args: calls.append(args),
        )
    assert {step for step, *_ in calls} == {"ngsim-us-101.csv"}
    done = [d for _, d, _ in calls]
    assert done == sorted(done) and done[-1] == us_rows and len(done) == -(-us_rows // PAGE)
    assert {total for _, _, total in calls} == {us_rows}


def test_cli_progress_is_on_stderr_only(data, tmp_path) -> None:
    with portal(data) as url:
        shown = runner.invoke(
            app,
            ["download", "--out", str(tmp_path), "--base-url", url, "--page-size", str(PAGE)],
        )
    assert shown.exit_code == 0, shown.output
    assert "rows/s" in shown.stderr and "rows/s" not in shown.stdout
    assert "verified and recorded in" in shown.stdout
