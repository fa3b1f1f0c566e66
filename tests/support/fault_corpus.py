"""A corpus of bad input, bad parameters and bad output paths, for every `ngsim` command.

Each fault writes what it needs under a fresh folder and says, per command, the
arguments that run into it and the message expected. The good database and build that
the commands point at must come out of every fault byte-identical.
"""

from __future__ import annotations

import gzip
import os
import random
import re
import shutil
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tests.support.ingest_error_cases import CASES as README_CASES
from tests.support.ingest_fixtures import OLD_HEADER, csv_line, make_rows, txt_line

STEM = "trajectories-0750am-0805am"


@dataclass(frozen=True)
class Goods:
    """The good outputs every fault is run against, and the input they were made from."""

    raw: Path  # a per-segment text file
    db: Path  # written by `ngsim ingest raw`
    build: Path  # written by `ngsim build raw`


@dataclass(frozen=True)
class Fault:
    """One way to get it wrong; `argv` gives the command line of each command it applies to."""

    name: str
    commands: tuple[str, ...]
    argv: Callable[[Path, Goods], dict[str, list[str]]]
    message: str  # regex searched in the one line on stderr
    unprivileged: bool = False  # run without root's override of file permissions
    exit_code: int = 1  # 2: a value the option's type refuses (click's usage error)


def _against_goods(inputs: list[Path], goods: Goods) -> dict[str, list[str]]:
    """Bad input into the good database and (with --force) the good build."""
    paths = [str(p) for p in inputs]
    return {
        "ingest": [*paths, "--db", str(goods.db)],
        "build": [*paths, "--out", str(goods.build), "--force"],
    }


def _input_fault(name: str, make: Callable[[Path], Path | list[Path]], message: str, **kw):
    def argv(tmp: Path, goods: Goods) -> dict[str, list[str]]:
        made = make(tmp)
        return _against_goods(made if isinstance(made, list) else [made], goods)

    return Fault(name, ("ingest", "build"), argv, message, **kw)


def _txt(folder: Path, rows: list[dict], name: str = f"{STEM}.txt") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text("".join(txt_line(r) + "\n" for r in rows))
    return path


# ---------- inputs that cannot be read


def _unreadable_file_in_folder(tmp: Path) -> Path:
    folder = tmp / "US-101"
    _txt(folder / "a", make_rows(2, 3))
    _txt(folder / "b", make_rows(2, 3, first_vehicle=5)).chmod(0)
    return folder


def _unreadable_subfolder(tmp: Path) -> Path:
    folder = tmp / "US-101"
    _txt(folder / "a", make_rows(2, 3))
    _txt(folder / "b", make_rows(2, 3, first_vehicle=5))
    (folder / "b").chmod(0)
    return folder


def _unreadable_file_named(tmp: Path) -> Path:
    path = _txt(tmp, make_rows(2, 3))
    path.chmod(0)
    return path


def _file_in_unreadable_folder_named(tmp: Path) -> Path:
    path = _txt(tmp / "locked", make_rows(2, 3))
    (tmp / "locked").chmod(0)
    return path


def _fifo(tmp: Path) -> Path:
    path = tmp / f"{STEM}.txt"
    os.mkfifo(path)
    return path


def _fifo_in_folder(tmp: Path) -> Path:
    folder = tmp / "US-101"
    _txt(folder, make_rows(2, 3))
    os.mkfifo(folder / "pipe.txt")
    return folder


# ---------- damaged or odd encodings


def _damaged_deflate_zip(tmp: Path) -> Path:
    text = "".join(txt_line(r) + "\n" for r in make_rows(60, 60)).encode()
    path = tmp / "US-101-LosAngeles-CA.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(f"{STEM}.txt", text)
    data = bytearray(path.read_bytes())
    start = 30 + len(f"{STEM}.txt")  # local header, then the member's deflate data
    noise = random.Random(1)
    for offset in range(start + 200, start + 264):  # inside the deflate stream
        data[offset] = noise.randrange(256)
    path.write_bytes(bytes(data))
    return path


