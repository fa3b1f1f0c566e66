"""Star-graph batching (docs/selection.md §3, Graph) against PyG's Batch of per-sample graphs."""

from __future__ import annotations

import pytest
import torch
from torch_geometric.data import Batch, Data

from model.graph import collate_star_graphs, star_edge_index

pytestmark = pytest.mark.usefixtures("one_thread")


def _star_by_hand(hist: torch.Tensor, mask: torch.Tensor, fut: torch.Tensor) -> Data:
    """One sample's graph, written out edge by edge as docs/selection.md words it."""
    slots = [s for s in range(mask.numel()) if mask[s]]
    m = len(slots) - 1
    edges = [(0, 0)] + [(j, 0) for j in range(1, m + 1)] + [(0, j) for j in range(1, m + 1)]
    return Data(x=hist[slots], edge_index=torch.tensor(edges).t().reshape(2, -1), y=fut)


def _masks() -> torch.Tensor:
    return torch.tensor(
        [
            [1, 0, 0, 0, 0, 0, 0, 0, 0],  # no neighbour: the self-loop alone
            [1, 1, 1, 1, 1, 1, 1, 1, 1],  # all eight
            [1, 0, 1, 0, 1, 0, 0, 1, 0],  # gaps: slot 4 stays node 2
            [1, 1, 0, 0, 0, 0, 0, 0, 1],
        ],
        dtype=torch.bool,
    )


def test_edge_index_matches_pyg_batch_of_hand_built_graphs() -> None:
    mask = _masks()
    hist = torch.randn(4, 9, 16, 2)
    fut = torch.randn(4, 10, 2)
    batch = collate_star_graphs(hist, mask, fut)
    expected = Batch.from_data_list([_star_by_hand(hist[b], mask[b], fut[b]) for b in range(4)])
    assert torch.equal(batch.edge_index, expected.edge_index)
    assert torch.equal(batch.x, expected.x)
    assert torch.equal(batch.batch, expected.batch)
    assert torch.equal(batch.ptr, expected.ptr)
    assert batch.num_graphs == 4
    # targets come after 1, 9 and 4 nodes
    assert torch.equal(batch.target_index, torch.tensor([0, 1, 10, 14]))


def test_edge_count_is_2m_plus_1_and_self_loop_once() -> None:
    mask = _masks()
    edge_index, ptr = star_edge_index(mask)
    m = mask[:, 1:].sum(1)
    assert edge_index.shape == (2, int((2 * m + 1).sum()))
    self_loops = edge_index[0] == edge_index[1]
    assert torch.equal(edge_index[0, self_loops], ptr[:-1])  # one per sample, on its target


def test_first_sample_without_neighbours_is_a_self_loop() -> None:
    edge_index, ptr = star_edge_index(_masks()[:1])
    assert edge_index.tolist() == [[0], [0]]
    assert ptr.tolist() == [0, 1]


def test_to_pyg_keeps_the_layout() -> None:
    batch = collate_star_graphs(torch.randn(4, 9, 16, 2), _masks(), torch.randn(4, 10, 2))
    pyg = batch.to_pyg()
    assert pyg.num_graphs == 4
    assert torch.equal(pyg.edge_index, batch.edge_index)
