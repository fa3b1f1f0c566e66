"""A plain-Python port of docs/cslstm.md §8 (what `ngsimDataset` makes of a row), on `.mat` files.

Written from docs/cslstm.md §8 as simply as possible, one row at a time, to check
the vectorised loader (model/cslstm/data.py) and to time it against.
"""

from __future__ import annotations

import numpy as np

T_H, T_F, D_S = 30, 50, 2


class MatSplit:
    """One `.mat` file as loaded by scipy: `traj` N x 47 and the `tracks` cell array."""

    def __init__(self, mat: dict) -> None:
        self.D = mat["traj"]
        self.T = mat["tracks"]

    def history(self, veh: int, t: float, ref_veh: int, ds: int) -> np.ndarray:
        """Rows i - 30, i - 28, ..., i of `veh` minus `ref_veh`'s position at t; or (0, 2)."""
        if veh == 0 or self.T.shape[1] <= veh - 1:
            return np.empty([0, 2])
        ref_track = self.T[ds - 1][ref_veh - 1].transpose()
        track = self.T[ds - 1][veh - 1].transpose()
        ref_pos = ref_track[np.where(ref_track[:, 0] == t)][0, 1:3]
        if track.size == 0 or np.argwhere(track[:, 0] == t).size == 0:
            return np.empty([0, 2])
        i = np.argwhere(track[:, 0] == t).item()
        hist = track[max(0, i - T_H) : i + 1 : D_S, 1:3] - ref_pos
        if len(hist) < T_H // D_S + 1:
            return np.empty([0, 2])
        return hist

    def future(self, veh: int, t: float, ds: int) -> np.ndarray:
        """Rows i + 2, i + 4, ... before min(T, i + 51), minus the position at t."""
        track = self.T[ds - 1][veh - 1].transpose()
        i = np.argwhere(track[:, 0] == t).item()
        ref_pos = track[i, 1:3]
        return track[i + D_S : min(len(track), i + T_F + 1) : D_S, 1:3] - ref_pos

    def item(self, idx: int) -> tuple:
        """(hist, fut, neighbours[39], lat_enc, lon_enc) of row idx."""
        ds, veh, t = int(self.D[idx, 0]), int(self.D[idx, 1]), self.D[idx, 2]
        grid = self.D[idx, 8:]
        hist = self.history(veh, t, veh, ds)
        fut = self.future(veh, t, ds)
        neighbours = [self.history(int(u), t, veh, ds) for u in grid]
        lon_enc = np.zeros([2])
        lon_enc[int(self.D[idx, 7] - 1)] = 1
        lat_enc = np.zeros([3])
        lat_enc[int(self.D[idx, 6] - 1)] = 1
        return hist, fut, neighbours, lat_enc, lon_enc