def _damaged_gz_in_zip(tmp: Path) -> Path:
    text = OLD_HEADER + "\n" + "".join(csv_line(r) + "\n" for r in make_rows(60, 60))
    data = bytearray(gzip.compress(text.encode(), compresslevel=1, mtime=0))
    noise = random.Random(0)
    at = int(len(data) * 0.7)  # past the first 64 KiB, which are read to tell the shape
    data[at : at + 50] = bytes(noise.randrange(256) for _ in range(50))
    path = tmp / "US-101-LosAngeles-CA.zip"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr(f"US-101/{STEM}.csv.gz", bytes(data))
    return path


def _gz_with_wrong_checksum(tmp: Path) -> Path:
    """Data that decompresses fine, but not to what was compressed (its CRC-32 differs)."""
    rows = make_rows(40, 40)  # more than the first 64 KiB, which are read to tell the shape
    text = OLD_HEADER + "\n" + "".join(csv_line(r) + "\n" for r in rows)
    data = bytearray(gzip.compress(text.encode(), mtime=0))
    data[-8] ^= 0xFF  # the trailer's CRC-32
    path = tmp / f"{STEM}.csv.gz"
    path.write_bytes(bytes(data))
    return path


def _empty_zip(tmp: Path) -> Path:
    path = tmp / "US-101-LosAngeles-CA.zip"
    zipfile.ZipFile(path, "w").close()
    return path


def _utf16(tmp: Path) -> Path:
    path = tmp / f"{STEM}.csv"
    text = OLD_HEADER + "\n" + "".join(csv_line(r) + "\n" for r in make_rows(2, 3))
    path.write_bytes(text.encode("utf-16"))
    return path


def _utf32(tmp: Path) -> Path:
    path = tmp / f"{STEM}.txt"
    path.write_bytes("".join(txt_line(r) + "\n" for r in make_rows(2, 3)).encode("utf-32-le"))
    return path


def _zip_bomb(tmp: Path) -> Path:
    """One NGSIM line repeated: 11 MB that deflate to about 11 kB (a thousand-fold)."""
    line = (txt_line(make_rows(1, 1)[0]) + "\n").encode()
    path = tmp / "US-101-LosAngeles-CA.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(f"us-101/{STEM}.txt", line * 100_000)
    return path


def _encrypted_member(tmp: Path) -> Path:
    """A member flagged as encrypted (zipfile cannot write one; the flag is what is read)."""
    path = tmp / "US-101-LosAngeles-CA.zip"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr(f"{STEM}.txt", "".join(txt_line(r) + "\n" for r in make_rows(2, 3)))
    data = bytearray(path.read_bytes())
    for magic, flag_at in ((b"PK\x03\x04", 6), (b"PK\x01\x02", 8)):
        data[data.find(magic) + flag_at] |= 0x1
    path.write_bytes(bytes(data))
    return path


def _mixed_line_endings(tmp: Path) -> Path:
    """The header and four rows end with CRLF, the rest with LF (a file pasted together)."""
    lines = [OLD_HEADER, *(csv_line(r) for r in make_rows(3, 4))]
    path = tmp / f"{STEM}.csv"
    path.write_bytes("".join(t + ("\r\n" if i < 5 else "\n") for i, t in enumerate(lines)).encode())
    return path


def _global_time_with_7_digits(tmp: Path) -> Path:
    """Global_Time as a spreadsheet prints it, 1.118847E+12: frames 100 ms apart share it."""
    rows = [{**r, "global_time": f"{r['global_time']:.6E}"} for r in make_rows(3, 20)]
    path = tmp / f"{STEM}.csv"
    path.write_text(OLD_HEADER + "\n" + "".join(csv_line(r) + "\n" for r in rows))
    return path


def _vehicle_id_zero(tmp: Path) -> Path:
    rows = make_rows(2, 3)
    rows[2]["vehicle_id"] = 0  # data row 3: line 4 after the header
    path = tmp / f"{STEM}.csv"
    path.write_text(OLD_HEADER + "\n" + "".join(csv_line(r) + "\n" for r in rows))
    return path


def _same_name_twice(tmp: Path) -> list[Path]:
    good = _txt(tmp / "a", make_rows(2, 3))
    rows = make_rows(2, 3, first_vehicle=5)
    bad = _txt(tmp / "b", rows, name=f"{STEM}.txt")
    bad.write_text(bad.read_text().replace(txt_line(rows[1]), txt_line(rows[1]) + " 7"))
    return [good, bad]


