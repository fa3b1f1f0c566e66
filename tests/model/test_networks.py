"""The networks of docs/selection.md §6: sizes, reprs, shapes, and which inputs each one sees."""

from __future__ import annotations

import pytest
import torch

from model.graph import collate_star_graphs
from model.networks import GNNRNN, FutureDecoder, HistoryEncoder, InteractionEncoder

pytestmark = pytest.mark.usefixtures("one_thread")


def _lstm(i: int, h: int) -> int:
    return 4 * (i * h + h * h + 2 * h)


def _gat(i: int, o: int, heads: int) -> int:
    return i * heads * o + 3 * heads * o  # lin (no bias), att_src, att_dst, bias


# By hand from the layer sizes: Linear(2,16), GRU(16,32), Linear(32,32), decoder LSTM x2 + Linear
_HISTORY = (2 * 16 + 16) + 3 * (16 * 32 + 32 * 32 + 2 * 32) + (32 * 32 + 32)
_INTERACTION = _gat(32, 32, 3) + _gat(96, 32, 3) + (96 * 32 + 32)
_HEAD = 64 * 2 + 2


@pytest.mark.parametrize(
    ("channels", "expected"),
    [
        ("gr", 88_562),
        ("g", 80_370),
        ("r", 64_402),
    ],
)
def test_parameter_counts_are_the_papers(channels: str, expected: int) -> None:
    net = GNNRNN(channels)
    width = 32 * len(channels)
    by_hand = _HISTORY + (_INTERACTION if "g" in channels else 0)
    by_hand += _lstm(width, 64) + _lstm(64, 64) + _HEAD
    assert by_hand == expected
    assert sum(p.numel() for p in net.parameters()) == expected


def test_reprs() -> None:
    assert str(GNNRNN("g")) == "GNNRNN('g', future_points=10)"
    assert str(HistoryEncoder()) == "HistoryEncoder(2, 32, embedding=16, hidden=32)"
    assert str(InteractionEncoder()) == "InteractionEncoder(32, 32, hidden=32, heads=3)"
    assert str(FutureDecoder(64)) == "FutureDecoder(64, 2, hidden=64, layers=2, steps=10)"


def _batch() -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    torch.manual_seed(0)
    mask = torch.ones(5, 9, dtype=torch.bool)
    mask[0, 1:] = False
    mask[2, 3:6] = False
    b = collate_star_graphs(torch.randn(5, 9, 16, 2) * 10, mask, torch.zeros(5, 10, 2))
    return b.x, b.edge_index, b.target_index


def test_output_shapes() -> None:
    x, edge_index, target = _batch()
    assert HistoryEncoder()(x).shape == (x.shape[0], 32)
    assert InteractionEncoder()(torch.randn(x.shape[0], 32), edge_index, target).shape == (5, 32)
    assert FutureDecoder(32)(torch.randn(5, 32)).shape == (5, 10, 2)
    for channels in ("gr", "g", "r"):
        assert GNNRNN(channels)(x, edge_index, target).shape == (5, 10, 2)


def test_only_interaction_models_see_neighbours() -> None:
    x, edge_index, target = _batch()
    moved = x.clone()
    neighbour = torch.ones(x.shape[0], dtype=torch.bool)
    neighbour[target] = False
    moved[neighbour] += 25.0  # every neighbour 25 ft further
    for channels, sees in (("r", False), ("g", True), ("gr", True)):
        torch.manual_seed(1)
        net = GNNRNN(channels).eval()
        with torch.no_grad():
            a, b = net(x, edge_index, target), net(moved, edge_index, target)
        assert torch.equal(a[0], b[0])  # sample 0 has no neighbour
        assert (not torch.allclose(a[1:], b[1:])) == sees


def test_leaky_relu_is_the_only_activation() -> None:
    acts = {type(m).__name__ for m in GNNRNN("gr").modules() if "LU" in type(m).__name__}
    assert acts == {"LeakyReLU"}
    assert all(
        m.negative_slope == 0.1 for m in GNNRNN("gr").modules() if isinstance(m, torch.nn.LeakyReLU)
    )


def test_reset_parameters_redraws_weights() -> None:
    net = GNNRNN("gr")
    before = [p.clone() for p in net.parameters()]
    net.reset_parameters()
    assert any(not torch.equal(a, b) for a, b in zip(before, net.parameters(), strict=True))


def test_model_package_never_imports_ngsim_pipeline() -> None:
    import ast
    from pathlib import Path

    import model

    for path in Path(model.__file__).parent.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            assert not any(n.split(".")[0] == "ngsim_pipeline" for n in names), path
