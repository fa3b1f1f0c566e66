"""atomic.py: file writes that leave the old file or the new one, fsync, hashing, staged folders."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import pytest

from ngsim_pipeline.atomic import (
    atomic_writer,
    discard,
    file_sha256,
    fsync_tree,
    partial_dir,
    publish_dir,
    write_bytes_atomic,
    write_json_atomic,
    write_text_atomic,
)
from ngsim_pipeline.errors import NgsimError


def test_file_sha256_is_hashlib_of_the_bytes(tmp_path: Path):
    data = b"".join(bytes([i % 251]) for i in range(3 * (1 << 22) // 2))  # 1.5 blocks, not even
    path = tmp_path / "f.bin"
    path.write_bytes(data)
    assert file_sha256(path) == hashlib.sha256(data).hexdigest()
    empty = tmp_path / "empty"
    empty.write_bytes(b"")
    # sha256 of no bytes, as published in FIPS 180-2's examples
    assert file_sha256(empty) == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"


def test_write_that_fails_midway_leaves_the_old_file(tmp_path: Path):
    path = tmp_path / "data.txt"
    path.write_text("old\n")
    with pytest.raises(RuntimeError, match="disk on fire"), atomic_writer(path) as handle:
        handle.write(b"new, half wri")
        raise RuntimeError("disk on fire")
    assert path.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data.txt"]  # no temporary left


def test_writes_replace_the_whole_file(tmp_path: Path):
    path = tmp_path / "x"
    write_bytes_atomic(path, b"a much longer first version\n")
    write_bytes_atomic(path, b"short\n")
    assert path.read_bytes() == b"short\n"
    write_text_atomic(path, "é\n")
    assert path.read_bytes() == "é\n".encode()
    write_json_atomic(path, {"b": 1, "a": [1, 2]})
    assert path.read_text() == '{\n  "a": [\n    1,\n    2\n  ],\n  "b": 1\n}\n'
    assert json.loads(path.read_text()) == {"a": [1, 2], "b": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x"]


def test_write_into_a_missing_folder_fails_and_creates_nothing(tmp_path: Path):
    with pytest.raises(FileNotFoundError):
        write_bytes_atomic(tmp_path / "no" / "x", b"1")
    assert not (tmp_path / "no").exists()


def test_fsync_tree_reads_every_file_and_leaves_them(tmp_path: Path):
    (tmp_path / "a" / "b").mkdir(parents=True)
    (tmp_path / "a" / "b" / "f").write_bytes(b"1")
    (tmp_path / "g").write_bytes(b"2")
    fsync_tree(tmp_path)
    assert (tmp_path / "a" / "b" / "f").read_bytes() == b"1"
    (tmp_path / "a" / "b" / "f").chmod(0)
    if os.geteuid() != 0:  # root opens any file: the error is only seen as a user
        with pytest.raises(PermissionError):
            fsync_tree(tmp_path)


def test_published_folder_replaces_the_old_one_whole(tmp_path: Path):
    target = tmp_path / "out"
    staged = partial_dir(target)
    (staged / "one").write_text("1")
    publish_dir(staged, target, replace=False)
    assert sorted(p.name for p in target.iterdir()) == ["one"]
    staged = partial_dir(target)
    (staged / "two").write_text("2")
    publish_dir(staged, target, replace=True)
    assert sorted(p.name for p in target.iterdir()) == ["two"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # nothing staged is left


def test_publish_without_replace_keeps_a_folder_made_meanwhile(tmp_path: Path):
    target = tmp_path / "out"
    staged = partial_dir(target)
    (staged / "mine").write_text("1")
    target.mkdir()
    (target / "theirs").write_text("2")
    with pytest.raises(NgsimError, match="created by another process"):
        publish_dir(staged, target, replace=False)
    assert sorted(p.name for p in target.iterdir()) == ["theirs"]
    discard(staged)
    assert not staged.exists()
