"""The gather helpers shared by the STP and MTP shard writers (ngsim_pipeline.row_gather)."""

from __future__ import annotations

import duckdb
import numpy as np
import pytest

from ngsim_pipeline.errors import NgsimError
from ngsim_pipeline.params import BuildParams
from ngsim_pipeline.row_gather import (
    columns_by_row,
    future_offsets,
    history_offsets,
    relative_positions,
)


def _rows_table(numbers: list[int]) -> duckdb.DuckDBPyConnection:
    con = duckdb.connect()
    con.execute("create table rows_relation (track_row bigint, local_x double)")
    for number in numbers:
        con.execute("insert into rows_relation values ($n, $x)", {"n": number, "x": number * 10.0})
    return con


def test_rows_are_placed_by_their_number_not_their_order() -> None:
    con = _rows_table([2, 0, 3, 1])
    columns = columns_by_row(con, "rows_relation", ("local_x",))
    assert columns["local_x"].tolist() == [0.0, 10.0, 20.0, 30.0]


@pytest.mark.parametrize("numbers", [[0, 2], [0, 1, 1], [-1, 0], [1, 2]])
def test_a_numbering_other_than_0_to_n_is_refused(numbers) -> None:
    with pytest.raises(NgsimError, match="rows_relation: track_row must number the rows"):
        columns_by_row(_rows_table(numbers), "rows_relation", ("local_x",))


def test_offsets_follow_the_paper_sampling() -> None:
    params = BuildParams()
    assert history_offsets(params).tolist() == list(range(-30, 1, 2))
    assert future_offsets(params).tolist() == list(range(5, 51, 5))


def test_positions_are_subtracted_in_double_and_rounded_once() -> None:
    # 1e8 + 0.3 has no float32 of its own: rounding before subtracting would give 0 or 8
    xy = np.array([[100_000_000.3, 2.0], [5.0, 4.0], [7.5, -1.0]])
    rows = np.array([[0, 2], [1, 1]])
    out = relative_positions(xy, rows, np.array([[100_000_000.0, 1.0], [1.0, 0.5]]))
    assert out.dtype == np.float32 and out.shape == (2, 2, 2)
    assert out[0, 0, 0] == np.float32(100_000_000.3 - 100_000_000.0)
    assert out[0, 0, 0] != np.float32(np.float32(100_000_000.3) - np.float32(100_000_000.0))
    assert out[0, 1].tolist() == [float(np.float32(7.5 - 100_000_000.0)), -2.0]
    assert out[1].tolist() == [[4.0, 3.5], [4.0, 3.5]]
