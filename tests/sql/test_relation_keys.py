"""Every relation's header says what one row is: that key is unique on a synthetic build.

The key is read from the header line `one row per (a, b, ...)` (or `one row per a`, or
`one row.` for a single row); a file whose header says neither fails here, so a new file
gets its key checked without writing a test. Each task is built once from a short
synthetic recording and every relation it ran is checked in its `inspect.duckdb`, the
streamed MTP mart run over the whole recording.
"""

from __future__ import annotations

import re
from pathlib import Path

import duckdb
import pytest

from ngsim_pipeline.build import INSPECT_DB_NAME, build
from ngsim_pipeline.params import PRESETS
from ngsim_pipeline.pipeline import bind_values
from ngsim_pipeline.sql_files import TASKS, SqlRelation, pipeline_relations
from ngsim_pipeline.synth import SynthConfig, simulate, write_recording

_KEY = re.compile(r"one row per (?:kept )?\(([a-z0-9_, ]+)\)")
_ONE_COLUMN = re.compile(r"one row per ([a-z0-9_]+)[.;:,]")
_SINGLE_ROW = re.compile(r"(?m)^one row\.")
PRESET_OF = {params.task: params for params in PRESETS.values()}


def header_key(relation: SqlRelation) -> tuple[str, ...]:
    """The key columns the header names; () for a relation of one row."""
    found = _KEY.search(relation.header) or _ONE_COLUMN.search(relation.header)
    if found is not None:
        return tuple(column.strip() for column in found.group(1).split(","))
    if _SINGLE_ROW.search(relation.header):
        return ()
    raise AssertionError(f"{relation.path.name}: the header names no `one row per (...)` key")


def test_the_key_is_read_from_the_header() -> None:
    def key_of(header: str) -> tuple[str, ...]:
        text = "\n".join(f"-- {line}" for line in header.splitlines()) + "\nselect 1\n"
        return header_key(SqlRelation("r", "l", Path("01_r.sql"), text))

    assert key_of("r: what.\none row per (segment, vehicle_id); more") == ("segment", "vehicle_id")
    assert key_of("r: a row.\none row per segment.") == ("segment",)
    assert key_of("r: kept rows.\none row per kept (ds_id, frame).") == ("ds_id", "frame")
    assert key_of("r: the sizes.\none row.") == ()
    with pytest.raises(AssertionError, match="names no"):
        key_of("r: rows.\none row for each vehicle")


@pytest.mark.parametrize("relation", pipeline_relations(), ids=lambda r: r.path.stem)
def test_every_header_names_a_key(relation: SqlRelation) -> None:
    header_key(relation)


@pytest.fixture(scope="module")
def raw_recording(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("raw") / "trajectories-0750am-0805am.csv"
    write_recording(simulate(SynthConfig(minutes=1.5, seed=5)), path, fmt="csv")
    return path


def _rows_and_duplicates(
    con: duckdb.DuckDBPyConnection, query: str, values: dict, key: tuple[str, ...]
) -> tuple[int, int]:
    """The relation's rows, and how many keys (or rows beyond one, for no key) repeat."""
    ((rows,),) = con.execute(f"select count(*) from ({query})", values).fetchall()
    if not key:
        return rows, rows - 1
    columns = ", ".join(key)
    ((n,),) = con.execute(
        f"select count(*) from (select {columns} from ({query}) group by all having count(*) > 1)",
        values,
    ).fetchall()
    return rows, n


@pytest.mark.parametrize("task", TASKS)
def test_each_relation_is_unique_on_its_header_key(task, raw_recording, tmp_path) -> None:
    params = PRESET_OF[task].replace(val_size=0.2) if task == "stp" else PRESET_OF[task]
    # smoothed, so that int_tracks_smoothed holds rows too (it is empty when smoothing is off)
    params = params.replace(smoothing="sema")
    out = tmp_path / task
    build([raw_recording], out, params=params, progress=False)
    con = duckdb.connect(str(out / INSPECT_DB_NAME), read_only=True)
    try:
        checked = 0
        for relation in pipeline_relations(task):
            key = header_key(relation)
            query, values = f"select * from {relation.name}", {}
            if relation.streamed_by:
                # the streamed mart over the whole recording, as one window
                ((segment,),) = con.execute("select min(segment) from stg_segments").fetchall()
                window = {"stream_segment": segment, "frame_from": 0, "frame_to": 2**31 - 1}
                query, values = relation.text, bind_values(relation, params, window)
            rows, repeated = _rows_and_duplicates(con, query, values, key)
            assert rows > 0, f"{relation.name} is empty on the {task} build: nothing checked"
            assert repeated == 0, (relation.name, key)
            checked += 1
        assert checked == len(pipeline_relations(task))
    finally:
        con.close()


def test_a_repeated_key_is_counted() -> None:
    con = duckdb.connect()
    query = "select * from (values (1, 1), (1, 2), (2, 1), (2, 1)) as t (a, b)"
    assert _rows_and_duplicates(con, query, {}, ("a", "b")) == (4, 1)
    assert _rows_and_duplicates(con, query, {}, ("a",)) == (4, 2)
    assert _rows_and_duplicates(con, query, {}, ()) == (4, 3)
