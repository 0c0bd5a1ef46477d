"""The static background (walls, furniture) learnt from scans in the odometry frame, so that the
leader tracker never takes a static object for the leader."""
import numpy as np


class BackgroundMap:
    """Decaying occupancy evidence on a toroidal grid in the odometry frame.

    Each cell holds roughly "seconds during which a return fell into it", decaying with
    ``time_constant``: a wall or a chair leg that stays put builds evidence, a walking person
    does not. The grid wraps around every ``cell_size * grid_cells`` metres, farther than the
    laser can see, so it needs no re-centring as the robot drives; old evidence decays away.
    """

    def __init__(self, cfg):
        self.cfg = cfg
        n = cfg.grid_cells
        self.evidence = np.zeros(n * n)
        self.stamp = np.full(n * n, -np.inf)
        offsets = np.array([(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1)])
        self._di, self._dj = offsets[:, 0], offsets[:, 1]

    def _cells(self, xy):
        ij = np.floor(xy / self.cfg.cell_size).astype(np.int64)
        return ij[:, 0], ij[:, 1]

    def _flat(self, i, j):
        n = self.cfg.grid_cells
        return (i % n) * n + (j % n)

    def _decayed(self, flat, stamp):
        # never-touched cells have stamp -inf: exp(-inf) = 0 times evidence 0, no NaN
        return self.evidence[flat] * np.exp((self.stamp[flat] - stamp) / self.cfg.time_constant)

    def is_static(self, xy, stamp):
        """Per point: does its cell or a neighbouring one hold at least ``min_time`` of evidence?"""
        if xy.shape[0] == 0:
            return np.zeros(0, bool)
        i, j = self._cells(xy)
        flat = self._flat(i[:, None] + self._di[None, :], j[:, None] + self._dj[None, :])
        return self._decayed(flat, stamp).max(axis=1) >= self.cfg.min_time

    def add(self, xy, stamp, seconds):
        """Credit ``seconds`` of presence to the cells of the points ``xy`` (once per cell)."""
        if xy.shape[0] == 0 or seconds <= 0.0:
            return
        i, j = self._cells(xy)
        flat = np.unique(self._flat(i, j))
        self.evidence[flat] = self._decayed(flat, stamp) + seconds
        self.stamp[flat] = stamp
