"""The CS-LSTM protocol's metrics in plain numpy, written from the formulas alone.

Independent of ``model.metrics``: loops over modes, the log-sum-exp by hand, float64.
Inputs are a predictions file's columns as arrays (``docs/output.md``): ``mean``
(n, M, T, 2), ``inv_sigma`` (n, M, T, 2), ``rho`` (n, M, T), ``mode_prob`` (n, M),
``scored`` (n,), ``fut`` (n, T, 2), ``present`` (n, T). All in ft; results per step.
"""

from __future__ import annotations

import math

import numpy as np

FT = 0.3048


def rmse_m(mean, scored, fut, present):
    """sqrt(sum(dx^2 + dy^2) / count) x 0.3048 per step, on the scored mode's mean."""
    pick = mean[np.arange(len(scored)), scored]
    err = ((fut - pick) ** 2).sum(-1)
    return np.sqrt((err * present).sum(0) / present.sum(0)) * FT


def _per_mode(mean, inv_sigma, rho, fut, normal):
    n, modes = mean.shape[:2]
    out = np.empty(mean.shape[:3])
    for m in range(modes):
        dx = fut[..., 0] - mean[:, m, :, 0]
        dy = fut[..., 1] - mean[:, m, :, 1]
        sx, sy, r = inv_sigma[:, m, :, 0], inv_sigma[:, m, :, 1], rho[:, m]
        ohr = (1 - r**2) ** -0.5
        q = ohr**2 * (sx**2 * dx**2 + sy**2 * dy**2 - 2 * r * sx * sy * dx * dy)
        if normal:
            out[:, m] = math.log(2 * math.pi) + q / 2 - np.log(sx * sy * ohr) + 2 * math.log(FT)
        else:
            out[:, m] = q - np.log(sx * sy * ohr)
    return out


def _mixed(per_mode, mode_prob, present):
    a = -per_mode + np.log(mode_prob)[:, :, None]
    top = a.max(axis=1, keepdims=True)
    nll = -(top[:, 0] + np.log(np.exp(a - top).sum(axis=1)))
    return (nll * present).sum(0) / present.sum(0)


def nll_released(mean, inv_sigma, rho, mode_prob, fut, present):
    """The released evaluation's NLL per step: -logsumexp(-(Q - log(sX sY ohr)) + log w)."""
    return _mixed(_per_mode(mean, inv_sigma, rho, fut, False), mode_prob, present)


def nll_normal_m(mean, inv_sigma, rho, mode_prob, fut, present):
    """The bivariate normal's negative log density per m² per step, mixed the same way."""
    return _mixed(_per_mode(mean, inv_sigma, rho, fut, True), mode_prob, present)
