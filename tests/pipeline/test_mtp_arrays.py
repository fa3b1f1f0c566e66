"""The MTP writer's slot lookup agrees with a plain loop, for small ids and for huge ones."""

from __future__ import annotations

import numpy as np
import pytest

from ngsim_pipeline.tasks.mtp import arrays as mtp_arrays


def _by_loop(sample, node, vehicle, centre_sample, slot_vehicles) -> np.ndarray:
    """For each centre's slot: the node of its sample holding that vehicle, or -1."""
    out = np.full(slot_vehicles.shape, -1)
    for i, s in enumerate(centre_sample):
        for j, v in enumerate(slot_vehicles[i]):
            hits = np.flatnonzero((sample == s) & (vehicle == v))
            if v != 0 and len(hits):
                out[i, j] = node[hits[0]]
    return out


@pytest.mark.parametrize("id_offset", [0, 3_000_000_000 - 100])
def test_slot_nodes_match_a_loop(id_offset: int) -> None:
    rng = np.random.default_rng(7)
    n_samples, per_sample = 40, 6
    sample = np.repeat(np.arange(n_samples), per_sample)
    node = np.tile(np.arange(per_sample), n_samples)
    ids = np.arange(1, 60, dtype=np.int64) + id_offset
    vehicle = np.concatenate([rng.choice(ids, per_sample, replace=False) for _ in sample[::6]])
    centre_sample = rng.integers(0, n_samples, 50)
    # slots hold node vehicles, vehicles of no node, and empty slots (0)
    slot_vehicles = np.where(
        rng.random((50, 8)) < 0.2, 0, rng.choice(np.append(ids, ids[-1] + 5), (50, 8))
    )
    got = mtp_arrays._slot_nodes(sample, node, vehicle, centre_sample, slot_vehicles)
    want = _by_loop(sample, node, vehicle, centre_sample, slot_vehicles)
    np.testing.assert_array_equal(got, want)
    assert (want >= 0).any() and (want == -1).any()
