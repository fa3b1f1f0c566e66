r"""CS-LSTM and V-LSTM: the released ``highwayNet`` of Deo & Trivedi (CVPR-W 2018).

Three variants, at the released sizes (``docs/cslstm-model.md`` §2):

- ``cslstm-m``: convolutional social pooling and the manoeuvre classes (the released default,
  194,954 parameters);
- ``cslstm``: the same without manoeuvres (192,394: the released model keeps its unused
  ``op_lat`` and ``op_lon`` layers, so this variant keeps them too);
- ``vlstm``: no social branch, no manoeuvres (110,853).

Every variant outputs a bivariate normal per future step, in ft: means, *inverse* standard
deviations ``sX``, ``sY`` (what the released loss treats them as) and the correlation.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from model.errors import ModelError

#: The model names of the three variants, the manoeuvre one first.
CSLSTM_MODELS: tuple[str, ...] = ("cslstm-m", "cslstm", "vlstm")
LAT_CLASSES, LON_CLASSES = 3, 2


@dataclass(frozen=True)
class CslstmOutput:
    r"""The network's prediction of ``B`` targets over ``K`` modes and ``T_f`` steps (ft).

    - ``mean`` :math:`(B, K, T_f, 2)`; ``inv_sigma`` :math:`(B, K, T_f, 2)` (``sX``, ``sY``,
      per ft); ``rho`` :math:`(B, K, T_f)`
    - ``lat_pred`` :math:`(B, 3)`, ``lon_pred`` :math:`(B, 2)` manoeuvre probabilities, or
      :obj:`None` without manoeuvres

    ``K`` is 6 for the manoeuvre variant in evaluation (mode ``k * 3 + l`` for longitudinal
    class ``k`` and lateral class ``l``) and 1 otherwise (in training, the true manoeuvre's).
    """

    mean: Tensor
    inv_sigma: Tensor
    rho: Tensor
    lat_pred: Tensor | None = None
    lon_pred: Tensor | None = None

    @property
    def num_modes(self) -> int:
        """Modes ``K``."""
        return int(self.mean.shape[1])

    def log_mode_weights(self) -> Tensor:
        """:math:`(B, K)` log of ``lat_pred[l] * lon_pred[k]`` per mode (0 with one mode)."""
        if self.num_modes == 1:
            return torch.zeros(self.mean.shape[:2], dtype=self.mean.dtype, device=self.mean.device)
        if self.lat_pred is None or self.lon_pred is None:
            raise ModelError("a multi-mode output needs its manoeuvre probabilities")
        w = self.lon_pred[:, :, None] * self.lat_pred[:, None, :]  # (B, lon, lat)
        return w.reshape(w.shape[0], -1).log()

    def mode_prob(self) -> Tensor | None:
        """:math:`(B, K)` mode probabilities, or :obj:`None` with one mode."""
        return None if self.num_modes == 1 else self.log_mode_weights().exp()

    def scored_mode(self) -> Tensor:
        """:math:`(B,)` the mode RMSE scores: argmax lon * 3 + argmax lat (0 with one mode)."""
        if self.num_modes == 1 or self.lat_pred is None or self.lon_pred is None:
            return torch.zeros(self.mean.shape[0], dtype=torch.long, device=self.mean.device)
        return self.lon_pred.argmax(1) * LAT_CLASSES + self.lat_pred.argmax(1)

    def positions(self) -> Tensor:
        """:math:`(B, T_f, 2)` the mean of the scored mode."""
        pick = self.scored_mode()
        return self.mean[torch.arange(self.mean.shape[0], device=pick.device), pick]


class HighwayNet(torch.nn.Module):
    r"""The released ``highwayNet``: LSTM encoder, convolutional social pooling, LSTM decoder.

    Args:
        model (str): ``cslstm-m``, ``cslstm`` or ``vlstm``.
        future_points (int, optional): Output steps :math:`T_f`. (default: :obj:`25`)
        cells_per_lane (int, optional): Grid cells along a lane. (default: :obj:`13`)

    Shapes:
        - **input:** ``hist`` :math:`(B, T_h, 2)`; ``nbrs`` :math:`(N, T_h, 2)` the
          histories of the non-empty cells in batch, then cell order; ``cells``
          :math:`(B, 3, 13)` bool, the non-empty cells; ``lat_enc`` :math:`(B, 3)`,
          ``lon_enc`` :math:`(B, 2)` one-hot true manoeuvres (read in training only)
        - **output:** :class:`CslstmOutput`
    """

    def __init__(self, model: str, future_points: int = 25, cells_per_lane: int = 13) -> None:
        super().__init__()
        if model not in CSLSTM_MODELS:
            raise ModelError(f"unknown CS-LSTM variant {model!r}; expected {CSLSTM_MODELS}")
        self.model = model
        self.future_points = future_points
        self.social = model != "vlstm"
        self.use_maneuvers = model == "cslstm-m"
        self.ip_emb = torch.nn.Linear(2, 32)
        self.enc_lstm = torch.nn.LSTM(32, 64, batch_first=True)
        self.dyn_emb = torch.nn.Linear(64, 32)
        enc_size = 32
        if self.social:
            self.soc_conv = torch.nn.Conv2d(64, 64, 3)
            self.conv_3x1 = torch.nn.Conv2d(64, 16, (3, 1))
            self.soc_maxpool = torch.nn.MaxPool2d((2, 1), padding=(1, 0))
            # (cells - 2 - 2) rows after the two convolutions, then pooled by 2 with padding 1
            self.soc_size = 16 * ((cells_per_lane - 4) // 2 + 1)
            enc_size += self.soc_size
            # the released model builds the manoeuvre heads even when it does not use them
            self.op_lat = torch.nn.Linear(enc_size, LAT_CLASSES)
            self.op_lon = torch.nn.Linear(enc_size, LON_CLASSES)
        dec_in = enc_size + (LAT_CLASSES + LON_CLASSES if self.use_maneuvers else 0)
        self.dec_lstm = torch.nn.LSTM(dec_in, 128, batch_first=True)
        self.op = torch.nn.Linear(128, 5)
        self.act = torch.nn.LeakyReLU(0.1)

    def encode(self, points: Tensor) -> Tensor:
        """:math:`(n, T_h, 2) \to (n, 64)`: the encoder LSTM's last hidden state."""
        _, (h, _) = self.enc_lstm(self.act(self.ip_emb(points)))
        return h[0]

    def decode(self, enc: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """The input repeated over the future steps: means, inverse sigmas, correlations."""
        h, _ = self.dec_lstm(enc[:, None, :].expand(-1, self.future_points, -1))
        out = self.op(h)
        return out[..., :2], out[..., 2:4].exp(), out[..., 4].tanh()

    def forward(
        self,
        hist: Tensor,
        nbrs: Tensor,
        cells: Tensor,
        lat_enc: Tensor | None = None,
        lon_enc: Tensor | None = None,
    ) -> CslstmOutput:
        """Predict each target's future distribution."""
        enc = self.act(self.dyn_emb(self.encode(hist)))
        b = hist.shape[0]
        lat_pred = lon_pred = None
        if self.social:
            nbrs_enc = self.encode(nbrs) if nbrs.shape[0] else hist.new_zeros(0, 64)
            mask = cells[..., None].expand(-1, -1, -1, 64)
            soc = torch.zeros(mask.shape, dtype=enc.dtype, device=enc.device)
            soc = soc.masked_scatter(mask, nbrs_enc).permute(0, 3, 2, 1)  # (B, 64, 13, 3)
            soc = self.soc_maxpool(self.act(self.conv_3x1(self.act(self.soc_conv(soc)))))
            enc = torch.cat([soc.reshape(b, self.soc_size), enc], dim=1)
        if not self.use_maneuvers:
            mean, inv_sigma, rho = self.decode(enc)
            return CslstmOutput(mean[:, None], inv_sigma[:, None], rho[:, None])
        lat_pred = torch.softmax(self.op_lat(enc), dim=1)
        lon_pred = torch.softmax(self.op_lon(enc), dim=1)
        if self.training:
            if lat_enc is None or lon_enc is None:
                raise ModelError("cslstm-m trains on the true manoeuvres (lat_enc, lon_enc)")
            mean, inv_sigma, rho = self.decode(torch.cat([enc, lat_enc, lon_enc], dim=1))
            return CslstmOutput(mean[:, None], inv_sigma[:, None], rho[:, None], lat_pred, lon_pred)
        # every manoeuvre at once, mode k * 3 + l (lon k, lat l), as one batch of 6 B
        eye_lat = torch.eye(LAT_CLASSES, dtype=enc.dtype, device=enc.device)
        eye_lon = torch.eye(LON_CLASSES, dtype=enc.dtype, device=enc.device)
        codes = torch.cat(
            [eye_lat.repeat(LON_CLASSES, 1), eye_lon.repeat_interleave(LAT_CLASSES, 0)], dim=1
        )  # (6, 5)
        modes = codes.shape[0]
        enc6 = torch.cat(
            [enc[:, None].expand(-1, modes, -1), codes[None].expand(b, -1, -1)], dim=2
        ).reshape(b * modes, -1)
        mean, inv_sigma, rho = self.decode(enc6)
        t = self.future_points
        return CslstmOutput(
            mean.reshape(b, modes, t, 2),
            inv_sigma.reshape(b, modes, t, 2),
            rho.reshape(b, modes, t),
            lat_pred,
            lon_pred,
        )

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}({self.model!r}, future_points={self.future_points})"
