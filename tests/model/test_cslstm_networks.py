"""CS-LSTM(M), CS-LSTM and V-LSTM: the released sizes, the mode order, the NLL formulas."""

from __future__ import annotations

import math

import pytest
import torch

from model.cslstm.networks import CSLSTM_MODELS, HighwayNet
from model.metrics import Mixture, nll_normal_m, nll_released


@pytest.mark.parametrize(
    ("model", "count"), [("cslstm-m", 194_954), ("cslstm", 192_394), ("vlstm", 110_853)]
)
def test_parameter_counts_are_the_released_ones(model: str, count: int) -> None:
    net = HighwayNet(model)
    assert sum(p.numel() for p in net.parameters()) == count


def _inputs(b: int = 4, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    hist = torch.randn(b, 16, 2, generator=g) * 10
    cells = torch.rand(b, 3, 13, generator=g) < 0.2
    nbrs = torch.randn(int(cells.sum()), 16, 2, generator=g) * 30
    lat = torch.eye(3)[torch.tensor([0, 1, 2, 1])[:b]]
    lon = torch.eye(2)[torch.tensor([1, 0, 0, 1])[:b]]
    return hist, nbrs, cells, lat, lon


def test_evaluation_mode_k_times_3_plus_l_is_the_training_output_of_that_manoeuvre() -> None:
    torch.manual_seed(0)
    net = HighwayNet("cslstm-m")
    hist, nbrs, cells, _, _ = _inputs()
    net.eval()
    with torch.no_grad():
        every = net(hist, nbrs, cells)
    assert every.mean.shape == (4, 6, 25, 2) and every.rho.shape == (4, 6, 25)
    net.train()
    for k in range(2):
        for lat in range(3):
            lat_enc = torch.eye(3)[[lat] * 4]
            lon_enc = torch.eye(2)[[k] * 4]
            with torch.no_grad():
                one = net(hist, nbrs, cells, lat_enc, lon_enc)
            torch.testing.assert_close(one.mean[:, 0], every.mean[:, k * 3 + lat])
            torch.testing.assert_close(one.inv_sigma[:, 0], every.inv_sigma[:, k * 3 + lat])
    weights = every.mode_prob()
    torch.testing.assert_close(weights.sum(1), torch.ones(4))
    # the scored mode is argmax lon * 3 + argmax lat
    expect = every.lon_pred.argmax(1) * 3 + every.lat_pred.argmax(1)
    assert torch.equal(every.scored_mode(), expect)


def test_a_neighbour_moves_the_social_variants_only() -> None:
    torch.manual_seed(0)
    hist, nbrs, cells, lat, lon = _inputs()
    for model in CSLSTM_MODELS:
        net = HighwayNet(model).eval()
        with torch.no_grad():
            a = net(hist, nbrs, cells).mean
            b = net(hist, nbrs + 50.0, cells).mean
        moved = not torch.allclose(a, b)
        assert moved == (model != "vlstm"), model


def _one_mode(dx: float, dy: float, sx: float, sy: float, rho: float):
    mean = torch.zeros(1, 1, 1, 2, dtype=torch.float64)
    inv = torch.tensor([sx, sy], dtype=torch.float64).view(1, 1, 1, 2)
    r = torch.full((1, 1, 1), rho, dtype=torch.float64)
    log_w = torch.zeros(1, 1, dtype=torch.float64)
    mix = Mixture(mean, inv, r, log_w, torch.zeros(1, dtype=torch.long))
    return mix, torch.tensor([[[dx, dy]]], dtype=torch.float64)


def test_nll_by_hand() -> None:
    # dx = 1 ft with sX = 2 per ft, dy = 0, no correlation: Q = 4, log(sX sY ohr) = log 2
    mix, fut = _one_mode(1.0, 0.0, 2.0, 1.0, 0.0)
    assert float(nll_released(mix, fut)) == pytest.approx(4 - math.log(2))
    expect = math.log(2 * math.pi) + 2 - math.log(2) + 2 * math.log(0.3048)
    assert float(nll_normal_m(mix, fut)) == pytest.approx(expect)
    # rho = 0.6: ohr^2 = 1 / 0.64; Q = (1 + 1 - 1.2) / 0.64 = 1.25 with dx = dy = sX = sY = 1
    mix, fut = _one_mode(1.0, 1.0, 1.0, 1.0, 0.6)
    assert float(nll_released(mix, fut)) == pytest.approx(1.25 - math.log(1 / 0.8))


def test_nll_of_a_mixture_of_two_equal_modes_is_that_of_one() -> None:
    mix, fut = _one_mode(0.5, -2.0, 0.7, 0.3, -0.2)
    two = Mixture(
        mix.mean.repeat(1, 2, 1, 1),
        mix.inv_sigma.repeat(1, 2, 1, 1),
        mix.rho.repeat(1, 2, 1),
        torch.full((1, 2), math.log(0.5), dtype=torch.float64),
        mix.scored_mode,
    )
    torch.testing.assert_close(nll_released(two, fut), nll_released(mix, fut))
    torch.testing.assert_close(nll_normal_m(two, fut), nll_normal_m(mix, fut))
