"""Loss, metric and constant-velocity baseline against hand computations."""

from __future__ import annotations

import math

import pytest
import torch

from model.baseline import ConstantVelocity
from model.errors import ModelError
from model.metrics import (
    RmseAccumulator,
    displacement_m,
    horizon_steps,
    masked_weighted_mse,
    scaled_mse,
    weighted_mse,
)

pytestmark = pytest.mark.usefixtures("one_thread")


def test_weighted_mse_by_hand() -> None:
    pred = torch.zeros(2, 10, 2)
    fut = torch.zeros(2, 10, 2)
    fut[0, 3] = torch.tensor([1.0, 2.0])  # 20 * 1 + 0.5 * 4 = 22
    fut[1, 9] = torch.tensor([-3.0, 0.0])  # 20 * 9 = 180
    assert weighted_mse(pred, fut).item() == pytest.approx((22 + 180) / 20)


def test_masked_weighted_mse_by_hand() -> None:
    pred = torch.zeros(2, 3, 2)
    fut = torch.zeros(2, 3, 2)
    fut[0, 0] = torch.tensor([1.0, 2.0])  # present: 20 * 1 + 0.5 * 4 = 22
    fut[0, 2] = torch.tensor([100.0, 100.0])  # absent: left out
    fut[1, 1] = torch.tensor([0.0, 4.0])  # present: 0.5 * 16 = 8
    mask = torch.tensor([[True, True, False], [False, True, False]])
    assert masked_weighted_mse(pred, fut, mask).item() == pytest.approx((22 + 0 + 8) / 3)
    # every step present: the plain weighted MSE; none present: 0, not NaN
    assert masked_weighted_mse(pred, fut, torch.ones(2, 3, dtype=torch.bool)) == weighted_mse(
        pred, fut
    )
    assert masked_weighted_mse(pred, fut, torch.zeros(2, 3, dtype=torch.bool)).item() == 0.0


def test_scaled_mse_by_hand() -> None:
    pred = torch.zeros(1, 2, 2)
    fut = torch.tensor([[[2.0, 3.0], [4.0, 30.0]]])
    scale = torch.tensor([2.0, 3.0])  # errors (1, 1) and (2, 10) in units of the scale
    assert scaled_mse(pred, fut, scale).item() == pytest.approx((2 + 104) / 2)
    mask = torch.tensor([[True, False]])
    assert scaled_mse(pred, fut, scale, mask).item() == pytest.approx(2.0)


def test_lateral_errors_weigh_forty_times_longitudinal() -> None:
    fut = torch.zeros(1, 1, 2)
    assert weighted_mse(torch.tensor([[[1.0, 0.0]]]), fut) == 40 * weighted_mse(
        torch.tensor([[[0.0, 1.0]]]), fut
    )


def test_rmse_and_displacement_by_hand() -> None:
    # errors of 3-4-5 and 6-8-10 ft at every step
    pred = torch.zeros(2, 10, 2)
    fut = torch.tensor([[3.0, 4.0], [6.0, 8.0]]).view(2, 1, 2).expand(2, 10, 2)
    acc = RmseAccumulator(10)
    acc.update(pred[:1], fut[:1])
    acc.update(pred[1:], fut[1:])  # batching must not matter
    expected = math.sqrt((25 + 100) / 2) * 0.3048
    assert acc.compute().tolist() == pytest.approx([expected] * 10)
    assert displacement_m(pred, fut)[:, 0].tolist() == pytest.approx([5 * 0.3048, 10 * 0.3048])


def test_horizons_on_the_half_second_grid() -> None:
    assert horizon_steps(0.5, 10) == [1, 3, 5, 7, 9]
    with pytest.raises(ModelError, match="not on the future grid"):
        horizon_steps(0.4, 10)


def test_constant_velocity_continues_a_straight_line() -> None:
    # history at 0.2 s steps: lateral 1 ft/s, longitudinal 40 ft/s, ending at the origin
    steps = torch.arange(-15, 1, dtype=torch.float32) * 0.2
    x = torch.stack([steps * 1.0, steps * 40.0], dim=1).unsqueeze(0)  # (1 node, 16, 2)
    pred = ConstantVelocity(0.2, 0.5, 10)(x, torch.zeros(2, 1, dtype=torch.long), torch.tensor([0]))
    t = torch.arange(1, 11) * 0.5
    assert torch.allclose(pred[0], torch.stack([t * 1.0, t * 40.0], dim=1), atol=1e-4)
    assert pred.shape == (1, 10, 2)
