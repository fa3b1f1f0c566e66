"""Zip members are sniffed from their stream, extracted under limits, one folder each."""

from __future__ import annotations

import random
import zipfile
from pathlib import Path

import pytest

from ngsim_pipeline.errors import InputError
from ngsim_pipeline.ingest import ingest
from ngsim_pipeline.sources import archives
from ngsim_pipeline.sources.archives import ZipLimits, expand
from tests.support.ingest_fixtures import make_rows, txt_line

STEM = "trajectories-0750am-0805am"


def _ngsim_text(n_vehicles: int = 3, n_frames: int = 4) -> bytes:
    return "".join(txt_line(r) + "\n" for r in make_rows(n_vehicles, n_frames)).encode()


def _files_under(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob("*") if p.is_file())


def test_a_member_that_is_no_ngsim_file_is_skipped_without_being_extracted(tmp_path: Path):
    archive = tmp_path / "US-101-LosAngeles-CA.zip"
    photo = random.Random(0).randbytes(3 << 20)  # incompressible, binary
    with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("aerial/photo.jpg", photo)
        zf.writestr(f"us-101/{STEM}.txt", _ngsim_text())
        zf.writestr("README.pdf", b"%PDF-1.4\n" + photo[:1000])
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    found = {c.name.rsplit(":", 1)[1]: c for c in expand([archive], scratch)}
    assert found["aerial/photo.jpg"].skip == "binary file"
    assert found["README.pdf"].skip is not None
    assert found[f"us-101/{STEM}.txt"].skip is None
    assert _files_under(scratch) == [f"0-{STEM}.txt"]  # only the NGSIM member was written
    # and ingest lists the skipped members with their reason, as it did when it extracted them
    result = ingest([archive], tmp_path / "t.duckdb")
    assert "US-101-LosAngeles-CA.zip:aerial/photo.jpg (binary file)" in result.skipped


def _bomb(path: Path, rows: int) -> Path:
    """An NGSIM-looking member that deflates about a thousand-fold: one line, repeated."""
    line = (txt_line(make_rows(1, 1)[0]) + "\n").encode()
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(f"us-101/{STEM}.txt", line * rows)
    return path


def test_a_member_that_expands_past_the_ratio_is_refused_before_any_byte_is_written(
    tmp_path: Path,
):
    archive = _bomb(tmp_path / "bomb.zip", 100_000)
    member = zipfile.ZipFile(archive).infolist()[0]
    assert member.file_size > 100 * member.compress_size > archives.RATIO_FLOOR_BYTES / 100
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    with pytest.raises(InputError) as refused:
        expand([archive], scratch)
    assert f"bomb.zip:us-101/{STEM}.txt: expands" in str(refused.value)
    assert "over the limit of 100-fold" in str(refused.value)
    assert list(scratch.iterdir()) == []
    # a higher limit, given on purpose, lets it through
    assert len(expand([archive], scratch, ZipLimits(max_ratio=10_000))) == 1


def test_the_bytes_extracted_from_all_inputs_together_are_capped(tmp_path: Path):
    text = _ngsim_text(10, 10)
    zips = []
    for i in range(2):
        zips.append(tmp_path / f"z{i}.zip")
        with zipfile.ZipFile(zips[-1], "w") as zf:
            zf.writestr(f"us-101/{STEM}.txt", text)
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    limits = ZipLimits(max_extract_bytes=len(text) + 10)
    assert len(expand(zips[:1], scratch, limits)) == 1
    with pytest.raises(InputError) as refused:
        expand(zips, tmp_path, limits)
    assert str(refused.value) == (
        f"{zips[1]}:us-101/{STEM}.txt: extracting it brings the bytes taken out of zip"
        f" archives to {2 * len(text):,}, over the limit of {len(text) + 10:,};"
        " NGSIM_ZIP_MAX_EXTRACT_BYTES sets the limit"
    )


def test_the_limits_come_from_the_environment_and_bad_values_are_refused(monkeypatch):
    monkeypatch.setenv("NGSIM_ZIP_MAX_RATIO", "12.5")
    monkeypatch.setenv("NGSIM_ZIP_MAX_EXTRACT_BYTES", "1000")
    assert ZipLimits.from_env() == ZipLimits(max_extract_bytes=1000, max_ratio=12.5)
    monkeypatch.setenv("NGSIM_ZIP_MAX_RATIO", "-3")
    with pytest.raises(Exception, match=r"NGSIM_ZIP_MAX_RATIO=-3: expected a positive float"):
        ZipLimits.from_env()


def test_an_encrypted_member_is_refused_in_one_line(tmp_path: Path):
    archive = tmp_path / "locked.zip"
    with zipfile.ZipFile(archive, "w") as zf:
        zf.writestr(f"{STEM}.txt", _ngsim_text())
    _mark_encrypted(archive)
    with pytest.raises(InputError, match=rf"locked.zip:{STEM}.txt: the member is encrypted"):
        expand([archive], tmp_path)


def _mark_encrypted(archive: Path) -> None:
    """Set the 'encrypted' flag of every entry (zipfile cannot write encrypted members)."""
    data = bytearray(archive.read_bytes())
    for magic, flag_at in ((b"PK\x03\x04", 6), (b"PK\x01\x02", 8)):
        at = data.find(magic)
        while at >= 0:
            data[at + flag_at] |= 0x1
            at = data.find(magic, at + 4)
    archive.write_bytes(bytes(data))


def test_members_go_to_numbered_files_without_listing_the_scratch_folder(
    tmp_path: Path, monkeypatch
):
    """Listing the scratch folder once per member made the member count cost quadratic time."""
    archive = tmp_path / "many.zip"
    with zipfile.ZipFile(archive, "w") as zf:
        for i in range(200):
            zf.writestr(f"us-101/{i:03d}/{STEM}.txt", _ngsim_text(1, 2))
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    listed: list[Path] = []
    real_iterdir = Path.iterdir

    def iterdir(self: Path):
        listed.append(self)
        return real_iterdir(self)

    monkeypatch.setattr(Path, "iterdir", iterdir)
    found = expand([archive], scratch)
    assert [c.name for c in found] == [f"many.zip:us-101/{i:03d}/{STEM}.txt" for i in range(200)]
    assert len({c.path for c in found}) == 200 and {c.path.parent for c in found} == {scratch}
    assert scratch not in listed