def _truncated_duckdb(goods: Goods, tmp: Path) -> Path:
    data = goods.db.read_bytes()
    path = tmp / "truncated.duckdb"
    path.write_bytes(data[: len(data) // 2])
    return path


def _checksum_failing_duckdb(goods: Goods, tmp: Path) -> Path:
    data = bytearray(goods.db.read_bytes())
    for offset in range(6 * 4096, 6 * 4096 + 64):  # inside the first block after the headers
        data[offset] ^= 0x5A
    path = tmp / "damaged.duckdb"
    path.write_bytes(bytes(data))
    return path


def _duckdb_edited(goods: Goods, tmp: Path, name: str, *statements: str) -> Path:
    """A copy of the good database with ``statements`` run on it."""
    import duckdb

    path = Path(shutil.copy(goods.db, tmp / name))
    with duckdb.connect(str(path)) as con:
        for statement in statements:
            con.execute(statement)
    return path


def _ingested_without_rows(goods: Goods, tmp: Path) -> Path:
    return _duckdb_edited(goods, tmp, "empty.duckdb", "delete from tracks", "delete from id_runs")


def _ingested_with_other_columns(goods: Goods, tmp: Path) -> Path:
    return _duckdb_edited(
        goods, tmp, "other.duckdb", "create or replace table tracks as select 1 as a"
    )


# ---------- faults of each command


def _db_input(make: Callable[[Goods, Path], Path]):
    def argv(tmp: Path, goods: Goods) -> dict[str, list[str]]:
        return _against_goods([make(goods, tmp)], goods)

    return argv


def _params(*args: str):
    def argv(tmp: Path, goods: Goods) -> dict[str, list[str]]:
        return {"build": [str(goods.raw), "--out", str(goods.build), "--force", *args]}

    return argv


def _output_is_input(tmp: Path, goods: Goods) -> dict[str, list[str]]:
    data = str(shutil.copy(goods.raw, tmp / f"{STEM}.txt"))
    return {"ingest": [data, "--db", data], "build": [data, "--out", data]}


def _output_in_read_only_folder(tmp: Path, goods: Goods) -> dict[str, list[str]]:
    locked = tmp / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    return {
        "ingest": [str(goods.raw), "--db", str(locked / "x.duckdb")],
        "build": [str(goods.raw), "--out", str(locked / "b")],
    }


def _output_in_unreadable_folder(tmp: Path, goods: Goods) -> dict[str, list[str]]:
    locked = tmp / "locked"
    locked.mkdir()
    locked.chmod(0)
    return {
        "ingest": [str(goods.raw), "--db", str(locked / "x.duckdb")],
        "build": [str(goods.raw), "--out", str(locked / "b")],
    }


def _unreadable_out_folder(tmp: Path, goods: Goods) -> dict[str, list[str]]:
    out = tmp / "b"
    out.mkdir()
    out.chmod(0)
    return {"build": [str(goods.raw), "--out", str(out), "--force"]}


def _sql(query: str):
    """`ngsim sql` on the good build; `{build}` and `{tmp}` in the query name folders."""

    def argv(tmp: Path, goods: Goods) -> dict[str, list[str]]:
        return {"sql": [str(goods.build), query.format(build=goods.build, tmp=tmp)]}

    return argv


def _manifest_not_json(tmp: Path, goods: Goods) -> dict[str, list[str]]:
    copy = tmp / "b"
    shutil.copytree(goods.build, copy)
    (copy / "manifest.json").write_text('{"task": "stp", "params": {"val_size": NaN')
    return {"sql": [str(copy), "select 1"], "explain": [str(copy), "--vehicle", "1"]}


def _readme_fault(name: str) -> Fault:
    make, pattern = README_CASES[name]
    return _input_fault(f"readme: {name}", make, pattern)


_NOT_JSON = r"manifest.json: not valid JSON"
_SQL_REFUSED = r"query failed: Permission Error: .*disabled"

FAULTS: tuple[Fault, ...] = (
    *(_readme_fault(name) for name in sorted(README_CASES)),
    _input_fault(
        "unreadable file in a folder",
        _unreadable_file_in_folder,
        rf"US-101/b/{STEM}.txt: cannot be read \(Permission denied\)",
        unprivileged=True,
    ),
    _input_fault(
        "unreadable sub-folder",
        _unreadable_subfolder,
        r"US-101/b: cannot be read \(Permission denied\)",
        unprivileged=True,
    ),
    _input_fault(
        "unreadable file named directly",
        _unreadable_file_named,
        rf"{STEM}.txt: cannot be read \(Permission denied\)",
        unprivileged=True,
    ),
    _input_fault(
        "file in an unreadable folder named directly",
        _file_in_unreadable_folder_named,
        rf"locked/{STEM}.txt: cannot be read \(Permission denied\)",
        unprivileged=True,
    ),
    _input_fault("fifo", _fifo, rf"{STEM}.txt: not a regular file or folder"),
    _input_fault("fifo in a folder", _fifo_in_folder, r"US-101/pipe.txt: not a regular file"),
    _input_fault(
        "damaged deflate data in a zip",
        _damaged_deflate_zip,
        rf"US-101-LosAngeles-CA.zip:{STEM}.txt: damaged compressed data in the zip archive",
    ),
    _input_fault(
        "damaged gzip inside a zip",
        _damaged_gz_in_zip,
        rf"zip:US-101/{STEM}.csv.gz: damaged gzip data",
    ),
    _input_fault(
        "gzip with a wrong checksum",
        _gz_with_wrong_checksum,
        rf"{STEM}.csv.gz: damaged gzip data \(CRC check failed",
    ),
    _input_fault("empty zip", _empty_zip, r"CA.zip: the zip archive is empty"),
    _input_fault("utf-16", _utf16, rf"{STEM}.csv: the file is UTF-16 text.*re-save it as UTF-8"),
    _input_fault("utf-32", _utf32, rf"{STEM}.txt: the file is UTF-32 text.*re-save it as UTF-8"),
    _input_fault(
        "zip bomb",
        _zip_bomb,
        rf"CA.zip:us-101/{STEM}.txt: expands [\d,]+-fold .* over the limit of 100-fold",
    ),
    _input_fault(
        "encrypted zip member",
        _encrypted_member,
        rf"CA.zip:{STEM}.txt: the member is encrypted",
    ),
    _input_fault(
        "mixed line endings",
        _mixed_line_endings,
        rf"{STEM}.csv, line 6: the line ends with LF, the lines before it with CRLF",
    ),
    _input_fault(
        "Global_Time with 7 significant digits",
        _global_time_with_7_digits,
        rf"{STEM}.csv, line 3, column Global_Time: frames 10 and 11 share the time"
        r" 1118847000000 \('1.118847E\+12'\): Global_Time was printed with too few digits",
    ),
    _input_fault(
        "vehicle id 0",
        _vehicle_id_zero,
        rf"{STEM}.csv, line 4, column Vehicle_ID: expected a vehicle id >= 1, got '0'",
    ),
    _input_fault(
        "two inputs of one name",
        _same_name_twice,
        rf"/b/{STEM}.txt, line 2: expected 18 whitespace-separated fields, found 19",
    ),
    Fault(
        "truncated DuckDB file",
        ("build",),
        _db_input(_truncated_duckdb),
        r"truncated.duckdb: damaged DuckDB database: IO Error",
    ),
    Fault(
        "checksum-failing DuckDB file",
        ("build",),
        _db_input(_checksum_failing_duckdb),
        r"damaged.duckdb: (cannot open as a|damaged) DuckDB database: .*checksum",
    ),
    Fault(
        "ingested database without rows",
        ("build",),
        _db_input(_ingested_without_rows),
        r"empty.duckdb: the ingested database holds no rows \(table tracks is empty\)",
    ),
    Fault(
        "database whose tracks has other columns",
        ("build",),
        _db_input(_ingested_with_other_columns),
        r"other.duckdb: not a database written by `ngsim ingest` \(table tracks lacks"
        r" column\(s\) segment, location, vehicle_id,",
    ),
    Fault("output is the input", ("ingest", "build"), _output_is_input, r"is (the input|not a)"),
    Fault(
        "output in a read-only folder",
        ("ingest", "build"),
        _output_in_read_only_folder,
        r"cannot write in (folder )?\S*locked \(.*Permission denied",
        unprivileged=True,
    ),
    Fault(
        "output in an unreadable folder",
        ("ingest", "build"),
        _output_in_unreadable_folder,
        r"locked/(x.duckdb|b): cannot be looked at \(Permission denied\)",
        unprivileged=True,
    ),
    Fault(
        "unreadable --out folder",
        ("build",),
        _unreadable_out_folder,
        r"--out \S+/b: cannot be read \(Permission denied\)",
        unprivileged=True,
    ),
    Fault(
        "history_step_frames=0",
        ("build",),
        _params("--set", "history_step_frames=0"),
        r"invalid parameter: history_step_frames must be >= 1, got 0",
    ),
    Fault(
        "history_frames=-30",
        ("build",),
        _params("--set", "history_frames=-30"),
        r"invalid parameter: history_frames must be >= 1, got -30",
    ),
    Fault(
        "cslstm grid of 63 cells",
        ("build",),
        _params("--preset", "cslstm", "--set", "cslstm_grid_cell_ft=9"),
        r"invalid parameter: cslstm_grid_reach_ft / cslstm_grid_cell_ft give 63 grid cells;"
        r" at most 62 are supported",
    ),
    Fault(
        "val-size inf",
        ("build",),
        _params("--val-size", "inf"),
        r"invalid parameter: val_size must be a finite number, got inf",
    ),
    Fault(
        "val and test fractions leave no training samples",
        ("build",),
        _params("--val-size", "0.9999", "--test-size", "0.9999"),
        r"invalid parameter: val_size \+ test_size must be below 1 as fractions, to leave"
        r" training samples; got 0.9999 \+ 0.9999",
    ),
    Fault(
        "val_size=nan",
        ("build",),
        _params("--set", "val_size=nan"),
        r"invalid parameter: val_size must be a finite number, got nan",
    ),
    Fault(
        "negative window",
        ("build",),
        _params("--set", "lateral_window_frames=-5"),
        r"lateral_window_frames must be >= 1, got -5",
    ),
    Fault(
        "required_lane_changes=-1",
        ("build",),
        _params("--set", "required_lane_changes=-1"),
        r"required_lane_changes must be >= 1, got -1",
    ),
    Fault(
        "NaN threshold",
        ("build",),
        _params("--set", "min_lateral_move_ft=nan"),
        r"min_lateral_move_ft must be a finite number, got nan",
    ),
    Fault(
        "combined_locations=mars",
        ("build",),
        _params("--set", "combined_locations=mars"),
        r"combined_locations must name sites among us-101, .*got mars",
    ),
    Fault(
        "task through --set",
        ("build",),
        _params("--set", "task=xyz"),
        r"--set task=xyz: the task is chosen with --task",
    ),
    Fault(
        "task=xyz",
        ("build",),
        _params("--task", "xyz"),
        r"--task expects one of stp, mtp, .*got 'xyz'",
    ),
    Fault("empty query", ("sql",), _sql(""), r"the query is empty"),
    *(
        Fault(f"sql {name}", ("sql",), _sql(statement), refused)
        for name, statement, refused in (
            ("copy to manifest", "copy (select 1 as a) to '{build}/manifest.json'", _SQL_REFUSED),
            ("copy to csv", "copy (select 1 as a) to '{tmp}/x.csv'", _SQL_REFUSED),
            ("copy to parquet", "copy tracks to '{tmp}/x.parquet' (format parquet)", _SQL_REFUSED),
            ("export database", "export database '{tmp}/e'", _SQL_REFUSED),
            ("install", "install httpfs", _SQL_REFUSED),
            ("load", "load httpfs", _SQL_REFUSED),
            ("attach", "attach '{tmp}/other.duckdb' as other", _SQL_REFUSED),
            ("read_csv", "select * from read_csv('/etc/passwd')", _SQL_REFUSED),
            (
                "read_parquet",
                "select * from read_parquet('{build}/part-00000.parquet')",
                _SQL_REFUSED,
            ),
            ("glob", "select * from glob('/*')", _SQL_REFUSED),
            ("set", "set enable_external_access = true", r"configuration has been locked"),
            ("create", "create table t as select 1", r"read-only"),
        )
    ),
    Fault("empty query", ("sql",), _sql(""), r"the query is empty"),
    *(
        Fault(f"sql: {statement.split()[0]} {i}", ("sql",), _sql(statement), refused)
        for i, (statement, refused) in enumerate(
            (
                ("copy (select 1 as a) to '{build}/manifest.json' (format csv)", _SQL_REFUSED),
                ("copy (select 1 as a) to '{tmp}/x.csv'", _SQL_REFUSED),
                ("copy tracks to '{tmp}/x.parquet' (format parquet)", _SQL_REFUSED),
                ("export database '{tmp}/e'", _SQL_REFUSED),
                ("install httpfs", _SQL_REFUSED),
                ("load httpfs", _SQL_REFUSED),
                ("attach '{tmp}/other.duckdb' as other", _SQL_REFUSED),
                ("select * from read_csv('/etc/passwd')", _SQL_REFUSED),
                ("select * from read_parquet('{build}/part-00000.parquet')", _SQL_REFUSED),
                ("select * from glob('/*')", _SQL_REFUSED),
                ("set enable_external_access = true", r"configuration has been locked"),
                ("create table t as select 1", r"read-only"),
            )
        )
    ),
    Fault("manifest not JSON", ("sql", "explain"), _manifest_not_json, _NOT_JSON),
)


def fault_cases() -> list[tuple[Fault, str]]:
    """Every (fault, command) pair, for parametrising a test."""
    return [(fault, command) for fault in FAULTS for command in fault.commands]


def case_id(case: tuple[Fault, str]) -> str:
    """A readable test id: `command: fault name`."""
    fault, command = case
    return re.sub(r"\s+", "-", f"{command}:{fault.name}")


# ================= run folders and builds tampered with (train / evaluate), issue 22 ==========
# A separate shape from FAULTS: each case damages a copy of a trained run folder (and of its
# build) and gives the `ngsim train` or `ngsim evaluate` command line that meets the damage;
# tests/cli/test_tampered_runs.py runs them. torch is imported only inside the cases.


@dataclass(frozen=True)
class RunFault:
    """A damaged run folder or build: `tamper(run, build)` returns the argv that meets it."""

    name: str
    tamper: Callable[[Path, Path], list[str]]
    message: str  # regex searched in the one line on stderr


def _evaluate(run: Path, build: Path) -> list[str]:
    return ["evaluate", str(run), "--data", str(build)]


def _resume(run: Path, build: Path) -> list[str]:
    return ["train", str(build), "--out", str(run), "--epochs", "2"]


def _flip_bytes(path: Path, count: int, seed: int = 0, skip: int = 0) -> None:
    """`count` bytes of `path` (past its first `skip`) XOR-ed with a random non-zero byte."""
    data = bytearray(path.read_bytes())
    noise = random.Random(seed)
    for offset in noise.sample(range(skip, len(data)), count):
        data[offset] ^= noise.randrange(1, 256)
    path.write_bytes(bytes(data))


def _rewrite_checkpoint(path: Path, change: Callable[[dict], None]) -> None:
    """Load a checkpoint, change it, save it again with a sound digest (a deliberate edit)."""
    import torch

    from model.checkpoints import DIGEST_KEY, save_checkpoint

    state = torch.load(path, weights_only=True)
    state.pop(DIGEST_KEY, None)
    change(state)
    save_checkpoint(state, path)


def _edit_json(path: Path, **changes: object) -> None:
    import json

    value = json.loads(path.read_text())
    value.update(changes)
    path.write_text(json.dumps(value))


def _text_best(run: Path, build: Path) -> list[str]:
    (run / "best.pt").write_text("these are not the weights you are looking for\n")
    return _evaluate(run, build)


class _Payload:
    """An object whose unpickling would create a folder (it must never run)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.mkdir, (str(self.marker),))


def _malicious_best(run: Path, build: Path) -> list[str]:
    import torch

    torch.save({"model": {"w": _Payload(run / "PWNED")}, "epoch": 1}, run / "best.pt")
    return _evaluate(run, build)


def _string_statistics(run: Path, build: Path) -> list[str]:
    _edit_json(run / "standardisation.json", input_mean="ab", input_std="cd")
    return _evaluate(run, build)


def _zero_input_std(run: Path, build: Path) -> list[str]:
    _edit_json(run / "standardisation.json", input_std=[0.0, 1.0])
    return _evaluate(run, build)


def _future_points_ten(run: Path, build: Path) -> list[str]:
    _edit_json(run / "config.json", future_points="ten")
    return _evaluate(run, build)


def _truncated_last(run: Path, build: Path) -> list[str]:
    data = (run / "last.pt").read_bytes()
    (run / "last.pt").write_bytes(data[: len(data) // 2])
    return _resume(run, build)


def _bit_flipped_last(run: Path, build: Path) -> list[str]:
    _flip_bytes(run / "last.pt", 2000, seed=3)
    return _resume(run, build)


def _bit_flipped_best(run: Path, build: Path) -> list[str]:
    _flip_bytes(run / "best.pt", 2000, seed=4)
    return _evaluate(run, build)


def _nan_weights(run: Path, build: Path) -> list[str]:
    def poison(state: dict) -> None:
        name = next(k for k, v in state["model"].items() if v.is_floating_point())
        state["model"][name].view(-1)[0] = float("nan")

    _rewrite_checkpoint(run / "best.pt", poison)
    return _evaluate(run, build)


def _mtp_checkpoint_in_stp_run(run: Path, build: Path) -> list[str]:
    # the STP and MTP GR networks have the same weights' shapes: only the record tells them apart
    _rewrite_checkpoint(run / "best.pt", lambda state: state["config"].update(task="mtp"))
    return _evaluate(run, build)


def _damaged_shard(argv: Callable[[Path, Path], list[str]]):
    def tamper(run: Path, build: Path) -> list[str]:
        _flip_bytes(build / "shards" / "part-00000.parquet", 64, seed=5, skip=4)
        return argv(run, build)

    return tamper


_SHA_MISMATCH = r"part-00000\.parquet: does not match the manifest's sha256: the build is damaged"
_DIGEST = r"best\.pt: (its bytes do not match the digest|cannot load \(cut short or damaged)"
RUN_FAULTS: tuple[RunFault, ...] = (
    RunFault("text best.pt", _text_best, r"best\.pt: not a checkpoint written by `ngsim train`"),
    RunFault("malicious-pickle best.pt", _malicious_best, r"best\.pt: refused: it holds objects"),
    RunFault("bit-flipped best.pt", _bit_flipped_best, _DIGEST),
    RunFault(
        "string statistics",
        _string_statistics,
        r"standardisation\.json: input_mean must be a list of two numbers",
    ),
    RunFault(
        "zero input_std",
        _zero_input_std,
        r"standardisation\.json: input_std\[0\] must be a finite number above 0, got 0\.0",
    ),
    RunFault(
        "future_points ten",
        _future_points_ten,
        r"config\.json: future_points must be a whole number, got 'ten'",
    ),
    RunFault("truncated last.pt", _truncated_last, r"last\.pt: cannot load \(cut short or damaged"),
    RunFault("bit-flipped last.pt", _bit_flipped_last, _DIGEST.replace("best", "last")),
    RunFault("NaN weights", _nan_weights, r"best\.pt: weight '.*' holds NaN or infinite values"),
    RunFault(
        "MTP checkpoint in an STP run",
        _mtp_checkpoint_in_stp_run,
        r"best\.pt: written by a run with task='mtp', but this run's config\.json says task='stp'",
    ),
    RunFault("damaged shard: evaluate", _damaged_shard(_evaluate), _SHA_MISMATCH),
    RunFault(
        "damaged shard: train",
        _damaged_shard(lambda run, build: ["train", str(build), "--out", str(run / "new")]),
        _SHA_MISMATCH,
    ),
)


# ---------- i22 outputs: where export writes, and --force onto folders it cannot replace


def _export_into(where: Callable[[Path, Goods], Path]):
    def argv(tmp: Path, goods: Goods) -> dict[str, list[str]]:
        return {"export": [str(goods.build), "--out", str(where(tmp, goods)), "--force"]}

    return argv


def _users_folder(tmp: Path, goods: Goods) -> Path:
    folder = tmp / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("the user's own file\n")
    return folder


def _read_only_export(tmp: Path, goods: Goods) -> Path:
    folder = tmp / "old-export"
    folder.mkdir()
    (folder / "export.json").write_text('{"format": "cslstm-mat", "files": {}}\n')
    (folder / "TrainSet.mat").write_bytes(b"old")
    folder.chmod(0o555)
    return folder


def _read_only_build(tmp: Path, goods: Goods) -> dict[str, list[str]]:
    folder = tmp / "old-build"
    shutil.copytree(goods.build, folder)
    folder.chmod(0o555)
    return {"build": [str(goods.raw), "--out", str(folder), "--force"]}


FAULTS = (
    *FAULTS,
    Fault(
        "export --out is its build",
        ("export",),
        _export_into(lambda tmp, goods: goods.build),
        r"--out .* is the input .*: choose another --out",
    ),
    Fault(
        "export --out holds its build",
        ("export",),
        _export_into(lambda tmp, goods: goods.build.parent),
        r"--out .* holds the input .*: choose another --out",
    ),
    Fault(
        "export --force onto the user's files",
        ("export",),
        _export_into(_users_folder),
        r"holds files that are not an ngsim export; choose another --out",
    ),
    Fault(
        "export --force onto a read-only export",
        ("export",),
        _export_into(lambda tmp, goods: _read_only_export(tmp, goods)),
        r"cannot replace it, .*old-export is read-only",
        unprivileged=True,
    ),
    Fault(
        "build --force onto a read-only build",
        ("build",),
        _read_only_build,
        r"cannot replace it, .*old-build is read-only",
        unprivileged=True,
    ),
)


# ---------- i22 round three: read-only outputs of the commands without --force


def _read_only_db(tmp: Path, goods: Goods) -> dict[str, list[str]]:
    old = tmp / "old.duckdb"
    shutil.copy(goods.db, old)
    old.chmod(0o444)
    return {"ingest": [str(goods.raw), "--db", str(old)]}


def _read_only_recording(tmp: Path, goods: Goods) -> dict[str, list[str]]:
    old = tmp / f"{STEM}.txt"
    old.write_text("an earlier recording\n")
    old.chmod(0o444)
    return {"synth": ["--out", str(old), "--minutes", "0.2"]}


def _in_read_only_folder(tmp: Path, goods: Goods) -> dict[str, list[str]]:
    folder = tmp / "locked"
    folder.mkdir()
    folder.chmod(0o555)
    return {
        "synth": ["--out", str(folder / f"{STEM}.txt"), "--minutes", "0.2"],
        # refused before any request: the address answers nothing
        "download": ["--out", str(folder / "ngsim"), "--base-url", "http://127.0.0.1:9"],
    }


def _read_only_download(tmp: Path, goods: Goods) -> dict[str, list[str]]:
    folder = tmp / "ngsim"
    folder.mkdir()
    (folder / "download.json").write_text('{"dataset": "8ect-6jqj", "files": {}}\n')
    folder.chmod(0o555)
    return {"download": ["--out", str(folder), "--base-url", "http://127.0.0.1:9"]}


FAULTS = (
    *FAULTS,
    Fault(
        "ingest --db onto a read-only database",
        ("ingest",),
        _read_only_db,
        r"--db .*old\.duckdb is read-only; make it writable or choose another --db",
        unprivileged=True,
    ),
    Fault(
        "synth --out onto a read-only file",
        ("synth",),
        _read_only_recording,
        r"--out .*\.txt is read-only; make it writable or choose another --out",
        unprivileged=True,
    ),
    Fault(
        "output in a read-only folder (synth, download)",
        ("synth", "download"),
        _in_read_only_folder,
        r"--out .*: cannot write in .*locked, it is read-only",
        unprivileged=True,
    ),
    Fault(
        "download into a read-only download folder",
        ("download",),
        _read_only_download,
        r"--out .*ngsim: cannot write in .*ngsim, it is read-only",
        unprivileged=True,
    ),
)


def _explain(*args: str):
    def argv(tmp: Path, goods: Goods) -> dict[str, list[str]]:
        return {"explain": [str(goods.build), *args]}

    return argv


FAULTS = (
    *FAULTS,
    Fault(
        "vehicle id not a number",
        ("explain",),
        _explain("--vehicle", "abc"),
        r"^error: Invalid value for '--vehicle': .*integer.* \(see `.* explain -h`\)$",
        exit_code=2,
    ),
    Fault(
        "vehicle id missing",
        ("explain",),
        _explain(),
        r"^error: Missing option '--vehicle'",
        exit_code=2,
    ),
)
