"""Fixtures shared across the test layers (cases and factories live in tests/support/)."""

from __future__ import annotations

from pathlib import Path

import polars as pl
import pytest

from tests.support.segment_files import case_tracks, write_segment_csv


@pytest.fixture
def one_thread():
    """Torch on one thread for a test: small layers on a busy machine spin with more."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def input_csv(tmp_path_factory) -> Path:
    """Two hand-made STP cases as one per-segment CSV (slot ties, the 1000 ft edge)."""
    tracks = pl.concat(
        [
            case_tracks("slot_ties_smaller_id_and_duplicates"),
            case_tracks("t3_exactly_1000ft_and_999.99").with_columns(pl.col("vehicle_id") + 100),
        ]
    )
    return write_segment_csv(tracks, tmp_path_factory.mktemp("raw"))
