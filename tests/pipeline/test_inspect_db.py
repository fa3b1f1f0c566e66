"""`inspect.duckdb` is written once at the end; relations kept as views read the same rows.

The pipeline runs in an in-memory DuckDB; `inspect.duckdb` gets every table, and the
relations marked `-- inspected as: view` as their SQL. Opened alone, each such view must
give the rows the build ran on (compared with the relation recomputed as a table).
"""

from __future__ import annotations

import re

import duckdb
import pytest

from ngsim_pipeline.build import INSPECT_DB_NAME, build
from ngsim_pipeline.inspect import open_build
from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.pipeline import run_relation
from ngsim_pipeline.sql_files import pipeline_relations
from ngsim_pipeline.synth import SynthConfig, simulate, write_recording


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("raw")
    path = folder / "trajectories-0750am-0805am.csv"
    write_recording(simulate(SynthConfig(minutes=1.5, seed=5)), path, fmt="csv")
    out = tmp_path_factory.mktemp("build") / "b"
    build([path], out, params=BuildParams(val_size=0.2), progress=False)
    return out


def test_every_relation_of_the_task_is_queryable(build_dir) -> None:
    with open_build(build_dir) as built:
        names = built.relations()
        for relation in pipeline_relations("stp"):
            assert relation.name in names
            # the synthetic recording gives every relation rows (the smoothed positions are
            # empty unless the build smooths)
            n = built.sql(f"select count(*) as n from {relation.name}")["n"][0]
            assert n > 0 or relation.name == "int_tracks_smoothed", relation


def test_old_names_are_views_with_the_new_relations_rows(build_dir) -> None:
    compat = [r for r in pipeline_relations("stp") if r.layer == "compat"]
    assert {r.name for r in compat} == {"int_candidates_judged", "int_samples", "shard_samples"}
    with open_build(build_dir) as built:
        for relation in compat:
            (new,) = re.findall(r"^select \* from ([a-z_]+)$", relation.text, re.M)
            assert new != relation.name
            n_old = built.sql(f"select count(*) as n from {relation.name}")["n"][0]
            n_new = built.sql(f"select count(*) as n from {new}")["n"][0]
            differ = built.sql(
                f"select count(*) as n from (select * from {relation.name}"
                f" except all select * from {new})"
            )["n"][0]
            assert (n_old, differ) == (n_new, 0) and n_new > 0, relation.name


def test_inspected_views_are_views_with_the_tables_rows(build_dir) -> None:
    as_views = [r for r in pipeline_relations("stp") if r.is_inspected_as_view]
    assert [r.name for r in as_views] == [
        "int_tracks_smoothed",
        "int_tracks_ordered",
        "int_stp_track_rows",
    ]
    con = duckdb.connect(str(build_dir / INSPECT_DB_NAME), read_only=True)
    try:
        kinds = dict(
            con.execute("select table_name, table_type from information_schema.tables").fetchall()
        )
        assert kinds["int_tracks_ordered"] == "VIEW"
        assert kinds["int_stp_track_rows"] == "VIEW"
        # never tables in the build either: the report's rows and the plot's histogram
        assert kinds["int_quality_rows"] == "VIEW"
        assert kinds["int_quality_accelerations"] == "VIEW"
        assert kinds["tracks"] == "BASE TABLE"
        # recompute the relations as tables in memory from the stored inputs
        memory = duckdb.connect()
        memory.execute("attach $p as built (read_only)", {"p": str(build_dir / INSPECT_DB_NAME)})
        for table in (
            "tracks",
            "stg_segments",
            "int_smoothing_kernel",
            "int_tracks_smoothed",
            "int_slots",
            "int_stp_candidates_judged",
        ):
            memory.execute(f"create table {table} as select * from built.{table}")
        params = BuildParams(val_size=0.2)
        for relation in pipeline_relations("stp"):
            if relation.name in (
                "stg_tracks",
                "int_tracks_positioned",
                "int_tracks_ordered",
                "int_stp_track_rows",
            ):
                run_relation(memory, relation, params)
        query = "select * from {} order by segment, vehicle_id, frame_id"
        from_view = memory.execute(query.format("built.int_tracks_ordered")).fetchall()
        recomputed = memory.execute(query.format("int_tracks_ordered")).fetchall()
        assert len(from_view) > 1000
        assert from_view == recomputed
        query = "select * from {} order by track_row"
        from_view = memory.execute(query.format("built.int_stp_track_rows")).fetchall()
        recomputed = memory.execute(query.format("int_stp_track_rows")).fetchall()
        assert len(from_view) > 1000
        assert from_view == recomputed
        memory.close()
    finally:
        con.close()


def test_a_smoothed_builds_positions_are_kept_as_their_sql(tmp_path) -> None:
    # int_tracks_smoothed is a view in inspect.duckdb: queried there it gives the positions
    # the build ran on, so the report recomputed from it is the one the build stored
    path = tmp_path / "trajectories-0750am-0805am.csv"
    write_recording(simulate(SynthConfig(minutes=0.5, seed=8)), path, fmt="csv")
    params = BuildParams(val_size=0.2, smoothing="sema")
    build([path], tmp_path / "b", params=params, progress=False)
    inspect_path = str(tmp_path / "b" / INSPECT_DB_NAME)
    con = duckdb.connect(inspect_path, read_only=True)
    try:
        kinds = dict(
            con.execute("select table_name, table_type from information_schema.tables").fetchall()
        )
        assert kinds["int_tracks_smoothed"] == "VIEW"
        ((n, moved),) = con.execute(
            "select count(*), count(*) filter (where local_y <> local_y_raw)"
            " from int_tracks_smoothed"
        ).fetchall()
        assert n > 1000 and moved > n // 2
        stored = con.execute("select * from int_quality_checks order by all").fetchall()
    finally:
        con.close()
    memory = duckdb.connect()
    memory.execute("attach $p as built (read_only)", {"p": inspect_path})
    memory.execute("create table int_tracks_smoothed as select * from built.int_tracks_smoothed")
    for table in ("tracks", "stg_segments", "int_smoothing_kernel"):
        memory.execute(f"create table {table} as select * from built.{table}")
    for relation in pipeline_relations("stp"):
        if relation.name == "stg_tracks" or relation.layer == "quality":
            run_relation(memory, relation, params)
    recomputed = memory.execute("select * from int_quality_checks order by all").fetchall()
    assert [row[1] for row in recomputed] == ["raw", "smoothed"]
    assert recomputed == stored
    memory.close()
